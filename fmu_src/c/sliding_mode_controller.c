/* SlidingModeController, the native model: fmu_src/sliding_mode_controller.py's class in C, with the
 * law and the reference model of smc.c. The same timing contract (its docstring): fmi2DoStep(t_k, h)
 * samples y, v, r at t_k, outputs the command of that sample and advances the reference model to
 * t_k + h with r held. */
#include <stdio.h>
#include <stdlib.h>

#include "model.h"
#include "smc.h"

typedef struct {
    double ym, vm; /* the reference model's state at the next sample */
} controller;

static pc_controller_params params(const pc_instance *m)
{
    const double *x = m->value;
    pc_controller_params c = {x[PC_VR_q1], x[PC_VR_q2], x[PC_VR_ff], x[PC_VR_fp], x[PC_VR_fs], x[PC_VR_p],
                              x[PC_VR_c1], x[PC_VR_delta], x[PC_VR_am1], x[PC_VR_am2], x[PC_VR_bm],
                              (int) x[PC_VR_law]};
    return c;
}

/* sliding_mode_controller.check: why the parameters are unusable, or NULL. */
static const char *check(const pc_controller_params *c, char *buf, size_t size)
{
    static const char *const names[] = {"q1", "delta", "am1", "am2"};
    const double values[] = {c->q1, c->delta, c->am1, c->am2};
    char text[40];
    if (c->law != PC_LAW_SAT && c->law != PC_LAW_SIGN) {
        snprintf(buf, size, "ValueError: law must be 0 (sat) or 1 (sign), got %d", c->law);
        return buf;
    }
    for (int i = 0; i < 4; i++) {
        if (!(values[i] > 0.0)) {
            snprintf(buf, size, "ValueError: %s must be > 0, got %s", names[i], pc_repr(values[i], text, sizeof text));
            return buf;
        }
    }
    return NULL;
}

static void null_sample(pc_instance *m)
{
    controller *s = m->model;
    m->value[PC_VR_ym] = s->ym, m->value[PC_VR_vm] = s->vm;
    m->value[PC_VR_u] = m->value[PC_VR_e] = m->value[PC_VR_S] = m->value[PC_VR_w] = 0.0;
}

void *pc_model_new(void) { return calloc(1, sizeof(controller)); }
void pc_model_free(void *model) { free(model); }

void pc_model_reset(pc_instance *m)
{
    controller *s = m->model;
    s->ym = s->vm = 0.0;
    null_sample(m);
}

void pc_model_setup(pc_instance *m, double start_time) { (void) m, (void) start_time; }

fmi2Status pc_model_exit_initialization(pc_instance *m)
{
    controller *s = m->model;
    s->ym = m->value[PC_VR_ym0], s->vm = m->value[PC_VR_vm0];
    null_sample(m);
    return fmi2OK;
}

fmi2Status pc_model_do_step(pc_instance *m, double t, double h)
{
    controller *s = m->model;
    pc_controller_params c = params(m);
    double *x = m->value, phi[4], ym = s->ym, vm = s->vm;
    char why[160];
    py_error err = PY_OK;
    pc_sample out;
    (void) t;
    if (check(&c, why, sizeof why))
        return pc_fail_step(m, "%s", why);
    out = pc_control(x[PC_VR_y], x[PC_VR_v], x[PC_VR_r], ym, vm, &c, &err);
    if (err != PY_OK)
        return pc_fail_step(m, "%s", py_error_text(err));
    x[PC_VR_u] = out.u, x[PC_VR_e] = out.e, x[PC_VR_S] = out.S, x[PC_VR_w] = out.w;
    x[PC_VR_ym] = ym, x[PC_VR_vm] = vm;
    pc_transition_matrix(c.am1, c.am2, h, phi, &err);
    if (err == PY_OK)
        pc_reference_step(&ym, &vm, x[PC_VR_r], phi, c.am1, c.bm, &err);
    if (err != PY_OK)
        return pc_fail_step(m, "%s", py_error_text(err));
    s->ym = ym, s->vm = vm;
    return fmi2OK;
}

fmi2Status pc_model_get_real(pc_instance *m, fmi2ValueReference vr, double *value)
{
    *value = m->value[vr];
    return fmi2OK;
}
