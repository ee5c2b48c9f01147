/* The time-varying model's recursion (analysis/theory/deadtime.py: recursion) in C, operation for operation:
 * the same products and sums in the same order, compiled without fused multiply-add (cosim/native.py),
 * so that S and e equal the Python loop's to the bit. deadtime.recursion documents the model; this
 * file restates only its loop. Plain C, no Python headers.
 *
 * n samples; delay D = q + f steps (f in [0, 1)); pad = q + 1 zeros before the first sample.
 * Ss and ds hold pad + n values (S and de, zeros first), es n values. sign_law: sign instead of sat.
 * w, vm, q2ff: NULL, or the bound's dependence on the error (the sign law's gain K_j).
 */
#include <math.h>
#include <stddef.h>

static double law(double x, int sign_law)
{
    if (sign_law)
        return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
    return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
}

static double gain_of(const double *bK, const double *c1, const double *w, const double *vm,
                      const double *q2ff, size_t k, double de_j)
{
    if (!w)
        return bK[k];
    return bK[k] * (1.0 + (c1[k] * fabs(de_j) + q2ff[k] * (fabs(vm[k] + de_j) - fabs(vm[k]))) / w[k]);
}

void pc_recursion(const double *bK, const double *sigma, const double *c1, size_t n, double delta,
                  double h, size_t q, double f, double alpha, double half, double w1, double w2,
                  int sign_law, const double *w, const double *vm, const double *q2ff,
                  double *Ss, double *es, double *ds)
{
    size_t pad = q + 1;
    double e = 0.0, de = 0.0;
    for (size_t i = 0; i < pad + n; i++)
        Ss[i] = ds[i] = 0.0;
    for (size_t k = 0; k + 1 < n; k++) {
        double S = c1[k] * e + de;
        Ss[pad + k] = S;
        es[k] = e;
        ds[pad + k] = de;
        double drift = 0.5 * (sigma[k] + sigma[k + 1]);
        size_t j = pad + k - q;
        double a2 = -gain_of(bK, c1, w, vm, q2ff, k, ds[j]) * law(Ss[j] / delta, sign_law) + bK[k] * drift;
        if (f == 0.0) {
            double e_next = e + h * de + half * a2;
            de = de + h * a2;
            e = e_next;
        } else {
            double a1 = -gain_of(bK, c1, w, vm, q2ff, k, ds[j - 1]) * law(Ss[j - 1] / delta, sign_law)
                        + bK[k] * drift;
            double e_next = e + h * de + w1 * a1 + w2 * a2;
            de = de + h * (f * a1 + alpha * a2);
            e = e_next;
        }
    }
    Ss[pad + n - 1] = c1[n - 1] * e + de;
    es[n - 1] = e;
}
