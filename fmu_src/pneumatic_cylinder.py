"""PneumaticCylinder: the plant of Song & Ishida (1997) as an FMI 2.0 co-simulation slave.

Lifecycle (FMI 2.0): instantiate -> set parameters -> enter/exit initialization (the state becomes
(y0, v0)) -> do_step(t_k, h) ... (integrates [t_k, t_k + h] with the input u held) -> terminate.
Outputs after do_step(t_k, h) are the values at t_k + h; no output depends directly on u.
With dead_time τ > 0 the plant applies u(t − τ): each do_step records (t_k, u) and integrates with the
inputs delivered τ earlier (0 before the first), split exactly at the switching instants t_j + τ.
With y_quantum, v_quantum > 0 the outputs y and v are the state rounded to those quanta (a sensor's
resolution; the state itself is not rounded, and M, F, d are computed from it); with u_quantum > 0 the
plant applies u rounded to a multiple of it (a D/A converter). 0, the default, rounds nothing.
The physics is in cylinder.py.
"""
from collections import deque
from math import inf, isfinite, nan
from operator import attrgetter

from pythonfmu import Fmi2Slave

from cylinder import (PAPER_CYLINDER, check_plant_step, CylinderParams, advance, advance_delayed, disturbance, friction, mass,
                      prune_history, quantize)
from fmi_support import default_experiment, FastAccess, guarded, register_all

VARIABLES = (
    ("u", "Real", "input", "continuous", "1", "valve command (held over each communication step)"),
    ("y", "Real", "output", "continuous", "mm", "piston position (rounded to y_quantum when it is > 0)"),
    ("v", "Real", "output", "continuous", "mm/s", "piston velocity dy/dt (rounded to v_quantum when it is > 0)"),
    ("M", "Real", "output", "continuous", "kg", "load mass M = M0 + M1*|sin y|"),
    ("F", "Real", "output", "continuous", "mN", "friction F = (friction_coulomb*M + friction_stribeck*exp(-|v|/stribeck_velocity))*sign(v)"),
    ("d", "Real", "output", "continuous", "1", "disturbance d = disturbance_amplitude*sin(t)*sin(y)/(1+|y|), in command units"),
    ("M0", "Real", "parameter", "tunable", "kg", "constant part of the load mass"),
    ("M1", "Real", "parameter", "tunable", "kg", "position-dependent part of the load mass"),
    ("gain", "Real", "parameter", "tunable", "mN", "input gain, the force per unit command: M*y'' + F = gain*(u + d)"),
    ("friction_coulomb", "Real", "parameter", "tunable", "mm/s2", "Coulomb friction per unit mass"),
    ("friction_stribeck", "Real", "parameter", "tunable", "mN", "Stribeck friction amplitude (paper prints -250; physical form +250)"),
    ("stribeck_velocity", "Real", "parameter", "tunable", "mm/s", "Stribeck decay velocity"),
    ("disturbance_amplitude", "Real", "parameter", "tunable", "1", "amplitude of the disturbance d"),
    ("max_step", "Real", "parameter", "tunable", "s", "largest internal RK4 substep; a step h uses ceil(h/max_step) equal substeps"),
    ("dead_time", "Real", "parameter", "fixed", "s", "actuator dead time tau >= 0: the plant applies u(t - tau), 0 before the first input"),
    ("y_quantum", "Real", "parameter", "tunable", "mm", "resolution of the measured y: the output is a multiple of it (0: exact)"),
    ("v_quantum", "Real", "parameter", "tunable", "mm/s", "resolution of the measured v (0: exact)"),
    ("u_quantum", "Real", "parameter", "tunable", "1", "resolution of the applied command, a D/A converter: u is rounded to a multiple of it (0: exact)"),
    ("y0", "Real", "parameter", "fixed", "mm", "initial position"),
    ("v0", "Real", "parameter", "fixed", "mm/s", "initial velocity"),
)

_PARAMS = attrgetter(*CylinderParams._fields)  # one C-level call per step


class PneumaticCylinder(FastAccess, Fmi2Slave):
    """M(y)*y'' + F(M, y') = gain*(u + d(t, y)), integrated by fixed-step RK4 inside each step."""

    author = "pneucosim"
    default_experiment = default_experiment(10.0)  # two and a half periods of the paper's r = sin(0.5*pi*t), past the 4 s transient
    description = "Pneumatic cylinder of Song & Ishida (1997), Sec. 4, with load-dependent mass"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for field, value in PAPER_CYLINDER._asdict().items():
            setattr(self, field, value)
        self.max_step = 1.0e-4
        self.dead_time = 0.0
        self.y_quantum = self.v_quantum = self.u_quantum = 0.0
        self._history = deque()  # (t_j, u_j) delivered inputs still needed with dead time
        self.y0 = self.v0 = 0.0
        self.u = self.y = self.v = 0.0
        self._y = self._v = 0.0  # the state; y and v are its measurement
        self._time = 0.0  # time of the current state, for d(t, y)
        self._params_key = self._params = None
        register_all(self, VARIABLES)

    def params(self):
        """The current (possibly retuned) physical parameters; the record is made again only when one
        of them changed (comparing the values is cheaper than building it on every step)."""
        key = _PARAMS(self)
        if key != self._params_key:
            self._params_key, self._params = key, CylinderParams._make(key)
        return self._params

    # M, F and d are computed when read, not on every step.
    @property
    def M(self):
        return _or_nan(mass, self._y, self.params())

    @property
    def F(self):
        return _or_nan(friction, self.M, self._v, self.params())

    @property
    def d(self):
        return _or_nan(disturbance, self._time, self._y, self.params())

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._time = start_time

    def exit_initialization_mode(self):
        self._y, self._v = self.y0, self.v0
        self.y, self.v = quantize(self._y, self.y_quantum), quantize(self._v, self.v_quantum)
        self._history.clear()

    @guarded
    def do_step(self, current_time, step_size):
        max_step, tau = self.max_step, self.dead_time
        check_plant_step(max_step, tau, step_size)
        yq, vq, uq = self.y_quantum, self.v_quantum, self.u_quantum
        if not (0.0 <= yq < inf and 0.0 <= vq < inf and 0.0 <= uq < inf):
            name, value = next((n, q) for n, q in zip(("y_quantum", "v_quantum", "u_quantum"), (yq, vq, uq))
                               if not 0.0 <= q < inf)
            raise ValueError(f"{name} must be >= 0 and finite (0: no rounding), got {value}")
        u = quantize(self.u, uq)
        try:
            if tau == 0.0:
                y, v = advance(current_time, self._y, self._v, u, step_size, max_step, self.params())
            else:
                y, v = self._advance_delayed(current_time, u, step_size, max_step, tau)
        except (ValueError, OverflowError):  # sin(inf), exp overflow: the state has left the reals
            y = v = nan
        self._y, self._v = self.y, self.v = y, v
        if not (isfinite(y) and isfinite(v)):
            raise ArithmeticError(f"plant state diverged in the step from t={current_time:g}: y={y}, v={v}")
        self.y, self.v = quantize(y, yq), quantize(v, vq)
        self._time = current_time + step_size
        return True

    def _advance_delayed(self, t, u, h, max_step, tau):
        self._history.append((t, u))
        prune_history(self._history, t, tau)
        return advance_delayed(t, self._y, self._v, self._history, tau, h, max_step, self.params())


def _or_nan(formula, *args):
    """An output computed when read: nan where the formula is undefined (stribeck_velocity = 0, an
    overflow), as a state that left the reals is; an exception here would reach pythonfmu as fmi2Fatal."""
    try:
        return formula(*args)
    except (ArithmeticError, ValueError):
        return nan
