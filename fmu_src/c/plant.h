/* What the two plants' model files (pneumatic_cylinder.c, pneumatic_rig.c) share: the checks that
 * open their do_step, as the Python classes make them, and their dead-time history (cylinder.h's
 * pc_history) in an FMU state (fmu_state.h): the count, then the (t_j, u_j) pairs oldest first. */
#ifndef PC_PLANT_H
#define PC_PLANT_H

#include "cylinder.h"
#include "model.h"

#define PC_MAX_SUBSTEPS 1e7 /* cylinder.MAX_SUBSTEPS */

/* max_step > 0, a finite dead time >= 0, at most PC_MAX_SUBSTEPS substeps in a step of h: PC_STATUS_OK, or
 * PC_STATUS_DISCARD after Python's message. */
static inline pc_status pc_check_plant_step(pc_instance *m, double max_step, double tau, double h)
{
    char a[40];
    if (!(max_step > 0.0))
        return pc_fail_step(m, "ValueError: max_step must be > 0, got %s", pc_repr(max_step, a, sizeof a));
    if (!(0.0 <= tau && tau < INFINITY))
        return pc_fail_step(m, "ValueError: dead_time must be >= 0 and finite, got %s", pc_repr(tau, a, sizeof a));
    if (!(h / max_step <= PC_MAX_SUBSTEPS))
        return pc_fail_step(m, "ValueError: a step of %g s needs more than %g substeps of max_step = %g s", h,
                            PC_MAX_SUBSTEPS, max_step);
    return PC_STATUS_OK;
}

static inline void pc_history_save(pc_writer *w, const pc_history *hist)
{
    pc_put_count(w, hist->count);
    for (size_t i = 0; i < hist->count; i++) {
        pc_put_double(w, pc_history_t(hist, i));
        pc_put_double(w, pc_history_u(hist, i));
    }
}

/* 0, or -1 when memory runs out; the reader marks bytes that run out. */
static inline int pc_history_restore(pc_reader *r, pc_history *hist)
{
    size_t n = pc_get_count(r, 2 * sizeof(double));
    for (size_t i = 0; i < n && !r->bad; i++) {
        double t = pc_get_double(r);
        if (pc_history_append(hist, t, pc_get_double(r)) != 0)
            return -1;
    }
    return 0;
}

#endif
