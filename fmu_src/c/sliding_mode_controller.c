/* SlidingModeController, the native model: fmu_src/sliding_mode_controller.py's class in C, with the
 * law and the reference model of smc.c. The same timing contract (its docstring): fmi2DoStep(t_k, h)
 * samples y, v, r at t_k, outputs the command of that sample and advances the reference model to
 * t_k + h with r held. The memory of the sampling-aware laws (the commands sent over the last
 * floor(loop_delay) + 2 steps, the previous S, the estimate psi) is kept for every law, as there. */
#include <stdio.h>
#include <stdlib.h>

#include "model.h"
#include "smc.h"

typedef struct {
    double ym, vm;  /* the reference model's state at the next sample */
    double *sent;   /* u_(k-q-2) ... u_(k-1), oldest first */
    size_t n;       /* q + 2 */
    int have_prev;  /* S_prev is known (Python: S_prev is not None) */
    double S_prev, psi;
    int phi_known;  /* phi is the reference model's transition matrix for (am1, am2, h) = phi_for */
    double phi_for[3], phi[4];
} controller;

/* The transition matrix for (am1, am2, h): smc.c's, computed once for each new triple (a host keeps h
 * and the parameters fixed over a run, and exp, sin and cos cost as much as the rest of the step). */
static const double *transition(controller *s, double am1, double am2, double h, py_error *err)
{
    if (!(s->phi_known && s->phi_for[0] == am1 && s->phi_for[1] == am2 && s->phi_for[2] == h)) {
        pc_transition_matrix(am1, am2, h, s->phi, err);
        s->phi_known = *err == PY_OK;
        s->phi_for[0] = am1, s->phi_for[1] = am2, s->phi_for[2] = h;
    }
    return s->phi;
}

static pc_controller_params params(const pc_instance *m)
{
    const double *x = m->value;
    pc_controller_params c = {x[PC_VR_q1], x[PC_VR_q2], x[PC_VR_ff], x[PC_VR_fp], x[PC_VR_fs], x[PC_VR_p],
                              x[PC_VR_c1], x[PC_VR_delta], x[PC_VR_am1], x[PC_VR_am2], x[PC_VR_bm],
                              (int) x[PC_VR_law], x[PC_VR_M_nominal], x[PC_VR_gain_nominal],
                              x[PC_VR_estimator_gain], x[PC_VR_loop_delay], x[PC_VR_u_max]};
    return c;
}

/* sliding_mode_controller.check: why the parameters are unusable, or NULL. */
static const char *check(const pc_controller_params *c, char *buf, size_t size)
{
    static const char *const names[] = {"q1", "delta", "am1", "am2", "M_nominal", "gain_nominal", "estimator_gain"};
    const double values[] = {c->q1, c->delta, c->am1, c->am2, c->M_nominal, c->gain_nominal, c->estimator_gain};
    char text[40];
    if (c->law < PC_LAW_SAT || c->law > PC_LAW_EQUIVALENT) {
        snprintf(buf, size, "ValueError: law must be 0 (sat) or 1 (sign), 2 (implicit) or 3 (equivalent), got %d",
                 c->law);
        return buf;
    }
    for (int i = 0; i < (c->law > 1 ? 7 : 4); i++) {
        if (!(values[i] > 0.0)) {
            snprintf(buf, size, "ValueError: %s must be > 0, got %s", names[i], pc_repr(values[i], text, sizeof text));
            return buf;
        }
    }
    if (c->law > 1 && !(c->estimator_gain <= 1.0)) {
        snprintf(buf, size, "ValueError: estimator_gain must be <= 1, got %s", pc_repr(c->estimator_gain, text, sizeof text));
        return buf;
    }
    if (c->law > 1 && !(0.0 <= c->u_max && c->u_max < INFINITY)) {
        snprintf(buf, size, "ValueError: u_max must be >= 0 and finite (0: no bound beyond K), got %s",
                 pc_repr(c->u_max, text, sizeof text));
        return buf;
    }
    if (!(0.0 <= c->loop_delay && c->loop_delay <= PC_MAX_LOOP_DELAY)) {
        snprintf(buf, size, "ValueError: loop_delay must be >= 0 and <= %g steps, got %s", PC_MAX_LOOP_DELAY,
                 pc_repr(c->loop_delay, text, sizeof text));
        return buf;
    }
    return NULL;
}

static void null_sample(pc_instance *m)
{
    controller *s = m->model;
    m->value[PC_VR_ym] = s->ym, m->value[PC_VR_vm] = s->vm;
    m->value[PC_VR_u] = m->value[PC_VR_e] = m->value[PC_VR_S] = m->value[PC_VR_w] = 0.0;
}

/* _reset_memory: q + 2 zero commands for the current loop_delay (q = 0 for one do_step rejects). */
static int reset_memory(pc_instance *m)
{
    controller *s = m->model;
    double D = m->value[PC_VR_loop_delay], q = 0.0, f;
    py_error err = PY_OK;
    size_t n;
    if (0.0 <= D && D <= PC_MAX_LOOP_DELAY)
        pc_delay_split(D, &q, &f, &err);
    n = (size_t) q + 2;
    if (n != s->n) {
        double *sent = realloc(s->sent, n * sizeof *sent);
        if (!sent)
            return -1;
        s->sent = sent, s->n = n;
    }
    for (size_t i = 0; i < n; i++)
        s->sent[i] = 0.0;
    s->have_prev = 0, s->S_prev = 0.0, s->psi = 0.0;
    return 0;
}

void *pc_model_new(void) { return calloc(1, sizeof(controller)); }

void pc_model_free(void *model)
{
    free(((controller *) model)->sent);
    free(model);
}

void pc_model_reset(pc_instance *m)
{
    controller *s = m->model;
    s->ym = s->vm = 0.0;
    (void) reset_memory(m);  /* out of memory: n stays, or do_step reports it */
    null_sample(m);
}

void pc_model_setup(pc_instance *m, double start_time) { (void) m, (void) start_time; }

pc_status pc_model_exit_initialization(pc_instance *m)
{
    controller *s = m->model;
    s->ym = m->value[PC_VR_ym0], s->vm = m->value[PC_VR_vm0];
    if (reset_memory(m) != 0) {
        pc_log(&m->guard, PC_STATUS_ERROR, "fmi2ExitInitializationMode: the command buffer could not be allocated");
        return PC_STATUS_ERROR;
    }
    null_sample(m);
    return PC_STATUS_OK;
}

pc_status pc_model_do_step(pc_instance *m, double t, double h)
{
    controller *s = m->model;
    pc_controller_params c = params(m);
    double *x = m->value, ym = s->ym, vm = s->vm, psi = s->psi;
    const double *phi;
    char why[200];
    py_error err = PY_OK;
    pc_sample out;
    (void) t;
    if (check(&c, why, sizeof why))
        return pc_fail_step(m, "%s", why);
    if (s->n < 2)
        return pc_fail_step(m, "MemoryError: the command buffer could not be allocated");
    if (c.law < PC_LAW_IMPLICIT) {
        out = pc_control(x[PC_VR_y], x[PC_VR_v], x[PC_VR_r], ym, vm, &c, &err);
        if (err != PY_OK)
            return pc_fail_step(m, "%s", py_error_text(err));
        x[PC_VR_u] = out.u, x[PC_VR_e] = out.e, x[PC_VR_S] = out.S, x[PC_VR_w] = out.w;
    } else {
        out = pc_measure(x[PC_VR_y], x[PC_VR_v], x[PC_VR_r], ym, vm, &c);
        x[PC_VR_e] = out.e, x[PC_VR_S] = out.S, x[PC_VR_w] = out.w;
        out.u = pc_model_law(out.S, out.w, h, &c, s->have_prev, s->S_prev, &psi, s->sent, s->n, &err);
        if (err != PY_OK)
            return pc_fail_step(m, "%s", py_error_text(err));
        x[PC_VR_u] = out.u, s->psi = psi;
    }
    for (size_t i = 0; i + 1 < s->n; i++)
        s->sent[i] = s->sent[i + 1];
    s->sent[s->n - 1] = out.u;
    s->S_prev = out.S, s->have_prev = 1;
    x[PC_VR_ym] = ym, x[PC_VR_vm] = vm;
    phi = transition(s, c.am1, c.am2, h, &err);
    if (err == PY_OK)
        pc_reference_step(&ym, &vm, x[PC_VR_r], phi, c.am1, c.bm, &err);
    if (err != PY_OK)
        return pc_fail_step(m, "%s", py_error_text(err));
    s->ym = ym, s->vm = vm;
    return PC_STATUS_OK;
}

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
    *value = m->value[vr];
    return PC_STATUS_OK;
}

/* The FMU state: the reference model's state and the law's memory (the commands sent, S_prev, psi). */
void pc_model_save(const void *model, pc_writer *w)
{
    const controller *s = model;
    pc_put_double(w, s->ym);
    pc_put_double(w, s->vm);
    pc_put_count(w, s->n);
    for (size_t i = 0; i < s->n; i++)
        pc_put_double(w, s->sent[i]);
    pc_put_count(w, (size_t) s->have_prev);
    pc_put_double(w, s->S_prev);
    pc_put_double(w, s->psi);
}

int pc_model_restore(void *model, pc_reader *r)
{
    controller *s = model;
    size_t n;
    s->ym = pc_get_double(r);
    s->vm = pc_get_double(r);
    n = pc_get_count(r, sizeof(double));
    if (n && !(s->sent = malloc(n * sizeof *s->sent)))
        return -1;
    s->n = n;
    for (size_t i = 0; i < n; i++)
        s->sent[i] = pc_get_double(r);
    s->have_prev = pc_get_count(r, 0) != 0;
    s->S_prev = pc_get_double(r);
    s->psi = pc_get_double(r);
    return r->bad ? -1 : 0;
}
