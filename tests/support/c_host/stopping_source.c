/* A test model: SignalSource (fmu_src/c/signal_source.c) that asks to terminate the simulation once a
 * step reaches PC_STOP_AT, through the guard's terminate_requested (fmi3DoStep's terminateSimulation).
 * Compiled by tests/test_fmu_stop.py with an FMI 3.0 FMU's sources/ in place of signal_source.c. */
#define pc_model_do_step pc_source_do_step
#include "signal_source.c"
#undef pc_model_do_step

pc_status pc_model_do_step(pc_instance *m, double t, double h)
{
    pc_status status = pc_source_do_step(m, t, h);
    if (t + h >= PC_STOP_AT)
        m->guard.terminate_requested = 1;
    return status;
}
