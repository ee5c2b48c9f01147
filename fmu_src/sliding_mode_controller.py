"""SlidingModeController: the robust SMC of Song & Ishida (1997) as an FMI 2.0 co-simulation slave.

Lifecycle (FMI 2.0): instantiate -> set parameters -> enter/exit initialization (reference state
becomes (ym0, vm0), outputs are a null sample with u = 0) -> do_step(t_k, h) ... -> terminate.

Timing contract: do_step(t_k, h) samples the inputs y, v, r as they are at t_k, computes the command
u = law(y, v, r, ym, vm) and then advances the reference model exactly to t_k + h with r held.
After do_step every output (u, ym, vm, e, S, w) holds the values of the sample taken at t_k, and u
is meant to be held on [t_k, t_k + h). No output depends directly on an input, so a master that steps
the controller before the plant (Gauss-Seidel [controller, plant]) gives ZOH sampling without delay,
and Jacobi gives one step of computation delay. (Gauss-Seidel [plant, controller] is not delayed in
the feedback path: the controller's step from t_(k-1) already sees the plant at t_k; only r and the
reference model are one step late.)
The law and the reference model are in smc.py.

The sampling-aware laws (law 2 implicit, 3 equivalent) keep a state across steps: the commands sent
over the last floor(loop_delay) + 2 steps (0 before the first) and, for the estimator, the previous S
and the estimate ψ. That state is kept for every law (a law changed by an event starts from the
recent commands); only the equivalent law updates ψ. loop_delay is fixed: it sizes the buffer.
"""
from operator import attrgetter

from pythonfmu import Fmi2Slave

from fmi_support import default_experiment, FastAccess, guarded, register_all
from smc import (DELTA_RULE, LAW_IMPLICIT, MAX_LOOP_DELAY, START_CONTROLLER, ControllerParams, check, control, delay_split, measure, model_law,
                 reference_step, transition_matrix)

VARIABLES = (
    ("y", "Real", "input", "continuous", "mm", "measured position"),
    ("v", "Real", "input", "continuous", "mm/s", "measured velocity"),
    ("r", "Real", "input", "continuous", "mm", "reference input of the reference model"),
    ("u", "Real", "output", "discrete", "1", "command u = -(1/q1)*sat(S/delta)*w (or sign(S)), held over the step"),
    ("ym", "Real", "output", "discrete", "mm", "reference model position at the sample"),
    ("vm", "Real", "output", "discrete", "mm/s", "reference model velocity at the sample"),
    ("e", "Real", "output", "discrete", "mm", "tracking error e = y - ym at the sample"),
    ("S", "Real", "output", "discrete", "mm/s", "sliding variable S = c1*e + de/dt at the sample"),
    ("w", "Real", "output", "discrete", "mm/s2", "bounding function w(t) of eq. 18 at the sample"),
    ("q1", "Real", "parameter", "tunable", "mm/s2", "lower bound of the input gain Q (eq. 8a, printed 1/M) per unit command: w/q1 is a command"),
    ("q2", "Real", "parameter", "tunable", "mm/s2", "upper bound of the input gain Q (eq. 8a, printed 1/M) per unit command"),
    ("ff", "Real", "parameter", "tunable", "s/mm", "friction bound coefficient of |v| (eq. 8b), in command units"),
    ("fp", "Real", "parameter", "tunable", "1/mm", "friction bound coefficient of |y| (eq. 8b), in command units"),
    ("fs", "Real", "parameter", "tunable", "1", "constant friction bound (eq. 8b), in command units"),
    ("p", "Real", "parameter", "tunable", "1", "disturbance bound |d| <= |p| (eq. 8c)"),
    ("c1", "Real", "parameter", "tunable", "1/s", "surface slope: S = c1*e + de/dt"),
    ("delta", "Real", "parameter", "tunable", "mm/s", f"boundary layer thickness of the sat law (law = 0); {DELTA_RULE}"),
    ("am1", "Real", "parameter", "tunable", "1/s2", "reference model stiffness"),
    ("am2", "Real", "parameter", "tunable", "1/s", "reference model damping"),
    ("bm", "Real", "parameter", "tunable", "1/s2", "reference model input gain"),
    ("law", "Integer", "parameter", "tunable", None, "0: sat(S/delta), Theorem 3.2; 1: sign(S), Theorem 3.1; 2: implicit Euler sign law; 3: discrete equivalent control"),
    ("M_nominal", "Real", "parameter", "tunable", "kg", "nominal mass of the laws 2, 3: b_hat = gain_nominal/M_nominal (the lightest load, so b_hat >= b)"),
    ("gain_nominal", "Real", "parameter", "tunable", "mN", "nominal input gain of the laws 2, 3"),
    ("estimator_gain", "Real", "parameter", "tunable", "1", "low-pass gain lambda of the disturbance estimate of law 3, 0 < lambda <= 1"),
    ("loop_delay", "Real", "parameter", "fixed", "1", "loop delay D in steps from a command to the plant (coupling + dead time/h), predicted over by the laws 2, 3"),
    ("u_max", "Real", "parameter", "tunable", "1", "bound on |u| of the laws 2, 3 beside K = w/q1 (0: none beyond K)"),
    ("ym0", "Real", "parameter", "fixed", "mm", "initial reference position"),
    ("vm0", "Real", "parameter", "fixed", "mm/s", "initial reference velocity"),
)

_PARAMS = attrgetter(*ControllerParams._fields)  # one C-level call per step, not twelve getattr


class SlidingModeController(FastAccess, Fmi2Slave):
    """Samples (y, v, r) at the start of each step and holds u = law(sample) over the step."""

    author = "pneucosim"
    default_experiment = default_experiment(10.0)  # two and a half periods of the paper's r = sin(0.5*pi*t), past the 4 s transient
    description = "Robust sliding mode controller of Song & Ishida (1997), Theorems 3.1/3.2"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for field, value in START_CONTROLLER._asdict().items():
            setattr(self, field, value)
        self.ym0 = self.vm0 = 0.0
        self.y = self.v = self.r = 0.0
        self._state = (0.0, 0.0)
        self._reset_memory()
        self._phi_key = self._phi = None
        self._params_key = self._params = None
        self._null_sample()
        register_all(self, VARIABLES)

    def params(self):
        """The current (possibly retuned) controller parameters, checked; the record is made and checked
        again only when one of them changed (comparing the values is cheaper than building it)."""
        key = _PARAMS(self)
        if key != self._params_key:
            c = ControllerParams._make(key)
            check(c)
            self._params_key, self._params = key, c
        return self._params

    def _null_sample(self):
        self.ym, self.vm = self._state
        self.u = self.e = self.S = self.w = 0.0

    def _transition(self, h):
        key = (self.am1, self.am2, h)
        if key != self._phi_key:
            self._phi_key, self._phi = key, transition_matrix(self.am1, self.am2, h)
        return self._phi

    def _reset_memory(self):
        D = self.loop_delay
        q = int(delay_split(D)[0]) if 0.0 <= D <= MAX_LOOP_DELAY else 0  # do_step rejects a bad one
        self._sent = [0.0] * (q + 2)  # u_(k−q−2) ... u_(k−1), oldest first
        self._S_prev = None
        self._psi = 0.0

    def exit_initialization_mode(self):
        self._state = (self.ym0, self.vm0)
        self._reset_memory()
        self._null_sample()

    @guarded
    def do_step(self, current_time, step_size):
        c = self.params()
        ym, vm = self._state
        if c.law < LAW_IMPLICIT:
            self.u, self.e, self.S, self.w = control(self.y, self.v, self.r, ym, vm, c)
        else:
            self.e, self.S, self.w = measure(self.y, self.v, self.r, ym, vm, c)
            self.u, self._psi = model_law(self.S, self.w, step_size, c, self._S_prev, self._psi, self._sent)
        sent = self._sent
        del sent[0]
        sent.append(self.u)
        self._S_prev = self.S
        self.ym, self.vm = ym, vm
        self._state = reference_step(ym, vm, self.r, self._transition(step_size), c.am1, c.bm)
        return True
