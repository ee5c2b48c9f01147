/* fmu_src/smc.py in C, function by function (see smc.h). */
#include "smc.h"

double pc_sat(double x)
{
    return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
}

double pc_surface(double e, double de, double c1)
{
    return c1 * e + de;
}

double pc_bound(double y, double v, double r, double ym, double vm, double de, const pc_controller_params *c)
{
    return fabs(c->am1 * ym) + fabs(c->am2 * vm) + fabs(c->bm * r) + c->q1 * fabs(c->p) + c->c1 * fabs(de)
           + c->q2 * (c->ff * fabs(v) + c->fp * fabs(y) + c->fs);
}

double pc_switching(double S, const pc_controller_params *c, py_error *err)
{
    return c->law == PC_LAW_SIGN ? pc_sign(S) : pc_sat(py_div(S, c->delta, err));
}

pc_sample pc_control(double y, double v, double r, double ym, double vm, const pc_controller_params *c, py_error *err)
{
    pc_sample s;
    double de = v - vm;
    s.e = y - ym;
    s.S = pc_surface(s.e, de, c->c1);
    s.w = pc_bound(y, v, r, ym, vm, de, c);
    s.u = py_div(-pc_switching(s.S, c, err) * s.w, c->q1, err);
    return s;
}

pc_sample pc_measure(double y, double v, double r, double ym, double vm, const pc_controller_params *c)
{
    pc_sample s;
    double de = v - vm;
    s.u = 0.0;
    s.e = y - ym;
    s.S = pc_surface(s.e, de, c->c1);
    s.w = pc_bound(y, v, r, ym, vm, de, c);
    return s;
}

void pc_delay_split(double D, double *q, double *f, py_error *err)
{
    double whole = py_floor(D + PC_DELAY_TOL, err);
    double rest = D - whole;
    *q = whole;
    *f = rest < PC_DELAY_TOL ? 0.0 : rest;
}

double pc_command_bound(double w, const pc_controller_params *c, py_error *err)
{
    double K = py_div(w, c->q1, err);
    return c->u_max == 0.0 ? K : (c->u_max < K ? c->u_max : K);
}

double pc_clip(double x, double U)
{
    return x > U ? U : (x < -U ? -U : x);
}

double pc_pending(const double *sent, size_t n, double f)
{
    double total = f * sent[1];
    for (size_t i = 2; i < n; i++)
        total = total + sent[i];
    return total;
}

double pc_applied(const double *sent, double f)
{
    return f * sent[0] + (1.0 - f) * sent[1];
}

double pc_estimate(double psi, double S, double S_prev, double applied_prev, double hb, double lam)
{
    double raw = S - S_prev - hb * applied_prev;
    return psi + lam * (raw - psi);
}

double pc_implicit_command(double S, double pend, double hb, double U, py_error *err)
{
    return pc_clip(py_div(-S, hb, err) - pend, U);
}

double pc_equivalent_command(double S, double psi, double pend, double D, double hb, double U, py_error *err)
{
    return pc_clip(py_div(-(S + (D + 1.0) * psi), hb, err) - pend, U);
}

double pc_model_law(double S, double w, double h, const pc_controller_params *c, int have_prev, double S_prev,
                    double *psi, const double *sent, size_t n, py_error *err)
{
    double q, f, hb, U, pend, u;
    pc_delay_split(c->loop_delay, &q, &f, err);
    if (*err != PY_OK)
        return NAN;
    hb = h * py_div(c->gain_nominal, c->M_nominal, err);
    U = pc_command_bound(w, c, err);
    pend = pc_pending(sent, n, f);
    if (*err != PY_OK)
        return NAN;
    if (c->law == PC_LAW_IMPLICIT)
        return pc_implicit_command(S, pend, hb, U, err);
    if (have_prev)
        *psi = pc_estimate(*psi, S, S_prev, pc_applied(sent, f), hb, c->estimator_gain);
    u = pc_equivalent_command(S, *psi, pend, q + f, hb, U, err);
    return u;
}

void pc_transition_matrix(double am1, double am2, double h, double phi[4], py_error *err)
{
    double s = -0.5 * am2;
    double q2 = s * s - am1;
    double ch, sh, g;
    if (q2 > 0.0) {
        double q = sqrt(q2);
        ch = py_cosh(q * h, err);
        sh = py_div(py_sinh(q * h, err), q, err);
    } else if (q2 < 0.0) {
        double om = sqrt(-q2);
        ch = py_cos(om * h, err);
        sh = py_div(py_sin(om * h, err), om, err);
    } else {
        ch = 1.0, sh = h;
    }
    g = py_exp(s * h, err);
    phi[0] = g * (ch - s * sh);
    phi[1] = g * sh;
    phi[2] = -am1 * g * sh;
    phi[3] = g * (ch + (-am2 - s) * sh);
}

void pc_reference_step(double *ym, double *vm, double r, const double phi[4], double am1, double bm, py_error *err)
{
    double y_eq = py_div(bm * r, am1, err);
    double dy = *ym - y_eq;
    double v = *vm;
    *ym = y_eq + phi[0] * dy + phi[1] * v;
    *vm = phi[2] * dy + phi[3] * v;
}
