"""The signal formulas, once: used by pneucosim's master-side signals and by the SignalSource FMU.

    constant  value
    sine      offset + amplitude·sin(omega·t + phase)
    step      before for t < time, after from t >= time
    pulse     high on [start + k·period, start + k·period + width), else low (low before start)
    table     piecewise over strictly increasing times: hold (value of the last point at or before t)
              or linear; constant before the first and after the last point

Each function takes the time first and the already validated parameters after it; validation with
messages naming scenario keys is in pneucosim/config/signals.py, the FMU's own checks in signal_source.py.

Standard library only: this module ships inside the SignalSource FMU.
"""
import bisect
import math

KIND_CONSTANT, KIND_SINE, KIND_STEP, KIND_PULSE, KIND_TABLE = range(5)
KINDS = {"constant": KIND_CONSTANT, "sine": KIND_SINE, "step": KIND_STEP, "pulse": KIND_PULSE,
         "table": KIND_TABLE}
HOLD, LINEAR = 0, 1
INTERPOLATIONS = {"hold": HOLD, "linear": LINEAR}
TABLE_POINTS = 16  # table capacity of the SignalSource FMU (parameters t1..t16, y1..y16)
GRID_EPS = 1e-6  # t + h within GRID_EPS·h of a grid point start + k·h is that grid point


def constant(t, value):
    """The constant value."""
    return value


def sine(t, amplitude, omega, phase, offset):
    """offset + amplitude·sin(omega·t + phase), omega in rad/s."""
    return offset + amplitude * math.sin(omega * t + phase)


def step(t, time, before, after):
    """before for t < time, after from t >= time."""
    return after if t >= time else before


def pulse(t, low, high, period, width, start):
    """Square wave: high on [start + k·period, start + k·period + width), else low."""
    if t < start:
        return low
    phase = math.fmod(t - start, period)
    return high if phase < width else low


def table(t, times, values, interpolation):
    """Piecewise over strictly increasing `times`: HOLD or LINEAR, constant outside the range."""
    i = bisect.bisect_right(times, t) - 1
    if i < 0:
        return values[0]
    if interpolation == HOLD or i == len(times) - 1:
        return values[i]
    return values[i] + (values[i + 1] - values[i]) * (t - times[i]) / (times[i + 1] - times[i])


def grid_time(start, t, h):
    """The end t + h of a step from t, snapped to start + k·h when within GRID_EPS·h of it.

    A master that computes t_k = start + k·h and one that accumulates t += h then sample a signal at
    the same instants (bit for bit the former's), so a switch placed on a grid point is seen at the
    same step by both. A step that does not end near such a point (a shorter last step) gives t + h.
    """
    end = t + h
    if not h > 0.0:
        return end
    k = round((end - start) / h)
    snapped = start + k * h
    return snapped if abs(snapped - end) <= GRID_EPS * h else end
