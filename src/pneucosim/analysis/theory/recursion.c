/* The time-varying model's recursion (analysis/theory/deadtime.py: recursion) in C, operation for operation:
 * the same products and sums in the same order, compiled without fused multiply-add (toolchain.py),
 * so that S and e equal the Python loop's to the bit. deadtime.recursion documents the model; this
 * file restates only its loop. Plain C, no Python headers.
 *
 * n samples; delay D = q + f steps (f in [0, 1)); pad = q + 1 zeros before the first sample.
 * Ss and ds hold pad + n values (S and de, zeros first), es n values. sign_law: sign instead of sat.
 * w, vm, q2ff: NULL, or the bound's dependence on the error (the sign law's gain K_j).
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

static double law(double x, int sign_law)
{
    if (sign_law)
        return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
    return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
}

static double gain_of(const double *bK, double c1, const double *w, const double *vm,
                      const double *q2ff, size_t k, double de_j)
{
    if (!w)
        return bK[k];
    return bK[k] * (1.0 + (c1 * fabs(de_j) + q2ff[k] * (fabs(vm[k] + de_j) - fabs(vm[k]))) / w[k]);
}

/* The recursion over the n samples. With Ss, es and ds (pad + n, n and pad + n values) it stores every S,
 * e and de there; the lags it reads are kept in two rings of q + 2 values either way. With burst: the
 * most sign changes of S (S_k·S_(k−1) < 0, both k − 1 and k >= w0) within any burst_window consecutive
 * pairs, as metrics.burst_sign_changes counts them over S[w0:] (recent: burst_window values). c1_step:
 * 1, or 0 for one value of c1 at every sample. */
static size_t run(const double *bK, const double *sigma, const double *c1, size_t c1_step, size_t n, double delta, double h,
                  size_t q, double f, double alpha, double half, double w1, double w2, int sign_law,
                  const double *w, const double *vm, const double *q2ff, double *Ss, double *es, double *ds,
                  double *rS, double *rd, size_t w0, size_t burst_window, size_t *recent)
{
    size_t pad = q + 1, R = q + 2, head = 0, count = 0, best = 0;
    double e = 0.0, de = 0.0, S_prev = 0.0;
    for (size_t i = 0; i < R; i++)
        rS[i] = rd[i] = 0.0;
    if (Ss)
        for (size_t i = 0; i < pad + n; i++)
            Ss[i] = ds[i] = 0.0;
    for (size_t k = 0; k < n; k++) {
        double c = c1[k * c1_step];
        double S = c * e + de;
        if (Ss) {
            Ss[pad + k] = S;
            es[k] = e;
            ds[pad + k] = de;
        }
        if (recent && k > w0 && S * S_prev < 0.0) {  /* a sign change at pair k */
            while (count && recent[head] + burst_window <= k)
                head = (head + 1) % burst_window, count--;
            recent[(head + count) % burst_window] = k, count++;
            if (count > best)
                best = count;
        }
        S_prev = S;
        if (k + 1 == n)
            break;
        rS[(pad + k) % R] = S, rd[(pad + k) % R] = de;
        double drift = 0.5 * (sigma[k] + sigma[k + 1]);
        size_t j = pad + k - q;
        double a2 = -gain_of(bK, c, w, vm, q2ff, k, rd[j % R]) * law(rS[j % R] / delta, sign_law) + bK[k] * drift;
        if (f == 0.0) {
            double e_next = e + h * de + half * a2;
            de = de + h * a2;
            e = e_next;
        } else {
            double a1 = -gain_of(bK, c, w, vm, q2ff, k, rd[(j - 1) % R]) * law(rS[(j - 1) % R] / delta, sign_law)
                        + bK[k] * drift;
            double e_next = e + h * de + w1 * a1 + w2 * a2;
            de = de + h * (f * a1 + alpha * a2);
            e = e_next;
        }
    }
    return best;
}

void pc_recursion(const double *bK, const double *sigma, const double *c1, size_t n, double delta,
                  double h, size_t q, double f, double alpha, double half, double w1, double w2,
                  int sign_law, const double *w, const double *vm, const double *q2ff,
                  double *Ss, double *es, double *ds)
{
    double *ring = malloc(2 * (q + 2) * sizeof *ring);
    if (!ring)
        return;
    run(bK, sigma, c1, 1, n, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff, Ss, es, ds, ring,
        ring + q + 2, 0, 0, NULL);
    free(ring);
}

/* metrics.burst_sign_changes of the recursion's S[w0:], without storing S: the model's chattering test
 * (theory.model_chatters); c1_step as for run. -1 when out of memory. */
long pc_recursion_burst(const double *bK, const double *sigma, const double *c1, size_t c1_step, size_t n, double delta,
                        double h, size_t q, double f, double alpha, double half, double w1, double w2,
                        int sign_law, const double *w, const double *vm, const double *q2ff,
                        size_t w0, size_t burst_window)
{
    double *ring = malloc(2 * (q + 2) * sizeof *ring);
    size_t *recent = malloc((burst_window ? burst_window : 1) * sizeof *recent);
    long best = -1;
    if (ring && recent && burst_window)
        best = (long) run(bK, sigma, c1, c1_step, n, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff, NULL, NULL,
                          NULL, ring, ring + q + 2, w0, burst_window, recent);
    free(ring);
    free(recent);
    return best;
}
