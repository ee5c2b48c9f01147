/* PneumaticCylinder, the native model: fmu_src/pneumatic_cylinder.py's class in C, with the physics
 * of cylinder.c. The same lifecycle, timing contract and failures as the Python class (its
 * docstring): outputs after fmi2DoStep(t, h) are the values at t + h; M, F and d are computed when
 * read; with dead_time > 0 the delivered inputs are kept and applied tau later; the outputs y, v are the
 * state rounded to y_quantum, v_quantum and the applied u is rounded to u_quantum (0: not rounded). */
#include <stdlib.h>

#include "plant.h"

typedef struct {
    double time; /* time of the current state, for d(t, y) */
    double y, v; /* the state; the outputs y, v are its measurement */
    pc_history history;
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
    pc_history_clear(&s->history);
}

void pc_model_setup(pc_instance *m, double start_time) { ((plant *) m->model)->time = start_time; }

pc_status pc_model_exit_initialization(pc_instance *m)
{
    plant *s = m->model;
    py_error err = PY_OK;
    s->y = m->value[PC_VR_y0], s->v = m->value[PC_VR_v0];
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

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
    pc_cylinder_params p = params(m);
    plant *s = m->model;
    double y = s->y;
    py_error err = PY_OK;
    switch (vr) {
    case PC_VR_M:
        *value = pc_mass(y, &p, &err);
        break;
    case PC_VR_F:
        *value = pc_friction(pc_mass(y, &p, &err), s->v, &p, &err);
        break;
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
