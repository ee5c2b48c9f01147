"""The closed loop of a scenario, as plain parameters: what the theory and the continuous reference share.

A scenario maps onto the loop as follows: the one PneumaticCylinder and the one SlidingModeController
instance, their parameters overriding cylinder.PAPER_CYLINDER / smc.START_CONTROLLER (the FMUs' starts; plant y0, v0;
controller ym0, vm0; max_step is ignored; the plant's dead_time is kept beside them), the signal driving the controller's r, and the events, each
a new Piece of parameters from its exact time (the master applies it at the first communication point
at or after it). breakpoints() gives the jumps of step/pulse/table signals, where an integration splits.
No FMU, no fmpy, no scipy: the parameters are the fmu_src records the FMUs themselves use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ...cosim import vector
from ...errors import ScenarioError
from ...fmu_src import cylinder, rig, smc

PLANT, CONTROLLER, RIG = "PneumaticCylinder", "SlidingModeController", "PneumaticRig"
INITIAL = {PLANT: ("y0", "v0", "dead_time"), CONTROLLER: ("ym0", "vm0"), RIG: ("dead_time", "y_offset")}
IGNORED = {PLANT: ("max_step",), CONTROLLER: (), RIG: ("max_step", "y_quantum", "v_quantum", "v_from_y")}
DEFAULTS = {PLANT: cylinder.PAPER_CYLINDER, CONTROLLER: smc.START_CONTROLLER, RIG: rig.BASELINE_RIG}


class Piece(NamedTuple):
    """The parameters in force over [start, end)."""

    start: float
    end: float
    plant: cylinder.CylinderParams  # or rig.RigParams, for a loop of the PneumaticRig
    controller: smc.ControllerParams


@dataclass(frozen=True)
class Loop:
    """The closed loop of a scenario: names, initial state, reference signal, parameter pieces."""

    plant_name: str
    controller_name: str
    x0: tuple            # (y0, v0, ym0, vm0)
    r: object            # r(t), 0 when no signal drives controller.r
    pieces: tuple[Piece, ...]  # in time order, covering the run
    t0: float
    t1: float
    dead_time: float = 0.0  # the plant's actuator dead time τ [s]
    plant_model: str = PLANT  # which built-in plant: PLANT or RIG (its y0 is its y_offset, v0 = 0)
    r_block: object = None  # r over an array of times (the same values as r), None: call r at each time


def _instance(scenario, fmu):
    found = [i for i in scenario.instances if i.fmu == fmu]
    if len(found) != 1:
        raise ScenarioError(f"the analysis needs exactly one instance of the built-in {fmu}, found {len(found)}"
                            + ("" if fmu != PLANT else f" (the rig, {RIG}, has its own: valves, design, boundary; docs/rig.md)"))
    return found[0]


def _apply(params, initial, fmu, name, value, where):
    """Return (params, initial) with one scenario value set; law names map through smc.LAWS."""
    if name in IGNORED[fmu]:
        return params, initial
    if name in INITIAL[fmu]:
        if name == "dead_time" and not 0.0 <= float(value) < math.inf:
            raise ScenarioError(f"{where}: dead_time must be a number of seconds >= 0, got {value}")
        return params, {**initial, name: float(value)}
    if name not in params._fields:
        from ...config.checks import suggest
        raise ScenarioError(f"{where}: reference cannot map '{name}' of {fmu}"
                            f"{suggest(name, [*params._fields, *INITIAL[fmu], *IGNORED[fmu]])}")
    if name == "law":
        value = smc.LAWS[value] if isinstance(value, str) else int(value)
    else:
        value = float(value)
    return params._replace(**{name: value}), initial


def _check_connections(scenario, plant, ctrl):
    expected = {((plant, "y"), (ctrl, "y")), ((plant, "v"), (ctrl, "v")), ((ctrl, "u"), (plant, "u"))}
    if set(scenario.connections) != expected:
        raise ScenarioError("reference: only the standard loop (plant.y, plant.v -> controller; "
                            "controller.u -> plant.u) can be reproduced")


class Refused(ScenarioError):
    """Parameter values that the controller FMU itself refuses (smc.check): no analysis can run on them."""


def _accepted(c: smc.ControllerParams, where: str) -> smc.ControllerParams:
    try:
        smc.check(c)
    except ValueError as exc:
        raise Refused(f"{where}: {exc}") from None
    return c


def plant_model(scenario) -> str:
    """RIG when the scenario holds a PneumaticRig and no PneumaticCylinder, else PLANT."""
    fmus = {i.fmu for i in scenario.instances}
    return RIG if RIG in fmus and PLANT not in fmus else PLANT


def loop(scenario, plant: str = PLANT) -> Loop:
    """Map a validated Scenario onto the continuous closed loop (see the module docstring); plant: which
    built-in plant it must hold (PLANT, the default, or RIG)."""
    plant_i, ctrl_i = _instance(scenario, plant), _instance(scenario, CONTROLLER)
    _check_connections(scenario, plant_i.name, ctrl_i.name)
    values = {plant_i.name: (plant, DEFAULTS[plant]), ctrl_i.name: (CONTROLLER, DEFAULTS[CONTROLLER])}
    initial = {"y0": 0.0, "v0": 0.0, "ym0": 0.0, "vm0": 0.0, "dead_time": 0.0, "y_offset": 0.0}
    params = {}
    for inst in (plant_i, ctrl_i):
        fmu, p = values[inst.name]
        for name, value in inst.parameters:
            p, initial = _apply(p, initial, fmu, name, value, f"fmus.{inst.name}.parameters.{name}")
        params[inst.name] = p
    m = scenario.master
    signal = next((s for s in scenario.signals if s.target == (ctrl_i.name, "r")), None)
    r = signal.function() if signal else (lambda t: 0.0)
    pieces, start, where = [], m.start_time, f"fmus.{ctrl_i.name}.parameters"
    for k, event in enumerate(e for e in scenario.events if e.time < m.stop_time):
        if event.time > start:
            pieces.append(Piece(start, event.time, params[plant_i.name], _accepted(params[ctrl_i.name], where)))
            start = event.time
        for (inst, name), value in event.set:
            if inst not in values:
                raise ScenarioError(f"events[{k}]: reference cannot apply an event to '{inst}'")
            fmu = values[inst][0]
            params[inst], _ = _apply(params[inst], initial, fmu, name, value, f"events[{k}].set.{inst}.{name}")
            if inst == ctrl_i.name:
                where = f"events[{k}] (t = {event.time:g} s): the controller's parameters"
    pieces.append(Piece(start, m.stop_time, params[plant_i.name], _accepted(params[ctrl_i.name], where)))
    y0 = initial["y_offset"] if plant == RIG else initial["y0"]
    x0 = (y0, initial["v0"], initial["ym0"], initial["vm0"])
    r_block = vector.block_signal(signal) if signal else (lambda ts: [0.0] * len(ts))
    return Loop(plant_i.name, ctrl_i.name, x0, r, tuple(pieces), m.start_time, m.stop_time,
                initial["dead_time"], plant, r_block)


def breakpoints(scenario, loop_: Loop) -> list:
    """Times inside the run where r jumps (step, pulse, table with hold), to split the integration."""
    signal = next((s for s in scenario.signals if s.target == (loop_.controller_name, "r")), None)
    if signal is None:
        return []
    spec = dict(signal.spec)
    kind, times = spec["type"], []
    if kind == "step":
        times = [float(spec["time"])]
    elif kind == "pulse":
        period, width, start = float(spec["period"]), float(spec["width"]), float(spec.get("start", 0.0))
        n = max(0, math.floor((loop_.t0 - start) / period))
        while start + n * period < loop_.t1:
            times += [start + n * period, start + n * period + width]
            n += 1
    elif kind == "table":
        times = [float(p[0]) for p in spec["points"]]
    return sorted(t for t in times if loop_.t0 < t < loop_.t1)
