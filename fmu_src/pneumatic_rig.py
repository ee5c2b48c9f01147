"""PneumaticRig: the Sec. 5 hardware (two-chamber cylinder, two proportional pressure valves, LuGre
friction) as an FMI 2.0 co-simulation slave, driven by the same command u as PneumaticCylinder.

Lifecycle (FMI 2.0): instantiate -> set parameters -> enter/exit initialization (the rig is at rest at
x0: rest pressures, z = 0, poppets closed) -> do_step(t_k, h) ... (integrates [t_k, t_k + h] with u
held, by RK4 substeps of at most max_step) -> terminate. Outputs after do_step(t_k, h) are the values
at t_k + h; no output depends directly on u.

Options, with PneumaticCylinder's names and meaning: M0 (the moving mass, settable by events),
dead_time (the valve commands apply u(t − τ)), y_quantum and v_quantum (sensor resolution of the
outputs), max_step. New: dac_bits (the pressure commands through a D/A converter of that many bits, 0:
none), v_from_y (v is the backward difference of the measured y over the step, the rig's scale has no
velocity output) and y_offset (y = 1000·(x − x0) + y_offset mm). The physics is in rig.py.
"""
from collections import deque
from math import inf, isfinite, nan
from operator import attrgetter

from pythonfmu import Fmi2Slave

from cylinder import check_plant_step, prune_history, quantize
from fmi_support import default_experiment, FastAccess, guarded, register_all
from rig import BASELINE_RIG, RigParams, advance, advance_delayed, derived, lugre, pneumatic_force, position_mm, rest_state

P = "parameter"
VARIABLES = (
    ("u", "Real", "input", "continuous", "1", "command in the paper's units: force kappa*u on top of the rest pressures (held over each communication step)"),
    ("y", "Real", "output", "continuous", "mm", "piston position y = 1000*(x - x0) + y_offset (rounded to y_quantum when it is > 0)"),
    ("v", "Real", "output", "continuous", "mm/s", "piston velocity (rounded to v_quantum; with v_from_y the backward difference of the measured y)"),
    ("p1", "Real", "output", "continuous", "Pa", "absolute pressure of chamber 1 (head end)"),
    ("p2", "Real", "output", "continuous", "Pa", "absolute pressure of chamber 2 (rod end)"),
    ("F_p", "Real", "output", "continuous", "N", "pneumatic force A1*p1 - A2*p2 - p_atm*(A1 - A2)"),
    ("F_f", "Real", "output", "continuous", "N", "LuGre friction force sigma0*z + sigma1*exp(-(v/v_s)^2)*dz/dt + sigma2*v"),
    ("opening1", "Real", "output", "continuous", "1", "poppet opening of valve 1 (+1: full to supply, -1: full to exhaust)"),
    ("opening2", "Real", "output", "continuous", "1", "poppet opening of valve 2"),
    ("M", "Real", "output", "continuous", "kg", "moving mass (M0)"),
    ("bore", "Real", P, "fixed", "m", "cylinder bore (paper Sec. 5: 63 mm)"),
    ("rod_diameter", "Real", P, "fixed", "m", "piston rod diameter (maker's catalogue for a 63 mm bore)"),
    ("stroke", "Real", P, "fixed", "m", "stroke; the travel is [0, stroke] with inelastic end stops"),
    ("x0", "Real", P, "fixed", "m", "start position, from the head end (assumed mid-stroke)"),
    ("V01", "Real", P, "fixed", "m3", "dead volume of chamber 1 (assumed)"),
    ("V02", "Real", P, "fixed", "m3", "dead volume of chamber 2 (assumed)"),
    ("p_supply", "Real", P, "tunable", "Pa", "absolute supply pressure (0.6 MPa gauge, assumed)"),
    ("p_atm", "Real", P, "tunable", "Pa", "atmospheric pressure"),
    ("p2_rest", "Real", P, "fixed", "Pa", "rod-side pressure command at u = 0; p1_rest balances it"),
    ("p_command_min", "Real", P, "tunable", "Pa", "least pressure command (assumed p_atm + 5 kPa)"),
    ("p_command_max", "Real", P, "tunable", "Pa", "largest pressure command (assumed p_supply - 50 kPa)"),
    ("n_poly", "Real", P, "tunable", "1", "polytropic index of the chambers (Richer & Hurmuzlu 2000)"),
    ("R_gas", "Real", P, "tunable", "J/(kg.K)", "gas constant of air"),
    ("T_gas", "Real", P, "tunable", "K", "air temperature"),
    ("C_valve", "Real", P, "tunable", "m3/(s.Pa)", "ISO 6358 sonic conductance of a valve (1e-8 = 1 dm3/(s.bar), assumed)"),
    ("b_valve", "Real", P, "tunable", "1", "ISO 6358 critical pressure ratio (assumed)"),
    ("rho0", "Real", P, "tunable", "kg/m3", "air density at ISO 8778 reference conditions"),
    ("f_v", "Real", P, "tunable", "Hz", "natural frequency of the valves' poppets (baseline 30 Hz, assumed)"),
    ("zeta_v", "Real", P, "tunable", "1", "damping ratio of the valves' poppets (assumed)"),
    ("dp_band", "Real", P, "tunable", "Pa", "pressure error that opens a valve fully (assumed)"),
    ("kappa", "Real", P, "tunable", "N", "force per unit command u: 0.01359 N reduces the rig to eq. (3) with y in mm"),
    ("F_s", "Real", P, "tunable", "N", "static (breakaway) friction: 0.01 MPa * A1, the cylinder's minimum operating pressure"),
    ("F_c", "Real", P, "tunable", "N", "Coulomb friction (assumed 0.8 F_s)"),
    ("v_s", "Real", P, "tunable", "m/s", "Stribeck velocity (assumed 10 mm/s)"),
    ("sigma0", "Real", P, "tunable", "N/m", "LuGre bristle stiffness (assumed)"),
    ("sigma1", "Real", P, "tunable", "N.s/m", "LuGre bristle damping (assumed)"),
    ("sigma2", "Real", P, "tunable", "N.s/m", "viscous friction (assumed)"),
    ("M0", "Real", P, "tunable", "kg", "moving mass (Fig. 6: 30 kg forward, 100 kg back)"),
    ("dac_bits", "Integer", P, "tunable", None, "bits of the D/A converters of the two pressure commands over [p_command_min, p_command_max] (0: none; the rig has 12)"),
    ("max_step", "Real", P, "tunable", "s", "largest internal RK4 substep; a step h uses ceil(h/max_step) equal substeps (the bristles relax at about 1e4 /s)"),
    ("dead_time", "Real", P, "fixed", "s", "dead time tau >= 0 of the valve commands: they apply u(t - tau), 0 before the first input"),
    ("y_quantum", "Real", P, "tunable", "mm", "resolution of the measured y (the rig's scale: 0.01 mm; 0: exact)"),
    ("v_quantum", "Real", P, "tunable", "mm/s", "resolution of the measured v (0: exact)"),
    ("v_from_y", "Boolean", P, "tunable", None, "v is the backward difference of the measured y over the step, as on the rig (false: the state's v)"),
    ("y_offset", "Real", P, "fixed", "mm", "the measured y at x = x0: y = 1000*(x - x0) + y_offset (the law's bound w holds absolute y)"),
)

_PARAMS = attrgetter(*RigParams._fields)


class PneumaticRig(FastAccess, Fmi2Slave):
    """Two chambers, two pressure valves and LuGre friction, integrated by fixed-step RK4 in each step."""

    author = "pneucosim"
    default_experiment = default_experiment(6.0)  # the rig scenarios' window: a step forward and one back
    description = "Pneumatic servo rig of Song & Ishida (1997), Sec. 5: two-chamber cylinder, two proportional pressure valves"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for field, value in BASELINE_RIG._asdict().items():
            setattr(self, field, value)
        self.dac_bits = 0
        self.max_step = 2.0e-5
        self.dead_time = 0.0
        self.y_quantum = self.v_quantum = 0.0
        self.v_from_y = False
        self.y_offset = 0.0
        self._history = deque()  # (t_j, u_j) delivered inputs still needed with dead time
        self.u = 0.0
        self._params_key = self._params = None
        self._state = rest_state(self.params(), derived(self.params()))
        self._outputs()
        register_all(self, VARIABLES)

    def params(self):
        """The current physical parameters (the record is made again only when one of them changed)."""
        key = _PARAMS(self)
        if key != self._params_key:
            self._params_key, self._params = key, RigParams._make(key)._replace(dac_bits=float(key[-1]))
        return self._params

    def _outputs(self, h=None):
        """y, v, p1, p2, F_p, F_f, the openings and M from the state; with v_from_y and a step h, v is
        (y_k+1 − y_k)/h of the measured y (0 at the start)."""
        p = self.params()
        x, v, p1, p2, z, s1, _, s2, _ = self._state
        y_before = getattr(self, "y", 0.0)
        self.y = quantize(position_mm(x, self.y_offset, p), self.y_quantum)
        if self.v_from_y:
            self.v = 0.0 if h is None else (self.y - y_before) / h
        else:
            self.v = quantize(1000.0 * v, self.v_quantum)
        self.p1, self.p2, self.opening1, self.opening2, self.M = p1, p2, s1, s2, p.M0
        try:
            self.F_p = pneumatic_force(p1, p2, p, derived(p))
        except ZeroDivisionError:  # A1 = 0 (no bore): undefined, as a state that left the reals
            self.F_p = nan
        try:
            self.F_f = lugre(v, z, p)[1]
        except (ArithmeticError, ValueError):  # F_c = F_s = 0 at rest: undefined, as a state that left the reals
            self.F_f = nan

    def exit_initialization_mode(self):
        p = self.params()
        try:
            self._state = rest_state(p, derived(p))
        except ZeroDivisionError:  # A1 = 0 (no bore) has no rest pressure: the first do_step says it diverged
            self._state = (nan,) * 9
        self._history.clear()
        self._outputs()

    @guarded
    def do_step(self, current_time, step_size):
        max_step, tau = self.max_step, self.dead_time
        check_plant_step(max_step, tau, step_size)
        if not 0 <= self.dac_bits <= 52:
            raise ValueError(f"dac_bits must be an integer in [0, 52] (0: no D/A converter), got {self.dac_bits}")
        for name in ("y_quantum", "v_quantum"):
            if not 0.0 <= getattr(self, name) < inf:
                raise ValueError(f"{name} must be >= 0 and finite (0: no rounding), got {getattr(self, name)}")
        p = self.params()
        try:
            if tau == 0.0:
                state = advance(self._state, self.u, step_size, max_step, p)
            else:
                self._history.append((current_time, self.u))
                prune_history(self._history, current_time, tau)
                state = advance_delayed(current_time, self._state, self._history, tau, step_size, max_step, p)
        except (ValueError, OverflowError, ZeroDivisionError):  # the state has left the reals
            state = (nan,) * 9
        if not all(isfinite(s) for s in state):
            self._state = state
            raise ArithmeticError(f"rig state diverged in the step from t={current_time:g}: "
                                  f"x={state[0]}, v={state[1]}, p1={state[2]}, p2={state[3]}")
        self._state = state
        self._outputs(step_size)
        return True
