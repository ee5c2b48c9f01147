/* What both FMI wrappers (fmi2_wrapper.c, fmi3_wrapper.c) do with an instance of model.h the same way:
 * its making, its start values, its end, and a failed step's report. */
#include <stdarg.h>
#include <stdlib.h>

#include "fmu_state.h"
#include "model.h"

pc_instance *pc_instance_new(const char *instance_name, const fmi2CallbackFunctions *functions, int logging_on)
{
    pc_instance *m = calloc(1, sizeof *m);
    if (m && pc_guard_init(&m->guard, instance_name, functions, logging_on, pc_variables, PC_N_VARIABLES) != 0) {
        free(m);
        return NULL;
    }
    return m;
}

pc_instance *pc_instance_finish(pc_instance *m, const char *function, const char *problem)
{
    if (!problem && !(m->model = pc_model_new()))
        problem = "out of memory";
    if (problem) {
        pc_log(&m->guard, fmi2Error, "%s: %s", function, problem);
        pc_guard_release(&m->guard);
        free(m);
        return NULL;
    }
    pc_instance_start(m);
    return m;
}

void pc_instance_start(pc_instance *m)
{
    for (size_t i = 0; i < PC_N_VARIABLES; i++)
        m->value[i] = pc_variables[i].start;
    m->guard.start_time = m->guard.next_time = 0.0;
    pc_model_reset(m);
}

void pc_instance_free(pc_guard *g)
{
    pc_state_free_all(g);
    pc_model_free(((pc_instance *) g)->model);
    pc_guard_release(g);
    free(g);
}

fmi2Status pc_fail_step(pc_instance *m, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(&m->guard, fmi2Error, format, args);
    va_end(args);
    return fmi2Discard;  /* the FMI 3.0 wrapper maps it to fmi3Discard */
}
