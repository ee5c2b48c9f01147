"""SignalSource: one of pneucosim's reference signals (signal_math.py) as an FMI 2.0 co-simulation slave.

It lets a system carry its own reference (an SSP export, or a scenario that connects the signal
instead of letting the master drive the input). The Integer parameter `kind` picks the formula
(0 constant, 1 sine, 2 step, 3 pulse, 4 table); the Real parameters of that formula are used, the
others ignored. A table has `points` (1..16) pairs (t1, y1) ... with strictly increasing times and
`interpolation` 0 (hold) or 1 (linear).

Timing contract (the same as the plant's): the output y after do_step(t, h) is the signal at the end
of the step, f(t + h), and after initialisation f(start time). A master that copies outputs to
inputs before each step (Jacobi, or Gauss-Seidel with the source after its consumers) therefore
gives the consumer f(t_k) at step k, exactly what a master-side signal evaluated at t_k gives.
t + h is snapped to the grid start + k·h when within 1e-6·h of it (signal_math.grid_time), so a
master that accumulates time (fmpy.ssp: time += h) samples at the same instants as one that
computes t_k = t0 + k·h (pneucosim).
"""
from math import isfinite

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmi_support import default_experiment, guarded, register_all
from signal_math import (HOLD, KIND_CONSTANT, KIND_PULSE, KIND_SINE, KIND_STEP, KIND_TABLE, KINDS,
                         LINEAR, TABLE_POINTS, constant, grid_time, pulse, sine, step, table)

VARIABLES = (
    ("y", "Real", "output", "continuous", "1", "the signal at the end of the step: f(t + h) after do_step(t, h), f(start) after initialisation"),
    ("kind", "Integer", "parameter", "tunable", None, "0: constant, 1: sine, 2: step, 3: pulse, 4: table"),
    ("value", "Real", "parameter", "tunable", "1", "constant: the value"),
    ("amplitude", "Real", "parameter", "tunable", "1", "sine: amplitude"),
    ("omega", "Real", "parameter", "tunable", "rad/s", "sine: angular frequency (2*pi*frequency)"),
    ("phase", "Real", "parameter", "tunable", "rad", "sine: phase, y = offset + amplitude*sin(omega*t + phase)"),
    ("offset", "Real", "parameter", "tunable", "1", "sine: offset"),
    ("step_time", "Real", "parameter", "tunable", "s", "step: switching time, y = after from t >= step_time"),
    ("before", "Real", "parameter", "tunable", "1", "step: value for t < step_time"),
    ("after", "Real", "parameter", "tunable", "1", "step: value from t >= step_time"),
    ("low", "Real", "parameter", "tunable", "1", "pulse: value outside the pulses (and before start)"),
    ("high", "Real", "parameter", "tunable", "1", "pulse: value on [start + k*period, start + k*period + width)"),
    ("period", "Real", "parameter", "tunable", "s", "pulse: period (> 0)"),
    ("width", "Real", "parameter", "tunable", "s", "pulse: pulse width (0 < width <= period)"),
    ("start", "Real", "parameter", "tunable", "s", "pulse: time of the first rising edge"),
    ("points", "Integer", "parameter", "tunable", None, f"table: number of points used (1..{TABLE_POINTS})"),
    ("interpolation", "Integer", "parameter", "tunable", None, "table: 0 hold, 1 linear; constant outside the points"),
) + tuple((f"t{i}", "Real", "parameter", "tunable", "s", f"table: time of point {i} (strictly increasing)")
          for i in range(1, TABLE_POINTS + 1)) \
  + tuple((f"y{i}", "Real", "parameter", "tunable", "1", f"table: value of point {i}")
          for i in range(1, TABLE_POINTS + 1))

DEFAULTS = dict(kind=KIND_CONSTANT, value=0.0, amplitude=1.0, omega=1.0, phase=0.0, offset=0.0,
                step_time=0.0, before=0.0, after=1.0, low=0.0, high=1.0, period=1.0, width=0.5,
                start=0.0, points=1, interpolation=HOLD,
                **{f"t{i}": float(i - 1) for i in range(1, TABLE_POINTS + 1)},
                **{f"y{i}": 0.0 for i in range(1, TABLE_POINTS + 1)})


class SignalSource(Fmi2Slave):
    """Outputs y = f(t + h) after each step, f one of the formulas of signal_math.py."""

    author = "pneucosim"
    default_experiment = default_experiment(10.0)  # the window of the plant and the controller
    description = "Reference signal source (constant, sine, step, pulse, table) of pneucosim"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, value in DEFAULTS.items():
            setattr(self, name, value)
        self.y = 0.0
        self._start = 0.0
        register_all(self, VARIABLES)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start = float(start_time)

    def exit_initialization_mode(self):
        try:
            self.y = self.evaluate(self._start)
        except Exception as exc:  # noqa: BLE001 - raising here would crash the host (fmi_support)
            self.log(f"{type(exc).__name__}: {exc} (the first do_step fails)", Fmi2Status.warning)

    @guarded
    def do_step(self, current_time, step_size):
        self.y = self.evaluate(grid_time(self._start, current_time, step_size))
        return True

    def evaluate(self, t):
        """The signal at time t for the current parameters (checked first)."""
        check(self)
        if self.kind == KIND_CONSTANT:
            return constant(t, self.value)
        if self.kind == KIND_SINE:
            return sine(t, self.amplitude, self.omega, self.phase, self.offset)
        if self.kind == KIND_STEP:
            return step(t, self.step_time, self.before, self.after)
        if self.kind == KIND_PULSE:
            return pulse(t, self.low, self.high, self.period, self.width, self.start)
        times, values = table_points(self)
        return table(t, times, values, self.interpolation)


def table_points(source):
    """(times, values) of the first `points` table entries."""
    n = source.points
    return ([getattr(source, f"t{i}") for i in range(1, n + 1)],
            [getattr(source, f"y{i}") for i in range(1, n + 1)])


def check(source):
    """Reject parameter values for which the chosen signal is undefined."""
    if source.kind not in KINDS.values():
        raise ValueError(f"kind must be one of {sorted(KINDS.values())} ({', '.join(KINDS)}), got {source.kind}")
    if source.kind == KIND_PULSE:
        if not source.period > 0.0:
            raise ValueError(f"period must be > 0, got {source.period}")
        if not 0.0 < source.width <= source.period:
            raise ValueError(f"width must be in (0, period = {source.period}], got {source.width}")
    if source.kind == KIND_TABLE:
        if not 1 <= source.points <= TABLE_POINTS:
            raise ValueError(f"points must be 1..{TABLE_POINTS}, got {source.points}")
        if source.interpolation not in (HOLD, LINEAR):
            raise ValueError(f"interpolation must be 0 (hold) or 1 (linear), got {source.interpolation}")
        times, values = table_points(source)
        if any(not b > a for a, b in zip(times, times[1:])):
            raise ValueError(f"table times t1..t{source.points} must increase strictly, got {times}")
        if not all(isfinite(x) for x in times + values):
            raise ValueError("table times and values must be finite")
