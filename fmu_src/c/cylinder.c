/* fmu_src/cylinder.py in C, function by function (see cylinder.h). */
#include "cylinder.h"

#include <stdlib.h>

double pc_mass(double y, const pc_cylinder_params *p, py_error *err)
{
    return p->M0 + p->M1 * fabs(py_sin(y, err));
}

double pc_friction_with(double M, double speed, double direction, const pc_cylinder_params *p, py_error *err)
{
    double decay = py_exp(py_div(-speed, p->stribeck_velocity, err), err);
    return (p->friction_coulomb * M + p->friction_stribeck * decay) * direction;
}

double pc_friction(double M, double v, const pc_cylinder_params *p, py_error *err)
{
    return pc_friction_with(M, fabs(v), pc_sign(v), p, err);
}

double pc_disturbance(double t, double y, const pc_cylinder_params *p, py_error *err)
{
    double a = p->disturbance_amplitude * py_sin(t, err);
    return py_div(a * py_sin(y, err), 1.0 + fabs(y), err);
}

double pc_drive(double t, double y, double u, const pc_cylinder_params *p, py_error *err)
{
    return p->gain * (u + pc_disturbance(t, y, p, err));
}

double pc_acceleration_with(double t, double y, double speed, double direction, double u,
                            const pc_cylinder_params *p, py_error *err)
{
    double M = pc_mass(y, p, err);
    double drive = pc_drive(t, y, u, p, err);
    return py_div(drive - pc_friction_with(M, speed, direction, p, err), M, err);
}

double pc_acceleration(double t, double y, double v, double u, const pc_cylinder_params *p, py_error *err)
{
    return pc_acceleration_with(t, y, fabs(v), pc_sign(v), u, p, err);
}

void pc_rk4_step(double t, double *y, double *v, double u, double dt, const pc_cylinder_params *p, py_error *err)
{
    double half = 0.5 * dt;
    double y0 = *y, v0 = *v;
    double a1 = pc_acceleration(t, y0, v0, u, p, err);
    double y2 = y0 + half * v0, v2 = v0 + half * a1;
    double a2 = pc_acceleration(t + half, y2, v2, u, p, err);
    double y3 = y0 + half * v2, v3 = v0 + half * a2;
    double a3 = pc_acceleration(t + half, y3, v3, u, p, err);
    double y4 = y0 + dt * v3, v4 = v0 + dt * a3;
    double a4 = pc_acceleration(t + dt, y4, v4, u, p, err);
    *y = y0 + dt / 6.0 * (v0 + 2.0 * v2 + 2.0 * v3 + v4);
    *v = v0 + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
}

double pc_substeps(double h, double max_step, py_error *err)
{
    double n = py_ceil(py_div(h, max_step, err) * (1.0 - 1e-9), err);
    return n > 1.0 ? n : 1.0;
}

void pc_advance(double t, double *y, double *v, double u, double h, double max_step, const pc_cylinder_params *p,
                py_error *err)
{
    double n = pc_substeps(h, max_step, err);
    double dt = h / n;
    for (double i = 0.0; i < n && !*err; i += 1.0)
        pc_rk4_step(t + i * dt, y, v, u, dt, p, err);
}

int pc_history_append(pc_history *hist, double t, double u)
{
    if (hist->count == hist->capacity) {
        size_t capacity = hist->capacity ? 2 * hist->capacity : 16;
        double *nt = malloc(capacity * sizeof *nt), *nu = malloc(capacity * sizeof *nu);
        if (!nt || !nu) {
            free(nt);
            free(nu);
            return -1;
        }
        for (size_t i = 0; i < hist->count; i++) {
            nt[i] = pc_history_t(hist, i);
            nu[i] = pc_history_u(hist, i);
        }
        free(hist->t);
        free(hist->u);
        hist->t = nt, hist->u = nu, hist->head = 0, hist->capacity = capacity;
    }
    hist->t[(hist->head + hist->count) % hist->capacity] = t;
    hist->u[(hist->head + hist->count) % hist->capacity] = u;
    hist->count++;
    return 0;
}

void pc_history_clear(pc_history *hist)
{
    hist->head = hist->count = 0;
}

void pc_history_free(pc_history *hist)
{
    free(hist->t);
    free(hist->u);
    hist->t = hist->u = NULL;
    hist->head = hist->count = hist->capacity = 0;
}

double pc_history_t(const pc_history *hist, size_t i)
{
    return hist->t[(hist->head + i) % hist->capacity];
}

double pc_history_u(const pc_history *hist, size_t i)
{
    return hist->u[(hist->head + i) % hist->capacity];
}

double pc_applied_input(const pc_history *hist, double s)
{
    double value = 0.0;
    for (size_t i = 0; i < hist->count; i++) {
        if (pc_history_t(hist, i) > s)
            break;
        value = pc_history_u(hist, i);
    }
    return value;
}

void pc_prune_history(pc_history *hist, double t, double tau)
{
    while (hist->count > 1 && pc_history_t(hist, 1) <= t - tau) {
        hist->head = (hist->head + 1) % hist->capacity;
        hist->count--;
    }
}

/* One substep [a, b] of held_pieces, split at the switching instants inside it. */
static void held_substep(double t, double a, double b, double dt, const pc_history *hist, double tau, double h,
                         pc_piece piece, void *plant, py_error *err)
{
    double eps = PC_SWITCH_TOL * h, lo = a;
    int split = 0;
    for (size_t j = 0; j < hist->count && !*err; j++) {
        double s = pc_history_t(hist, j) + tau;
        if (!(t + eps < s && s < t + h - eps) || !(a + eps < s && s < b - eps))
            continue;
        piece(lo, s - lo, pc_applied_input(hist, 0.5 * (lo + s) - tau), plant, err);
        lo = s, split = 1;
    }
    if (*err)
        return;
    if (!split)
        piece(a, dt, pc_applied_input(hist, a + 0.5 * dt - tau), plant, err);
    else
        piece(lo, b - lo, pc_applied_input(hist, 0.5 * (lo + b) - tau), plant, err);
}

void pc_held_pieces(double t, const pc_history *hist, double tau, double h, double max_step, pc_piece piece,
                    void *plant, py_error *err)
{
    double n = pc_substeps(h, max_step, err);
    double dt = h / n;
    for (double i = 0.0; i < n && !*err; i += 1.0)
        held_substep(t, t + i * dt, t + (i + 1.0) * dt, dt, hist, tau, h, piece, plant, err);
}

typedef struct {
    double *y, *v;
    const pc_cylinder_params *p;
} cylinder_plant;

static void cylinder_piece(double start, double length, double u, void *plant, py_error *err)
{
    cylinder_plant *c = plant;
    pc_rk4_step(start, c->y, c->v, u, length, c->p, err);
}

void pc_advance_delayed(double t, double *y, double *v, const pc_history *hist, double tau, double h,
                        double max_step, const pc_cylinder_params *p, py_error *err)
{
    cylinder_plant plant = {y, v, p};
    pc_held_pieces(t, hist, tau, h, max_step, cylinder_piece, &plant, err);
}

double pc_quantize(double x, double quantum, py_error *err)
{
    double steps;
    if (quantum == 0.0)
        return x;
    steps = py_div(x, quantum, err);
    return isfinite(steps) ? quantum * py_round(steps, err) : x;
}
