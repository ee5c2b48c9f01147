/* The master's stepping loop in C: runs a block of communication steps with no Python of the
 * master's own between them (cosim/kernel.py compiles and loads it). The coupling algorithm is not
 * written here: the loop receives the run's schedule (cosim/schedule.py, its single definition) as an
 * array of (op, unit) items and makes each step's calls in that order.
 *
 * Per step k of a block (row i = k - k0):
 *   1. every driven input slot gets drive[i][d] (master-side signals, computed per block);
 *   2. every item of the schedule, in order: PC_SET_INPUTS copies the unit's links (input slot <-
 *      output slot) and calls fmi2SetReal of its input port, PC_DO_STEP calls fmi2DoStep(t_k, step),
 *      PC_READ_OUTPUTS calls fmi2GetReal of its output port;
 *   3. every Integer / Boolean read: fmi2GetInteger or fmi2GetBoolean of one instance's port (none
 *      in a system whose observers read only Reals);
 *   4. tap[i][j] = *taps[j] (the Real values the observers read after the step), then
 *      tap[i][n_taps + j] = *itaps[j] (the Integer and Boolean ones, as doubles: exact for 32 bits);
 *   5. a watched tap that is not finite ends the block after this step.
 * t_k = t0 + k*h, computed from the integer k exactly as the Python loop does.
 *
 * Only plain C and the FMI calling conventions: no Python headers (the FMUs' own Python runs inside
 * the fmi2 calls, in this thread, with the GIL held by the caller).
 *
 * A unit with fmi3 = 1 is an FMI 3.0 instance: the same three calls are fmi3SetFloat64 and
 * fmi3GetFloat64 (with nValues = n) and fmi3DoStep, which writes its four output arguments into the
 * instance's own pc_step_outputs (fmi/instance3.py DoStepOutputs). When its terminateSimulation comes
 * back true, the block stops at that call as at a failed one (PC_FAILED, with the call's status): the
 * instance then raises its request to end the simulation, as an FMI 2.0 instance does for its
 * fmi2Discard (fmi/protocol.py), and the master completes the step (cosim/stops.py).
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>

typedef int (*pc_set_get)(void *component, const unsigned int *vr, size_t n, double *values);
typedef int (*pc_do_step)(void *component, double t, double h, int no_set_prior_state);
typedef int (*pc_get_int)(void *component, const unsigned int *vr, size_t n, int *values);
typedef int (*pc_get_int3)(void *component, const unsigned int *vr, size_t n, void *values, size_t n_values);
typedef int (*pc_set_get3)(void *component, const unsigned int *vr, size_t n, double *values, size_t n_values);
typedef int (*pc_do_step3)(void *component, double t, double h, bool no_set_prior_state, bool *event_handling_needed,
                           bool *terminate_simulation, bool *early_return, double *last_successful_time);

typedef struct {
    double *dst;
    const double *src;
} pc_copy;

typedef struct {  /* fmi3DoStep's output arguments */
    bool event_handling_needed;
    bool terminate_simulation;
    bool early_return;
    double last_successful_time;
} pc_step_outputs;

typedef struct {
    void *component;
    pc_set_get set_real;  /* NULL when the unit has no Real inputs */
    const unsigned int *set_vr;
    size_t n_set;
    double *set_values;
    pc_do_step do_step;
    pc_set_get get_real;  /* NULL when the unit has no Real outputs */
    const unsigned int *get_vr;
    size_t n_get;
    double *get_values;
    const pc_copy *links;
    size_t n_links;
    int fmi3;             /* the calls are FMI 3.0's (see the top of the file) */
    pc_step_outputs *step_outputs;  /* FMI 3.0: where fmi3DoStep writes its output arguments */
} pc_unit;

/* One fmi2GetInteger or fmi2GetBoolean (fmi2Integer and fmi2Boolean are int) after every step, or
 * FMI 3.0's fmi3GetInt32 or fmi3GetBoolean (fmi3Boolean is bool: read into flags, then copied). */
typedef struct {
    void *component;
    pc_get_int get;
    const unsigned int *vr;
    size_t n;
    int *values;
    long unit;  /* index into units, for the failure */
    int call;   /* 3 fmi2GetInteger, 4 fmi2GetBoolean */
    int fmi3;   /* fmi3GetInt32 (int32 is int) or fmi3GetBoolean, with nValues = n */
    bool *flags; /* fmi3GetBoolean's one-byte values, copied into values after the call (else NULL) */
} pc_get;

/* One operation of the schedule; op is also the index of the call in fmi.protocol.LOOP_CALLS. */
enum { PC_SET_INPUTS = 0, PC_DO_STEP = 1, PC_READ_OUTPUTS = 2 };

typedef struct {
    int op;
    size_t unit;  /* index into units */
} pc_op;

typedef struct {
    const pc_unit *units;
    size_t n_units;
    const pc_op *ops;  /* the schedule of one step */
    size_t n_ops;
    double *const *drives;  /* input slots written from drive[i] before each step */
    size_t n_drives;
    const double *const *taps;  /* slots copied into tap[i] after each step */
    size_t n_taps;
    const size_t *watch;  /* indices into taps that must stay finite */
    size_t n_watch;
    const pc_get *gets;  /* Integer and Boolean reads */
    size_t n_gets;
    const int *const *itaps;  /* int slots copied into tap[i][n_taps ..] after each step */
    size_t n_itaps;
} pc_loop;

/* Where a block stopped early: the failing call (unit index, 0 set / 1 step / 2 get / 3 get integer
 * / 4 get boolean, its status), or the fmi3DoStep that asked to terminate the simulation. */
typedef struct {
    long unit;
    int call;
    int status;
} pc_failure;

enum { PC_DONE = 0, PC_FAILED = 1, PC_NOT_FINITE = 2 };

static int fail(pc_failure *out, size_t unit, int call, int status)
{
    out->unit = (long)unit;
    out->call = call;
    out->status = status;
    return PC_FAILED;
}

static void copy_links(const pc_unit *u)
{
    for (size_t j = 0; j < u->n_links; j++)
        *u->links[j].dst = *u->links[j].src;
}

static int set_real(const pc_unit *u)
{
    return u->fmi3 ? ((pc_set_get3)u->set_real)(u->component, u->set_vr, u->n_set, u->set_values, u->n_set)
                   : u->set_real(u->component, u->set_vr, u->n_set, u->set_values);
}

static int get_real(const pc_unit *u)
{
    return u->fmi3 ? ((pc_set_get3)u->get_real)(u->component, u->get_vr, u->n_get, u->get_values, u->n_get)
                   : u->get_real(u->component, u->get_vr, u->n_get, u->get_values);
}

static int do_step(const pc_unit *u, double t, double step)
{
    pc_step_outputs *o = u->step_outputs;
    if (!u->fmi3)
        return u->do_step(u->component, t, step, 1);
    return ((pc_do_step3)u->do_step)(u->component, t, step, true, &o->event_handling_needed,
                                     &o->terminate_simulation, &o->early_return, &o->last_successful_time);
}

/* A step's end for the block: a failed status, or FMI 3.0's request to terminate the simulation. */
static int ends_block(const pc_unit *u, int s)
{
    return s > 1 || (u->fmi3 && u->step_outputs->terminate_simulation);
}

/* One step: the schedule's calls in order, each status checked; the failing call's index in
 * LOOP_CALLS is its op. */
static int step_schedule(const pc_loop *L, double t, double step, pc_failure *out)
{
    for (size_t o = 0; o < L->n_ops; o++) {
        const pc_op *op = L->ops + o;
        const pc_unit *u = L->units + op->unit;
        int s = 0;
        switch (op->op) {
        case PC_SET_INPUTS:
            copy_links(u);
            if (u->set_real && (s = set_real(u)) > 1)
                return fail(out, op->unit, op->op, s);
            break;
        case PC_DO_STEP:
            if (ends_block(u, s = do_step(u, t, step)))
                return fail(out, op->unit, op->op, s);
            break;
        case PC_READ_OUTPUTS:
            if (u->get_real && (s = get_real(u)) > 1)
                return fail(out, op->unit, op->op, s);
            break;
        }
    }
    return PC_DONE;
}

static int get_discrete(const pc_loop *L, pc_failure *out)
{
    for (size_t g = 0; g < L->n_gets; g++) {
        const pc_get *d = L->gets + g;
        int s;
        if (d->fmi3)
            s = ((pc_get_int3)d->get)(d->component, d->vr, d->n, d->flags ? (void *)d->flags : (void *)d->values, d->n);
        else
            s = d->get(d->component, d->vr, d->n, d->values);
        if (s > 1)
            return fail(out, (size_t)d->unit, d->call, s);
        if (d->flags)
            for (size_t j = 0; j < d->n; j++)
                d->values[j] = d->flags[j];
    }
    return PC_DONE;
}

/* Run steps k0 .. k0 + m - 1 with step size `step` (h, or the grid's shorter last step).
 * drive: m rows of n_drives values; tap: m rows of n_taps + n_itaps values, filled here.
 * Returns PC_DONE, PC_FAILED (the failing call, or the fmi3DoStep that asked to terminate, in *out;
 * *done steps completed before it) or
 * PC_NOT_FINITE (a watched tap of step k0 + *done - 1 is not finite; its row is written). */
int pc_run(const pc_loop *L, double t0, double h, double step, long k0, long m,
           const double *drive, double *tap, long *done, pc_failure *out)
{
    for (long i = 0; i < m; i++) {
        const double *d = drive + (size_t)i * L->n_drives;
        double *row = tap + (size_t)i * (L->n_taps + L->n_itaps);
        size_t j;
        *done = i;
        for (j = 0; j < L->n_drives; j++)
            *L->drives[j] = d[j];
        if (step_schedule(L, t0 + (double)(k0 + i) * h, step, out) != PC_DONE)
            return PC_FAILED;
        if (L->n_gets && get_discrete(L, out) != PC_DONE)
            return PC_FAILED;
        for (j = 0; j < L->n_taps; j++)
            row[j] = *L->taps[j];
        for (j = 0; j < L->n_itaps; j++)
            row[L->n_taps + j] = (double)*L->itaps[j];
        *done = i + 1;
        for (j = 0; j < L->n_watch; j++)
            if (!isfinite(row[L->watch[j]]))
                return PC_NOT_FINITE;
    }
    return PC_DONE;
}
