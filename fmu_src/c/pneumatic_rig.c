/* PneumaticRig, the native model: fmu_src/pneumatic_rig.py's class in C, with the physics of rig.c.
 * The same lifecycle, timing contract and failures as the Python class (its docstring): outputs after
 * fmi2DoStep(t, h) are the values at t + h, all computed at the step's end (_outputs); with dead_time
 * > 0 the delivered inputs are kept and applied tau later; y is rounded to y_quantum, v to v_quantum
 * or, with v_from_y, the backward difference of the measured y over the step. */
#include <stdlib.h>

#include "plant.h"
#include "rig.h"

#define PC_MAX_DAC_BITS 52.0

typedef struct {
    double state[PC_RIG_N]; /* rig.py's state tuple; the outputs are computed from it */
    pc_history history;
} rig;

static pc_rig_params params(const pc_instance *m)
{
    const double *x = m->value;
    pc_rig_params p = {x[PC_VR_bore], x[PC_VR_rod_diameter], x[PC_VR_stroke], x[PC_VR_x0], x[PC_VR_V01],
                       x[PC_VR_V02], x[PC_VR_p_supply], x[PC_VR_p_atm], x[PC_VR_p2_rest], x[PC_VR_p_command_min],
                       x[PC_VR_p_command_max], x[PC_VR_n_poly], x[PC_VR_R_gas], x[PC_VR_T_gas], x[PC_VR_C_valve],
                       x[PC_VR_b_valve], x[PC_VR_rho0], x[PC_VR_f_v], x[PC_VR_zeta_v], x[PC_VR_dp_band],
                       x[PC_VR_kappa], x[PC_VR_F_s], x[PC_VR_F_c], x[PC_VR_v_s], x[PC_VR_sigma0], x[PC_VR_sigma1],
                       x[PC_VR_sigma2], x[PC_VR_M0], x[PC_VR_dac_bits]};
    return p;
}

/* _outputs: y, v, p1, p2, F_p, F_f, the openings and M from the state; h NULL at the start (v 0
 * with v_from_y), else the step's size for the backward difference of the measured y. */
static void outputs(pc_instance *m, const double *h)
{
    rig *s = m->model;
    double *x = m->value, y_before = x[PC_VR_y], dz;
    const double *state = s->state;
    pc_rig_params p = params(m);
    pc_rig_derived d;
    py_error err = PY_OK;  /* quantize cannot fail here: x/quantum is rounded only when finite */
    x[PC_VR_y] = pc_quantize(pc_rig_position_mm(state[0], x[PC_VR_y_offset], &p), x[PC_VR_y_quantum], &err);
    if (x[PC_VR_v_from_y] != 0.0)
        x[PC_VR_v] = h ? (x[PC_VR_y] - y_before) / *h : 0.0;
    else
        x[PC_VR_v] = pc_quantize(1000.0 * state[1], x[PC_VR_v_quantum], &err);
    x[PC_VR_p1] = state[2], x[PC_VR_p2] = state[3], x[PC_VR_opening1] = state[5], x[PC_VR_opening2] = state[7];
    x[PC_VR_M] = p.M0;
    err = PY_OK;
    d = pc_rig_derive(&p, &err);
    x[PC_VR_F_p] = err ? NAN : pc_rig_pneumatic_force(state[2], state[3], &p, &d);  /* A1 = 0: undefined */
    err = PY_OK;
    x[PC_VR_F_f] = pc_rig_lugre(state[1], state[4], &p, &dz, &err);
    if (err)  /* F_c = F_s = 0 at rest: undefined, as a state that left the reals */
        x[PC_VR_F_f] = NAN;
}

/* The rest state of the current parameters, or nan throughout when A1 = 0 (no rest pressure). */
static void rest(pc_instance *m)
{
    rig *s = m->model;
    pc_rig_params p = params(m);
    py_error err = PY_OK;
    pc_rig_derived d = pc_rig_derive(&p, &err);
    pc_rig_rest_state(&p, &d, s->state);
    if (err)
        for (int i = 0; i < PC_RIG_N; i++)
            s->state[i] = NAN;
}

void *pc_model_new(void) { return calloc(1, sizeof(rig)); }

void pc_model_free(void *model)
{
    pc_history_free(&((rig *) model)->history);
    free(model);
}

void pc_model_reset(pc_instance *m)
{
    rest(m);
    pc_history_clear(&((rig *) m->model)->history);
    outputs(m, NULL);
}

void pc_model_setup(pc_instance *m, double start_time) { (void) m, (void) start_time; }

pc_status pc_model_exit_initialization(pc_instance *m)
{
    rest(m);
    pc_history_clear(&((rig *) m->model)->history);
    outputs(m, NULL);
    return PC_STATUS_OK;
}

/* do_step's checks of the options, in the Python class's order: PC_STATUS_OK, or PC_STATUS_DISCARD after the message. */
static pc_status refuse(pc_instance *m, double h)
{
    static const char *const quanta[] = {"y_quantum", "v_quantum"};
    double max_step = m->value[PC_VR_max_step], tau = m->value[PC_VR_dead_time], bits = m->value[PC_VR_dac_bits];
    double q[2] = {m->value[PC_VR_y_quantum], m->value[PC_VR_v_quantum]};
    char a[40];
    if (pc_check_plant_step(m, max_step, tau, h) != PC_STATUS_OK)
        return PC_STATUS_DISCARD;
    if (!(0.0 <= bits && bits <= PC_MAX_DAC_BITS))
        return pc_fail_step(m, "ValueError: dac_bits must be an integer in [0, 52] (0: no D/A converter), got %.0f",
                            bits);
    for (int i = 0; i < 2; i++)
        if (!(0.0 <= q[i] && q[i] < INFINITY))
            return pc_fail_step(m, "ValueError: %s must be >= 0 and finite (0: no rounding), got %s", quanta[i],
                                pc_repr(q[i], a, sizeof a));
    return PC_STATUS_OK;
}

pc_status pc_model_do_step(pc_instance *m, double t, double h)
{
    char x[40], v[40], p1[40], p2[40];
    rig *s = m->model;
    double max_step = m->value[PC_VR_max_step], tau = m->value[PC_VR_dead_time], state[PC_RIG_N];
    pc_rig_params p = params(m);
    py_error err = PY_OK;
    int finite = 1;
    if (refuse(m, h) != PC_STATUS_OK)
        return PC_STATUS_DISCARD;
    for (int i = 0; i < PC_RIG_N; i++)
        state[i] = s->state[i];
    if (tau == 0.0) {
        pc_rig_advance(state, m->value[PC_VR_u], h, max_step, &p, &err);
    } else {
        if (pc_history_append(&s->history, t, m->value[PC_VR_u]) != 0)
            return pc_fail_step(m, "MemoryError: the dead-time buffer could not grow");
        pc_prune_history(&s->history, t, tau);
        pc_rig_advance_delayed(t, state, &s->history, tau, h, max_step, &p, &err);
    }
    for (int i = 0; i < PC_RIG_N; i++) {
        if (err)  /* ValueError, OverflowError, ZeroDivisionError: the state has left the reals */
            state[i] = NAN;
        finite = finite && isfinite(state[i]);
        s->state[i] = state[i];
    }
    if (!finite)
        return pc_fail_step(m, "ArithmeticError: rig state diverged in the step from t=%g: x=%s, v=%s, p1=%s, p2=%s", t,
                            pc_repr(state[0], x, sizeof x), pc_repr(state[1], v, sizeof v),
                            pc_repr(state[2], p1, sizeof p1), pc_repr(state[3], p2, sizeof p2));
    outputs(m, &h);
    return PC_STATUS_OK;
}

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
    *value = m->value[vr];
    return PC_STATUS_OK;
}

/* The FMU state: the rig's state and the whole dead-time history, oldest first. The previous measured y
 * (v_from_y's backward difference) is the output y, saved with the values. */
void pc_model_save(const void *model, pc_writer *w)
{
    const rig *s = model;
    for (int i = 0; i < PC_RIG_N; i++)
        pc_put_double(w, s->state[i]);
    pc_history_save(w, &s->history);
}

int pc_model_restore(void *model, pc_reader *r)
{
    rig *s = model;
    for (int i = 0; i < PC_RIG_N; i++)
        s->state[i] = pc_get_double(r);
    if (pc_history_restore(r, &s->history) != 0)
        return -1;
    return r->bad ? -1 : 0;
}
