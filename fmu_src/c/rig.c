/* fmu_src/rig.py in C, function by function (see rig.h). Where Python evaluates several calls that
 * may raise within one expression, they are separate statements here in Python's order, so that the
 * first error is Python's. */
#include "rig.h"

pc_rig_derived pc_rig_derive(const pc_rig_params *p, py_error *err)
{
    pc_rig_derived d;
    d.A1 = PC_PI * p->bore * p->bore / 4.0;
    d.A2 = d.A1 - PC_PI * p->rod_diameter * p->rod_diameter / 4.0;
    d.p1_rest = py_div(d.A2 * p->p2_rest + p->p_atm * (d.A1 - d.A2), d.A1, err);
    d.omega = 2.0 * PC_PI * p->f_v;
    return d;
}

double pc_rig_clip(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

double pc_rig_dac(double pc, const pc_rig_params *p, py_error *err)
{
    pc = pc_rig_clip(pc, p->p_command_min, p->p_command_max);
    if (p->dac_bits > 0.0) {
        double levels = py_pow(2.0, p->dac_bits, err) - 1.0;
        double q = py_div(p->p_command_max - p->p_command_min, levels, err);
        if (*err)
            return pc;
        pc = p->p_command_min + pc_quantize(pc - p->p_command_min, q, err);
    }
    return pc;
}

void pc_rig_commands(double u, const pc_rig_params *p, const pc_rig_derived *d, double *pc1, double *pc2,
                     py_error *err)
{
    double force = p->kappa * u;
    *pc1 = pc_rig_dac(d->p1_rest + py_div(force, 2.0 * d->A1, err), p, err);
    if (*err)
        return;
    *pc2 = pc_rig_dac(p->p2_rest - py_div(force, 2.0 * d->A2, err), p, err);
}

double pc_rig_pneumatic_force(double p1, double p2, const pc_rig_params *p, const pc_rig_derived *d)
{
    return d->A1 * p1 - d->A2 * p2 - p->p_atm * (d->A1 - d->A2);
}

double pc_rig_flow_function(double r, double b, py_error *err)
{
    double q;
    if (r <= b)
        return 1.0;
    if (r >= 1.0)
        return 0.0;
    q = py_div(r - b, 1.0 - b, err);
    return py_sqrt(1.0 - q * q, err);
}

double pc_rig_mass_flow(double sigma, double pi_, const pc_rig_params *p, py_error *err)
{
    double s = pc_rig_clip(sigma, -1.0, 1.0), phi;
    if (s > 0.0) {
        phi = pc_rig_flow_function(py_div(pi_, p->p_supply, err), p->b_valve, err);
        return s * p->C_valve * p->rho0 * p->p_supply * phi;
    }
    if (s < 0.0) {
        phi = pc_rig_flow_function(py_div(p->p_atm, pi_, err), p->b_valve, err);
        return s * p->C_valve * p->rho0 * pi_ * phi;
    }
    return 0.0;
}

double pc_rig_stribeck(double v, const pc_rig_params *p, py_error *err)
{
    double q = py_div(v, p->v_s, err);
    return py_exp(-q * q, err);
}

double pc_rig_lugre(double v, double z, const pc_rig_params *p, double *dz, py_error *err)
{
    double shape = pc_rig_stribeck(v, p, err);
    double g = p->F_c + (p->F_s - p->F_c) * shape;
    *dz = v - py_div(p->sigma0 * fabs(v) * z, g, err);
    return p->sigma0 * z + p->sigma1 * shape * *dz + p->sigma2 * v;
}

void pc_rig_derivatives(const double *state, double pc1, double pc2, const pc_rig_params *p, const pc_rig_derived *d,
                        double *rate, py_error *err)
{
    double x = state[0], v = state[1], p1 = state[2], p2 = state[3], z = state[4];
    double s1 = state[5], w1 = state[6], s2 = state[7], w2 = state[8];
    double dz, friction = pc_rig_lugre(v, z, p, &dz, err);
    double acc = py_div(pc_rig_pneumatic_force(p1, p2, p, d) - friction, p->M0, err);
    double rt = p->R_gas * p->T_gas;
    double m1 = pc_rig_mass_flow(s1, p1, p, err);
    double dp1 = py_div(p->n_poly * (rt * m1 - p1 * d->A1 * v), p->V01 + d->A1 * x, err);
    double m2 = pc_rig_mass_flow(s2, p2, p, err);
    double dp2 = py_div(p->n_poly * (rt * m2 + p2 * d->A2 * v), p->V02 + d->A2 * (p->stroke - x), err);
    double om2 = d->omega * d->omega, damp = 2.0 * p->zeta_v * d->omega;
    double e1 = pc_rig_clip(py_div(pc1 - p1, p->dp_band, err), -1.0, 1.0);
    double e2 = pc_rig_clip(py_div(pc2 - p2, p->dp_band, err), -1.0, 1.0);
    rate[0] = v, rate[1] = acc, rate[2] = dp1, rate[3] = dp2, rate[4] = dz;
    rate[5] = w1, rate[6] = om2 * (e1 - s1) - damp * w1;
    rate[7] = w2, rate[8] = om2 * (e2 - s2) - damp * w2;
}

void pc_rig_end_stop(double *state, const pc_rig_params *p)
{
    double x = state[0], v = state[1];
    if (x < 0.0)
        state[0] = 0.0, state[1] = v > 0.0 ? v : 0.0;
    else if (x > p->stroke)
        state[0] = p->stroke, state[1] = v < 0.0 ? v : 0.0;
}

/* rig._axpy: out = state + a*k. */
static void axpy(double a, const double *k, const double *state, double *out)
{
    for (int i = 0; i < PC_RIG_N; i++)
        out[i] = state[i] + a * k[i];
}

void pc_rig_rk4_step(double *state, double pc1, double pc2, double dt, const pc_rig_params *p,
                     const pc_rig_derived *d, py_error *err)
{
    double half = 0.5 * dt, sixth, k1[PC_RIG_N], k2[PC_RIG_N], k3[PC_RIG_N], k4[PC_RIG_N], at[PC_RIG_N];
    pc_rig_derivatives(state, pc1, pc2, p, d, k1, err);
    if (*err)
        return;
    axpy(half, k1, state, at);
    pc_rig_derivatives(at, pc1, pc2, p, d, k2, err);
    if (*err)
        return;
    axpy(half, k2, state, at);
    pc_rig_derivatives(at, pc1, pc2, p, d, k3, err);
    if (*err)
        return;
    axpy(dt, k3, state, at);
    pc_rig_derivatives(at, pc1, pc2, p, d, k4, err);
    if (*err)
        return;
    sixth = dt / 6.0;
    for (int i = 0; i < PC_RIG_N; i++)
        state[i] = state[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    pc_rig_end_stop(state, p);
}

void pc_rig_rest_state(const pc_rig_params *p, const pc_rig_derived *d, double *state)
{
    const double rest[PC_RIG_N] = {p->x0, 0.0, d->p1_rest, p->p2_rest, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < PC_RIG_N; i++)
        state[i] = rest[i];
}

void pc_rig_advance(double *state, double u, double h, double max_step, const pc_rig_params *p, py_error *err)
{
    double pc1, pc2, n, dt;
    pc_rig_derived d = pc_rig_derive(p, err);
    if (*err)
        return;
    pc_rig_commands(u, p, &d, &pc1, &pc2, err);
    if (*err)
        return;
    n = pc_substeps(h, max_step, err);
    dt = h / n;
    for (double i = 0.0; i < n && !*err; i += 1.0)
        pc_rig_rk4_step(state, pc1, pc2, dt, p, &d, err);
}

typedef struct {
    double *state;
    const pc_rig_params *p;
    const pc_rig_derived *d;
} rig_plant;

/* A piece of advance_delayed: the commands of its u, one RK4 step over its length. */
static void rig_piece(double start, double length, double u, void *plant, py_error *err)
{
    rig_plant *r = plant;
    double pc1, pc2;
    (void) start;
    pc_rig_commands(u, r->p, r->d, &pc1, &pc2, err);
    if (!*err)
        pc_rig_rk4_step(r->state, pc1, pc2, length, r->p, r->d, err);
}

void pc_rig_advance_delayed(double t, double *state, const pc_history *hist, double tau, double h, double max_step,
                            const pc_rig_params *p, py_error *err)
{
    pc_rig_derived d = pc_rig_derive(p, err);
    rig_plant plant = {state, p, &d};
    if (!*err)
        pc_held_pieces(t, hist, tau, h, max_step, rig_piece, &plant, err);
}

double pc_rig_position_mm(double x, double y_offset, const pc_rig_params *p)
{
    return 1000.0 * (x - p->x0) + y_offset;
}
