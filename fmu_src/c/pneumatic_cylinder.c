/* PneumaticCylinder, the native model: fmu_src/pneumatic_cylinder.py's class in C, with the physics
 * of cylinder.c. The same lifecycle, timing contract and failures as the Python class (its
 * docstring): outputs after fmi2DoStep(t, h) are the values at t + h; M, F and d are computed when
 * read; with dead_time > 0 the delivered inputs are kept and applied tau later; the outputs y, v are the
 * state rounded to y_quantum, v_quantum and the applied u is rounded to u_quantum (0: not rounded).
 * der(y), der(v) are the state's derivatives, computed when read.
 *
 * Model Exchange (a host's solver integrates y' = v, v' = a): the states are y and v, the outputs y, v
 * are the states themselves (dead_time and the quanta are refused: they need a delay line or a held
 * value). The friction's sign(v) is not read from the continuous v but is the mode fixed at the last
 * event, so that the right-hand side is smooth between events (as Modelica's event semantics and the
 * Reference FMUs' BouncingBall do). F_s = friction_coulomb*M + friction_stribeck is the friction at
 * rest (F(M, 0+)), the drive is gain*(u + d):
 *   sliding (mode +1 or -1): F = (friction_coulomb*M + friction_stribeck*exp(-mode*v/stribeck_velocity))*mode,
 *     the event indicator z = v (its sign change is a velocity reversal);
 *   STUCK (F_s > 0 holds the piston: |drive| < F_s): y' = v' = 0, v = 0, F = 0 (the formula's value at
 *     v = 0), z = |drive| - F_s (it breaks away when z crosses 0);
 *   FREE (at rest where there is no friction at rest, F_s <= 0, and no drive): the co-simulation formula
 *     with sign(v) of the continuous v, z = v. The piston stays at rest while the drive is 0 and moves
 *     off with the drive's sign; a solver sees no event there (z leaves 0 without changing sign, and
 *     v = 0 repels, so the right-hand side is smooth along the motion): the next event fixes its direction.
 * At an event (event_mode below): a direction that still agrees with v (mode*v > 0) stays; a piston
 * STUCK or FREE with v != 0 takes sign(v); otherwise (v crossed 0, or at rest) it is STUCK (v set to 0)
 * when |drive| < F_s, else it moves with sign(drive), or is FREE when the drive is 0. The
 * co-simulation RK4 approaches the same solution as max_step -> 0 (its sign(v) chatters about v = 0
 * where this one sticks). */
#include <stdlib.h>

#include "plant.h"

enum { STUCK = 0, FREE = 2 }; /* the modes beside the directions +1 and -1 */

typedef struct {
    double time; /* time of the current state, for d(t, y) */
    double y, v; /* the state; the outputs y, v are its measurement */
    pc_history history;
    int mode;    /* Model Exchange: since the last event, the friction's direction (+1, -1), STUCK or FREE */
    double event_u; /* Model Exchange: u at the last event */
} plant;

static pc_cylinder_params params(const pc_instance *m)
{
    const double *x = m->value;
    pc_cylinder_params p = {x[PC_VR_M0], x[PC_VR_M1], x[PC_VR_gain], x[PC_VR_friction_coulomb],
                            x[PC_VR_friction_stribeck], x[PC_VR_stribeck_velocity], x[PC_VR_disturbance_amplitude]};
    return p;
}

void *pc_model_new(void) { return calloc(1, sizeof(plant)); }

void pc_model_free(void *model)
{
    pc_history_free(&((plant *) model)->history);
    free(model);
}

void pc_model_reset(pc_instance *m)
{
    plant *s = m->model;
    s->time = 0.0;
    s->y = s->v = 0.0;
    s->mode = FREE;
    pc_history_clear(&s->history);
}

void pc_model_setup(pc_instance *m, double start_time) { ((plant *) m->model)->time = start_time; }

static int event_mode(pc_instance *m, py_error *err);
static pc_status refuse_me_options(pc_instance *m);

pc_status pc_model_exit_initialization(pc_instance *m)
{
    plant *s = m->model;
    py_error err = PY_OK;
    s->y = m->value[PC_VR_y0], s->v = m->value[PC_VR_v0];
    if (m->guard.model_exchange) {
        py_error ignored = PY_OK;  /* a formula that fails fails again in the first derivatives */
        m->value[PC_VR_y] = s->y, m->value[PC_VR_v] = s->v;
        s->mode = FREE;
        s->mode = event_mode(m, &ignored);
        s->event_u = m->value[PC_VR_u];
        return refuse_me_options(m);
    }
    m->value[PC_VR_y] = pc_quantize(s->y, m->value[PC_VR_y_quantum], &err);
    m->value[PC_VR_v] = pc_quantize(s->v, m->value[PC_VR_v_quantum], &err);
    pc_history_clear(&s->history);
    if (err != PY_OK) {
        pc_log(&m->guard, PC_STATUS_ERROR, "fmi2ExitInitializationMode: %s", py_error_text(err));
        return PC_STATUS_ERROR;
    }
    return PC_STATUS_OK;
}

pc_status pc_model_do_step(pc_instance *m, double t, double h)
{
    char a[40], b[40];
    plant *s = m->model;
    static const char *const quanta[] = {"y_quantum", "v_quantum", "u_quantum"};
    double max_step = m->value[PC_VR_max_step], tau = m->value[PC_VR_dead_time];
    double y = s->y, v = s->v, u;
    double q[3] = {m->value[PC_VR_y_quantum], m->value[PC_VR_v_quantum], m->value[PC_VR_u_quantum]};
    pc_cylinder_params p = params(m);
    py_error err = PY_OK;
    if (pc_check_plant_step(m, max_step, tau, h) != PC_STATUS_OK)
        return PC_STATUS_DISCARD;
    for (int i = 0; i < 3; i++)
        if (!(0.0 <= q[i] && q[i] < INFINITY))
            return pc_fail_step(m, "ValueError: %s must be >= 0 and finite (0: no rounding), got %s", quanta[i],
                                pc_repr(q[i], a, sizeof a));
    u = pc_quantize(m->value[PC_VR_u], q[2], &err);
    if (err != PY_OK)
        return pc_fail_step(m, "%s", py_error_text(err));
    if (tau == 0.0) {
        pc_advance(t, &y, &v, u, h, max_step, &p, &err);
    } else {
        if (pc_history_append(&s->history, t, u) != 0)
            return pc_fail_step(m, "MemoryError: the dead-time buffer could not grow");
        pc_prune_history(&s->history, t, tau);
        pc_advance_delayed(t, &y, &v, &s->history, tau, h, max_step, &p, &err);
    }
    if (err == PY_ZERO_DIVISION)  /* not caught by the Python class: the step fails, the state stays */
        return pc_fail_step(m, "%s", py_error_text(err));
    if (err != PY_OK)  /* ValueError, OverflowError: the state has left the reals */
        y = v = NAN;
    s->y = m->value[PC_VR_y] = y, s->v = m->value[PC_VR_v] = v;
    if (!(isfinite(y) && isfinite(v)))
        return pc_fail_step(m, "ArithmeticError: plant state diverged in the step from t=%g: y=%s, v=%s", t,
                            pc_repr(y, a, sizeof a), pc_repr(v, b, sizeof b));
    y = pc_quantize(y, q[0], &err);
    v = pc_quantize(v, q[1], &err);
    if (err != PY_OK)  /* as in Python: the outputs stay the state */
        return pc_fail_step(m, "%s", py_error_text(err));
    m->value[PC_VR_y] = y, m->value[PC_VR_v] = v;
    s->time = t + h;
    return PC_STATUS_OK;
}

static double me_friction(const pc_instance *m, const pc_cylinder_params *p, py_error *err);
#if PC_MODEL_EXCHANGE
static double me_acceleration(const pc_instance *m, const pc_cylinder_params *p, py_error *err);
static double me_indicator(const pc_instance *m, py_error *err);
#endif

#if PC_MODEL_EXCHANGE
/* The input applied at the current state in co-simulation: u rounded to u_quantum, or with dead time the
 * input delivered dead_time earlier (the one the next step starts with). */
static double applied_input(const pc_instance *m, py_error *err)
{
    const plant *s = m->model;
    double tau = m->value[PC_VR_dead_time];
    if (tau > 0.0)
        return pc_applied_input(&s->history, s->time - tau);
    return pc_quantize(m->value[PC_VR_u], m->value[PC_VR_u_quantum], err);
}
#endif

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
    pc_cylinder_params p = params(m);
    plant *s = m->model;
    double y = s->y;
    int me = m->guard.model_exchange;
    py_error err = PY_OK;
    switch (vr) {
    case PC_VR_M:
        *value = pc_mass(y, &p, &err);
        break;
    case PC_VR_F:
        *value = me ? me_friction(m, &p, &err) : pc_friction(pc_mass(y, &p, &err), s->v, &p, &err);
        break;
#if PC_MODEL_EXCHANGE  /* FMI 2.0: the states' derivatives (exchange.py) */
    case PC_VR_der_y:
        *value = s->v;
        break;
    case PC_VR_der_v:
        *value = me ? me_acceleration(m, &p, &err) : pc_acceleration(s->time, y, s->v, applied_input(m, &err), &p, &err);
        break;
#endif
#ifdef PC_VR_event_indicator  /* FMI 3.0's variable of z[0] (exchange.INDICATORS) */
    case PC_VR_event_indicator:
        *value = me_indicator(m, &err);
        break;
#endif
    case PC_VR_d:
        *value = pc_disturbance(s->time, y, &p, &err);
        break;
    default:
        *value = m->value[vr];
    }
    if (err != PY_OK)  /* pneumatic_cylinder._or_nan: undefined where Python raises */
        *value = NAN;
    return PC_STATUS_OK;
}

/* The FMU state: time, y, v and the whole dead-time history, oldest first. */
void pc_model_save(const void *model, pc_writer *w)
{
    const plant *s = model;
    pc_put_double(w, s->time);
    pc_put_double(w, s->y);
    pc_put_double(w, s->v);
    pc_history_save(w, &s->history);
}

int pc_model_restore(void *model, pc_reader *r)
{
    plant *s = model;
    s->time = pc_get_double(r);
    s->y = pc_get_double(r);
    s->v = pc_get_double(r);
    if (pc_history_restore(r, &s->history) != 0)
        return -1;
    return r->bad ? -1 : 0;
}

/* ---- Model Exchange (see the top of the file) */

static pc_status refuse_me_options(pc_instance *m)
{
    static const char *const options[] = {"dead_time", "y_quantum", "v_quantum", "u_quantum"};
    static const pc_vr vrs[] = {PC_VR_dead_time, PC_VR_y_quantum, PC_VR_v_quantum, PC_VR_u_quantum};
    char a[40];
    for (int i = 0; i < 4; i++)
        if (m->value[vrs[i]] != 0.0) {
            pc_log(&m->guard, PC_STATUS_ERROR, "%.4sExitInitializationMode: %s = %s: Model Exchange has no %s (it is 0 there; use co-simulation)",
                   m->guard.dialect->do_step, options[i], pc_repr(m->value[vrs[i]], a, sizeof a), i ? "quantized values" : "delay line");
            return PC_STATUS_ERROR;
        }
    return PC_STATUS_OK;
}

/* The drive gain*(u + d) and the friction at rest F_s (F(M, 0+)) at the current state. */
static void at_rest(const pc_instance *m, const pc_cylinder_params *p, double *drive, double *rest, py_error *err)
{
    const plant *s = m->model;
    *drive = pc_drive(s->time, s->y, m->value[PC_VR_u], p, err);
    *rest = pc_friction_with(pc_mass(s->y, p, err), 0.0, 1.0, p, err);
}

/* The mode after an event (the rule at the top); may set v to 0 (the caller reports the change). */
static int event_mode(pc_instance *m, py_error *err)
{
    plant *s = m->model;
    pc_cylinder_params p = params(m);
    double drive, rest;
    if ((s->mode == 1 || s->mode == -1) && s->mode * s->v > 0.0)
        return s->mode;
    if ((s->mode == STUCK || s->mode == FREE) && s->v != 0.0)
        return (int) pc_sign(s->v);
    at_rest(m, &p, &drive, &rest, err);
    if (rest > 0.0 && fabs(drive) < rest) {  /* z < 0: at z = 0 (where a solver stops) it breaks away */
        s->v = m->value[PC_VR_v] = 0.0;
        return STUCK;
    }
    return drive != 0.0 ? (int) pc_sign(drive) : FREE;  /* FREE: no friction at rest and no drive */
}

/* F with the mode's direction: 0 when stuck, as the formula's sign(0) = 0 gives at rest (so that F, as in
 * co-simulation, never depends on u). */
static double me_friction(const pc_instance *m, const pc_cylinder_params *p, py_error *err)
{
    const plant *s = m->model;
    if (s->mode == FREE)
        return pc_friction(pc_mass(s->y, p, err), s->v, p, err);
    return pc_friction_with(pc_mass(s->y, p, err), s->mode * s->v, s->mode, p, err);
}


#if PC_MODEL_EXCHANGE
static double me_acceleration(const pc_instance *m, const pc_cylinder_params *p, py_error *err)
{
    const plant *s = m->model;
    if (s->mode == STUCK)
        return 0.0;
    if (s->mode == FREE)
        return pc_acceleration(s->time, s->y, s->v, m->value[PC_VR_u], p, err);
    return pc_acceleration_with(s->time, s->y, s->mode * s->v, s->mode, m->value[PC_VR_u], p, err);
}

void pc_model_set_time(pc_instance *m, double t) { ((plant *) m->model)->time = t; }

void pc_model_get_states(const pc_instance *m, double x[PC_NX])
{
    const plant *s = m->model;
    x[0] = s->y, x[1] = s->v;
}

void pc_model_set_states(pc_instance *m, const double x[PC_NX])
{
    plant *s = m->model;
    s->y = m->value[PC_VR_y] = x[0];
    s->v = m->value[PC_VR_v] = x[1];
}

/* A formula's failure at the current state: an error for a division by zero (a parameter: M = 0,
 * stribeck_velocity = 0), else a discard (the host's step left the reals: a smaller one may do). */
static pc_status me_failure(pc_instance *m, const char *what, py_error err)
{
    char a[40], b[40];
    const plant *s = m->model;
    pc_log(&m->guard, err == PY_ZERO_DIVISION ? PC_STATUS_ERROR : PC_STATUS_DISCARD, "%s at t = %g, y = %s, v = %s: %s",
           what, s->time, pc_repr(s->y, a, sizeof a), pc_repr(s->v, b, sizeof b), py_error_text(err));
    return err == PY_ZERO_DIVISION ? PC_STATUS_ERROR : PC_STATUS_DISCARD;
}

pc_status pc_model_derivatives(pc_instance *m, double dx[PC_NX])
{
    pc_cylinder_params p = params(m);
    py_error err = PY_OK;
    dx[0] = ((plant *) m->model)->v;
    dx[1] = me_acceleration(m, &p, &err);
    return err == PY_OK ? PC_STATUS_OK : me_failure(m, "the derivatives", err);
}

/* z[0]: v while sliding (a reversal), |drive| - F_s while stuck (the breakaway). */
static double me_indicator(const pc_instance *m, py_error *err)
{
    const plant *s = m->model;
    pc_cylinder_params p = params(m);
    double drive, rest;
    if (s->mode != STUCK)
        return s->v;
    at_rest(m, &p, &drive, &rest, err);
    return fabs(drive) - rest;
}

pc_status pc_model_event_indicators(pc_instance *m, double z[PC_NZ])
{
    py_error err = PY_OK;
    z[0] = me_indicator(m, &err);
    return err == PY_OK ? PC_STATUS_OK : me_failure(m, "the event indicator", err);
}

/* valuesOfContinuousStatesChanged also when the right-hand side jumped (a new mode, a new u): a solver
 * that restarts only then (fmusim's) must not carry its history across the jump. */
pc_status pc_model_event_update(pc_instance *m, pc_event_info *info)
{
    plant *s = m->model;
    double v = s->v;
    int mode = s->mode;
    py_error err = PY_OK;
    s->mode = event_mode(m, &err);
    info->values_changed = s->v != v || s->mode != mode || m->value[PC_VR_u] != s->event_u;
    s->event_u = m->value[PC_VR_u];
    return err == PY_OK ? PC_STATUS_OK : me_failure(m, "the event update", err);
}
#endif
