"""A tiny pythonfmu 0.7.0 slave for tests/test_fmu_stop.py: it counts its steps and, at the first step at
or after stop_at, returns False from do_step. pythonfmu then returns fmi2Discard and answers
fmi2GetBooleanStatus(fmi2Terminated) with true: the FMU asks to end the simulation. With fail = 1 it
first logs an error, as pneucosim's own FMUs do when a step fails (fmu_src/fmi_support.guarded)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class Stopper(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count = 0
        self.stop_at = 1e300
        self.fail = 0
        self.register_variable(Integer("count", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Integer("fail", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        if current_time >= self.stop_at:
            if self.fail:
                self.log("the stopper failed", Fmi2Status.error)
            return False
        self.count += 1
        return True
