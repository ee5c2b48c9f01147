/* PneumaticRig, the native model: fmu_src/pneumatic_rig.py's class in C, with the physics of rig.c.
 * The same lifecycle, timing contract and failures as the Python class (its docstring): outputs after
 * fmi2DoStep(t, h) are the values at t + h, all computed at the step's end (_outputs); with dead_time
 * > 0 the delivered inputs are kept and applied tau later; y is rounded to y_quantum, v to v_quantum
 * or, with v_from_y, the backward difference of the measured y over the step.
 *
 * Model Exchange (exchange.py: the nine states of rig.py, x, x_dot, p1, p2, z, opening1, opening1_rate,
 * opening2, opening2_rate; two event indicators): the derivatives are rig.c's pc_rig_derivatives of the
 * commands of u. The end stops follow rig.c's pc_rig_end_stop, which clips x to [0, stroke] and the
 * velocity into the travel after every RK4 substep, as events: the head-end indicator is x while the
 * piston moves; at x = 0 the event sets x = 0 and x_dot = max(x_dot, 0), and the piston rests there
 * (x and x_dot held, their derivatives 0) while its acceleration at rest points into the stop: the
 * indicator is then that acceleration, and it lifts off when it turns positive. The rod end likewise
 * (stroke - x; minus the acceleration). ME refuses what holds, delays or rounds (dead_time, y_quantum,
 * v_quantum, dac_bits, v_from_y) at exit initialisation, one message naming the option. */
#include <stdlib.h>

#include "plant.h"
#include "rig.h"

#define PC_MAX_DAC_BITS 52.0

typedef struct {
    double state[PC_RIG_N]; /* rig.py's state tuple; the outputs are computed from it */
    pc_history history;
    int stop;               /* Model Exchange: 0 moving, -1 resting at the head end, +1 at the rod end */
    double event_u;         /* Model Exchange: u at the last event */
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

#if PC_MODEL_EXCHANGE
static pc_status refuse_me_options(pc_instance *m);
#endif

pc_status pc_model_exit_initialization(pc_instance *m)
{
#if PC_MODEL_EXCHANGE
    if (m->guard.model_exchange && refuse_me_options(m) != PC_STATUS_OK)
        return PC_STATUS_ERROR;
    ((rig *) m->model)->stop = 0;
#endif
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

#if PC_MODEL_EXCHANGE
static void rates(pc_instance *m, double *rate, py_error *err);
#endif

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
#if PC_MODEL_EXCHANGE  /* the states that are no output, their derivatives, the indicators (exchange.py) */
    static const pc_vr locals[] = {PC_VR_x, PC_VR_x_dot, PC_VR_z, PC_VR_opening1_rate, PC_VR_opening2_rate};
    static const int index[] = {0, 1, 4, 6, 8};
    double rate[PC_RIG_N];
    py_error err = PY_OK;
    for (int i = 0; i < 5; i++)
        if (vr == locals[i])
            return *value = ((rig *) m->model)->state[index[i]], PC_STATUS_OK;
    if (vr >= PC_VR_der_x && vr < PC_VR_der_x + PC_RIG_N) {
        rates(m, rate, &err);
        *value = err ? NAN : rate[vr - PC_VR_der_x];
        return PC_STATUS_OK;
    }
#ifdef PC_VR_head_stop  /* FMI 3.0's variables of z[] (exchange.INDICATORS) */
    if (vr == PC_VR_head_stop || vr == PC_VR_rod_stop) {
        double z[PC_NZ];
        *value = pc_model_event_indicators(m, z) == PC_STATUS_OK ? z[vr - PC_VR_head_stop] : NAN;
        return PC_STATUS_OK;
    }
#endif
#endif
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

/* ---- Model Exchange (see the top of the file) */
#if PC_MODEL_EXCHANGE
static pc_status refuse_me_options(pc_instance *m)
{
    static const char *const options[] = {"dead_time", "y_quantum", "v_quantum", "dac_bits", "v_from_y"};
    static const char *const why[] = {"delay line", "quantized values", "quantized values", "D/A converter",
                                      "backward difference of a held y"};
    const pc_vr vrs[] = {PC_VR_dead_time, PC_VR_y_quantum, PC_VR_v_quantum, PC_VR_dac_bits, PC_VR_v_from_y};
    char a[40];
    for (int i = 0; i < 5; i++)
        if (m->value[vrs[i]] != 0.0) {
            pc_log(&m->guard, PC_STATUS_ERROR, "%.4sExitInitializationMode: %s = %s: Model Exchange has no %s (it is "
                   "0 there; use co-simulation)", m->guard.dialect->do_step, options[i],
                   pc_repr(m->value[vrs[i]], a, sizeof a), why[i]);
            return PC_STATUS_ERROR;
        }
    return PC_STATUS_OK;
}

/* rig.c's derivatives at the current state under the commands of u (the ME options are refused: no
 * D/A converter, no dead time); x and x_dot held while the piston rests at a stop. */
static void rates(pc_instance *m, double *rate, py_error *err)
{
    rig *s = m->model;
    pc_rig_params p = params(m);
    pc_rig_derived d = pc_rig_derive(&p, err);
    double pc1 = 0.0, pc2 = 0.0;
    if (!*err)
        pc_rig_commands(m->value[PC_VR_u], &p, &d, &pc1, &pc2, err);
    if (!*err)
        pc_rig_derivatives(s->state, pc1, pc2, &p, &d, rate, err);
    if (s->stop != 0)
        rate[0] = rate[1] = 0.0;
}

/* The acceleration at the current state as if the piston were free (its lift-off test at a stop). */
static double free_acceleration(pc_instance *m, py_error *err)
{
    rig *s = m->model;
    double rate[PC_RIG_N] = {0.0};
    int stop = s->stop;
    s->stop = 0;
    rates(m, rate, err);
    s->stop = stop;
    return rate[1];
}

static pc_status failure(pc_instance *m, const char *what, py_error err)
{
    char a[40], b[40];
    const rig *s = m->model;
    pc_log(&m->guard, err == PY_ZERO_DIVISION ? PC_STATUS_ERROR : PC_STATUS_DISCARD, "%s at x = %s, x_dot = %s: %s",
           what, pc_repr(s->state[0], a, sizeof a), pc_repr(s->state[1], b, sizeof b), py_error_text(err));
    return err == PY_ZERO_DIVISION ? PC_STATUS_ERROR : PC_STATUS_DISCARD;
}

void pc_model_set_time(pc_instance *m, double t) { (void) m, (void) t; }  /* autonomous but for u */

void pc_model_get_states(const pc_instance *m, double x[PC_NX])
{
    for (int i = 0; i < PC_RIG_N; i++)
        x[i] = ((const rig *) m->model)->state[i];
}

void pc_model_set_states(pc_instance *m, const double x[PC_NX])
{
    for (int i = 0; i < PC_RIG_N; i++)
        ((rig *) m->model)->state[i] = x[i];
    outputs(m, NULL);
}

pc_status pc_model_derivatives(pc_instance *m, double dx[PC_NX])
{
    py_error err = PY_OK;
    rates(m, dx, &err);
    return err == PY_OK ? PC_STATUS_OK : failure(m, "the derivatives", err);
}

pc_status pc_model_event_indicators(pc_instance *m, double z[PC_NZ])
{
    const rig *s = m->model;
    py_error err = PY_OK;
    double stroke = m->value[PC_VR_stroke];
    z[0] = s->stop == -1 ? free_acceleration(m, &err) : s->state[0];
    z[1] = s->stop == 1 ? -free_acceleration(m, &err) : stroke - s->state[0];
    return err == PY_OK ? PC_STATUS_OK : failure(m, "the event indicators", err);
}

/* pc_rig_end_stop's clip, then rest at the stop while the free acceleration points into it. */
pc_status pc_model_event_update(pc_instance *m, pc_event_info *info)
{
    rig *s = m->model;
    pc_rig_params p = params(m);
    double before[PC_RIG_N], acc;
    int stop = s->stop, changed = 0;
    py_error err = PY_OK;
    for (int i = 0; i < PC_RIG_N; i++)
        before[i] = s->state[i];
    pc_rig_end_stop(s->state, &p);
    s->stop = 0;
    acc = free_acceleration(m, &err);
    if (s->state[0] <= 0.0 && s->state[1] <= 0.0 && acc <= 0.0)
        s->stop = -1, s->state[0] = 0.0, s->state[1] = 0.0;
    else if (s->state[0] >= p.stroke && s->state[1] >= 0.0 && acc >= 0.0)
        s->stop = 1, s->state[0] = p.stroke, s->state[1] = 0.0;
    for (int i = 0; i < PC_RIG_N; i++)
        changed = changed || s->state[i] != before[i];
    info->values_changed = changed || s->stop != stop || m->value[PC_VR_u] != s->event_u;
    s->event_u = m->value[PC_VR_u];
    outputs(m, NULL);
    return err == PY_OK ? PC_STATUS_OK : failure(m, "the event update", err);
}
#endif
