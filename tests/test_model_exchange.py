"""Model Exchange of the native FMUs (PneumaticCylinder, SignalSource: one binary, one description with
<ModelExchange> and <CoSimulation>) is the same model as their co-simulation, in FMI 2.0 and FMI 3.0 (every
test of a plant or signal runs under both versions; the FMI 3.0 ME run equals the FMI 2.0 one bit for bit).

- The plant under a piecewise-constant u (a step and a sine, each value held over 50 ms, so that both
  interfaces see the same input function: fmpy applies each jump as a time event in ME and as the new
  input of the next step in co-simulation): fmpy's CVode on the ME interface against the co-simulation
  interface's own RK4 at max_step = 1e-5 s. At CVode's rtol 1e-12 they agree to 1e-6 of the range of y
  (the model is the same); at rtol 1e-8 to 2e-5 (measured 7.2e-6): CVode's own error, which shrinks with
  its tolerance and comes mostly from its 80 restarts at the input's jumps (held for 1 s, 4 restarts,
  the issue's 1e-6 holds at rtol 1e-8).
- Its state events are its velocity reversals: as many as the co-simulation trace's sign changes of v,
  each inside the output interval where that sign changes.
- Sticking: with the physical Stribeck sign (+250) the piston at rest stays exactly at rest until the
  drive (here the disturbance's) reaches the friction at rest, F_s = friction_coulomb*M + friction_stribeck,
  and breaks away at that instant (computed here from fmu_src/cylinder.py).
- Options that need a delay line or a held value are refused at fmi2ExitInitializationMode
  (fmi3ExitInitializationMode), one message naming the option.
- The signal's steps are time events that fmpy steps onto exactly; y equals fmu_src/signal_math.py at
  every output time, before and after each event, and the co-simulation output on its grid.
- Random misuse of the ME calls (tests/support/misuse/me2.py and me3.py, independent models of FMI 2.0's
  and FMI 3.0's ME state machines, in a child process): no crash, every call answered as the version says
  (FMI 3.0.2's rules where they differ from FMI 2.0's, strictly).
- FMI 3.0: a continuous state set by fmi3SetFloat64 in Event or Continuous-Time Mode is the model's state;
  a Model Exchange call on a co-simulation instance is refused, naming it.
- FMI 3.0's description: <EventIndicator> names the local variable event_indicator, whose value is the
  indicator fmi3GetEventIndicators returns.
"""
import ctypes
import json
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave

from pneucosim.fmu_src import cylinder, signal_math
from support.paths import TESTS

pytestmark = pytest.mark.integration
HOLD = 0.05  # s: the input's hold time (its jumps are time events in ME)
REFUSED = {"PneumaticCylinder": ["dead_time", "y_quantum", "v_quantum", "u_quantum"], "SignalSource": [],
           "PneumaticRig": ["dead_time", "y_quantum", "v_quantum", "dac_bits", "v_from_y"]}


def held_input(stop, amplitude=200.0, omega=2.0, step=3.0, hold=HOLD):
    """u = step*(t >= 0.5) + amplitude*sin(omega*t) sampled every `hold` seconds and held, as fmpy's input
    array (each jump written as two rows at the same time)."""
    times = np.arange(0.0, stop + 1e-12, hold)
    values = np.where(times < 0.5, 0.0, step) + amplitude * np.sin(omega * times)
    rows = [(times[0], values[0])]
    for k in range(1, len(times)):
        rows += [(times[k], values[k - 1]), (times[k], values[k])]
    return np.array(rows, dtype=[("time", float), ("u", float)])


def state_events(result, input_times):
    """The times fmpy recorded twice (an event) that are no input jump."""
    times = result["time"]
    twice = times[1:][np.diff(times) == 0.0]
    return [t for t in twice if not np.isclose(input_times, t, rtol=0.0, atol=1e-9).any()]


@pytest.fixture(scope="module", params=[2, 3], ids=lambda v: f"fmi{v}")
def version(request):
    return request.param


@pytest.fixture(scope="module")
def folder(request, version):
    """The native FMUs of that FMI version."""
    return request.getfixturevalue("native_fmu_dir" if version == 2 else "native3_fmu_dir")


@pytest.fixture(scope="module")
def plant(folder):
    return str(folder / "PneumaticCylinder.fmu")


@pytest.fixture(scope="module")
def reference(plant):
    """The co-simulation run (max_step 1e-5 s) and the input."""
    u = held_input(4.0)
    cs = simulate_fmu(plant, fmi_type="CoSimulation", stop_time=4.0, output_interval=0.005, input=u,
                      start_values={"max_step": 1e-5})
    return cs, u


def me_run(plant, u, rtol, **start):
    return simulate_fmu(plant, fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol, stop_time=4.0,
                        output_interval=0.005, input=u, record_events=True, start_values=start)


@pytest.mark.parametrize("rtol, bound", [(1e-12, 1e-6), (1e-8, 2e-5)])
def test_the_plant_in_model_exchange_is_its_co_simulation(plant, reference, rtol, bound):
    cs, u = reference
    me = me_run(plant, u, rtol)
    y = np.interp(cs["time"], me["time"], me["y"])  # ME also records its event instants
    assert np.max(np.abs(y - cs["y"])) <= bound * np.ptp(cs["y"])


def test_at_rtol_1e_8_the_difference_is_cvodes_own_error_from_its_restarts(plant, reference):
    """The 2e-5 bound at rtol 1e-8 above is CVode's, not the model's: tightening the tolerance tenfold
    brings ME at least five times closer (measured 7.2e-6 -> 8.0e-7 of the range), and with the input
    held for 1 s instead of 50 ms (4 input events, each a CVodeReInit that restarts the method at order
    one, instead of 80) the issue's bound, 1e-6 of the range at rtol 1e-8, holds (measured 8.2e-7)."""
    cs, u = reference

    def difference(u, cs, rtol):
        me = me_run(plant, u, rtol)
        return np.max(np.abs(np.interp(cs["time"], me["time"], me["y"]) - cs["y"])) / np.ptp(cs["y"])
    assert difference(u, cs, 1e-9) <= difference(u, cs, 1e-8) / 5
    slow = held_input(4.0, hold=1.0)
    cs_slow = simulate_fmu(plant, fmi_type="CoSimulation", stop_time=4.0, output_interval=0.005, input=slow,
                           start_values={"max_step": 1e-5})
    assert difference(slow, cs_slow, 1e-8) <= 1e-6


def test_the_state_events_are_the_velocity_reversals(plant, reference):
    cs, u = reference
    events = state_events(me_run(plant, u, 1e-8), np.unique(u["time"]))
    sign = np.sign(cs["v"])
    changes = [k for k in range(1, len(sign)) if sign[k] != sign[k - 1] and sign[k - 1] != 0.0]
    assert len(changes) >= 2 and len(events) == len(changes)
    for t, k in zip(events, changes):  # each reversal inside the output interval where v changes sign
        assert cs["time"][k - 1] <= t <= cs["time"][k]


def test_a_stuck_piston_breaks_away_when_the_drive_reaches_the_friction_at_rest(plant):
    """u = 0 at y0 = 1 mm: the drive is the disturbance's, gain*d(t, y0), which grows with sin t through the
    friction at rest F_s(M(y0)) (the physical Stribeck sign: F_s > 0 holds the piston)."""
    params, y0 = cylinder.PAPER_CYLINDER._replace(friction_stribeck=250.0), 1.0
    rest = cylinder.friction(cylinder.mass(y0, params), 5e-324, params)  # F(M, 0+)
    breakaway = math.asin(rest / (params.gain * cylinder.disturbance(math.pi / 2, y0, params)))
    start = {"friction_stribeck": 250.0, "y0": y0}
    me = simulate_fmu(plant, fmi_type="ModelExchange", relative_tolerance=1e-10, stop_time=2.0, output_interval=0.01,
                      start_values=start)
    events = state_events(me, np.array([]))
    assert events and events[0] == pytest.approx(breakaway, abs=1e-6)
    before = me["time"] < events[0]
    assert np.all(me["y"][before] == y0) and np.all(me["v"][before] == 0.0)  # stuck: exactly at rest
    cs = simulate_fmu(plant, fmi_type="CoSimulation", stop_time=2.0, output_interval=0.01,
                      start_values={**start, "max_step": 1e-5})
    y = np.interp(cs["time"], me["time"], me["y"])
    assert me["v"][-1] > 0.1 and np.max(np.abs(y - cs["y"])) <= 1e-3 * np.ptp(cs["y"])  # RK4's sign(v) chatters


@pytest.mark.parametrize("option, value", [("dead_time", 0.01), ("y_quantum", 0.1), ("v_quantum", 0.5),
                                           ("u_quantum", 0.25)])
def test_options_without_a_model_exchange_form_are_refused_by_name(plant, version, option, value):
    messages = []
    with pytest.raises(Exception, match=f"fmi{version}ExitInitializationMode"):
        simulate_fmu(plant, fmi_type="ModelExchange", stop_time=0.1, start_values={option: value},
                     logger=lambda *args: messages.append(args[-1].decode()))  # the message is last in both versions
    assert len(messages) == 1 and option in messages[0] and "Model Exchange" in messages[0]


SIGNALS = {  # kind name -> start values, and the instants where the signal jumps (within 0..1 s)
    "step": ({"kind": 2, "step_time": 0.3, "before": -1.0, "after": 2.5}, [0.3]),
    "pulse": ({"kind": 3, "low": 0.0, "high": 1.0, "period": 0.25, "width": 0.125, "start": 0.0625},  # exact edges
              [0.0625, 0.1875, 0.3125, 0.4375, 0.5625, 0.6875, 0.8125, 0.9375]),
    "table": ({"kind": 4, "points": 4, "interpolation": 0, "t1": 0.0, "t2": 0.2, "t3": 0.45, "t4": 0.7,
               "y1": 1.0, "y2": 3.0, "y3": -2.0, "y4": 0.5}, [0.2, 0.45, 0.7]),
}


def signal(start, t):
    """fmu_src/signal_math.py's value of the signal at t."""
    if start["kind"] == 2:
        return signal_math.step(t, start["step_time"], start["before"], start["after"])
    if start["kind"] == 3:
        return signal_math.pulse(t, start["low"], start["high"], start["period"], start["width"], start["start"])
    n = start["points"]
    return signal_math.table(t, [start[f"t{i}"] for i in range(1, n + 1)], [start[f"y{i}"] for i in range(1, n + 1)],
                             start["interpolation"])


@pytest.mark.parametrize("kind", sorted(SIGNALS))
def test_the_signal_steps_are_time_events_the_host_steps_onto(folder, kind):
    path = str(folder / "SignalSource.fmu")
    start, jumps = SIGNALS[kind]
    # no states: fmpy's Euler steps only from event to output point (its CVode needs a state)
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="Euler", stop_time=1.0, output_interval=0.01,
                      start_values=start)
    times = me["time"]
    events = np.unique(times[1:][np.diff(times) == 0.0])
    assert np.allclose(events, jumps, rtol=0.0, atol=1e-12)
    for k, t in enumerate(times):
        at_event = k + 1 < len(times) and times[k + 1] == t and (k == 0 or times[k - 1] != t)  # the first row
        jump = min(jumps, key=lambda j: abs(j - t))
        expected = signal(start, math.nextafter(jump, -math.inf) if at_event else t)  # before the event: the left limit
        assert me["y"][k] == expected, (t, at_event)
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=1.0, output_interval=0.01, start_values=start)
    after = {t: y for t, y in zip(times, me["y"])}  # the value after each event (the later row)
    assert all(after[t] == y for t, y in zip(cs["time"], cs["y"]) if t in after)


MISUSE = {2: ("native_fmu_dir", "linux64", "me2"), 3: ("native3_fmu_dir", "x86_64-linux", "me3")}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", sorted(REFUSED))
def test_random_misuse_of_the_model_exchange_calls_never_crashes_and_follows_the_standard(request, tmp_path, name,
                                                                                         version):
    """FMI 2.0: tests/support/misuse/me2.py; FMI 3.0: me3.py (FMI 3.0.2's table, where it differs from FMI
    2.0's too: docs/native-fmus.md)."""
    fixture, platform, module = MISUSE[version]
    fmu = request.getfixturevalue(fixture) / f"{name}.fmu"
    zipfile.ZipFile(fmu).extractall(tmp_path)
    md = read_model_description(str(fmu))
    variables = [[v.valueReference, v.type, v.causality, v.variability, v.name,
                  float({"true": 1, "false": 0}.get(v.start, v.start)) if v.start is not None else 0.0]
                 for v in md.modelVariables]
    spec = {"nx": len(md.derivatives), "variables": variables, "refused": REFUSED[name]}
    if version == 2:
        spec.update(guid=md.guid, nz=md.numberOfEventIndicators)
    else:
        spec.update(token=md.guid, nz=len(md.eventIndicators),
                    states=[d.variable.derivative.valueReference for d in md.derivatives])
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    binary = tmp_path / "binaries" / platform / f"{name}.so"
    for seed in (1, 2):
        proc = subprocess.run([sys.executable, "-m", f"support.misuse.{module}", str(binary),
                               str(tmp_path / "spec.json"), str(seed), "300"], cwd=TESTS, capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
        counts = json.loads(proc.stdout.splitlines()[-1])
        assert counts["sequences"] == 300 and counts["illegal"] > 300 and counts["events"] > 100, counts


def test_the_description_names_the_states_and_their_derivatives(native_fmu_dir):
    md = read_model_description(str(native_fmu_dir / "PneumaticCylinder.fmu"))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "PneumaticCylinder"
    assert md.numberOfEventIndicators == 1
    assert [(d.variable.name, d.variable.derivative.name) for d in md.derivatives] == [("der(y)", "y"), ("der(v)", "v")]
    source = read_model_description(str(native_fmu_dir / "SignalSource.fmu"))
    assert source.modelExchange is not None and source.derivatives == [] and source.numberOfEventIndicators == 0


def test_fmi3_names_its_event_indicator_and_time_after_the_model_variables(native_fmu_dir, native3_fmu_dir):
    """The FMI 3.0 description: the FMI 2.0 variables with their value references, then der(y), der(v),
    the event indicator's variable and `time`; its value over a run is the sign-changing v while sliding."""
    md2 = read_model_description(str(native_fmu_dir / "PneumaticCylinder.fmu"))
    md3 = read_model_description(str(native3_fmu_dir / "PneumaticCylinder.fmu"))
    assert [(v.name, v.valueReference) for v in md3.modelVariables[:len(md2.modelVariables)]] == \
        [(v.name, v.valueReference) for v in md2.modelVariables]
    n = len(md2.modelVariables)
    assert [(v.name, v.valueReference) for v in md3.modelVariables[n:]] == \
        [("event_indicator", n), ("time", n + 1)]
    assert md3.modelExchange.modelIdentifier == md3.coSimulation.modelIdentifier == "PneumaticCylinder"
    assert [e.variable.name for e in md3.eventIndicators] == ["event_indicator"]
    assert [(d.variable.name, d.variable.derivative.name) for d in md3.derivatives] == [("der(y)", "y"), ("der(v)", "v")]
    me = simulate_fmu(str(native3_fmu_dir / "PneumaticCylinder.fmu"), fmi_type="ModelExchange", stop_time=1.0,
                      output_interval=0.01, input=held_input(1.0), output=["v", "event_indicator"])
    assert np.array_equal(me["event_indicator"], me["v"])  # the default friction never sticks: z = v
    source = read_model_description(str(native3_fmu_dir / "SignalSource.fmu"))
    assert source.modelExchange is not None and source.derivatives == [] and source.eventIndicators == []


@pytest.mark.parametrize("name, state, rate", [("PneumaticCylinder", "v", "der(y)"), ("PneumaticRig", "x_dot", "der(x)")])
def test_fmi3_sets_a_continuous_state_by_its_value_reference_in_event_and_continuous_time_mode(native3_fmu_dir,
                                                                                            tmp_path, name, state, rate):
    """FMI 3.0.2 (sections 2.3.5 and 3.2.1) allows fmi3SetFloat64 of a continuous state in Event and
    Continuous-Time Mode: the new value is the state (fmi3GetContinuousStates at its index) and the model
    runs on it (the position's derivative is the velocity just set: the kinematics, by hand)."""
    fmu = native3_fmu_dir / f"{name}.fmu"
    zipfile.ZipFile(fmu).extractall(tmp_path)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    index = [d.variable.derivative.name for d in md.derivatives].index(state)
    nx = len(md.derivatives)
    model = FMU3Model(guid=md.guid, unzipDirectory=str(tmp_path), modelIdentifier=name, instanceName="set")
    model.instantiate()
    model.enterInitializationMode(startTime=0.0)
    model.exitInitializationMode()
    scale = 1e-3 if name == "PneumaticRig" else 1.0  # the rig's x_dot is in m/s, the plant's v in mm/s
    for mode, value in (("event", 12.5 * scale), ("ct", -7.25 * scale)):
        if mode == "ct":
            model.enterContinuousTimeMode()
        model.setFloat64([vr[state]], [value])
        x, dx = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
        model.getContinuousStates(x, nx)
        model.getContinuousStateDerivatives(dx, nx)
        assert x[index] == value and model.getFloat64([vr[state]]) == [value]
        assert model.getFloat64([vr[rate]]) == [value]
    model.terminate()
    model.freeInstance()


def test_a_model_exchange_call_on_a_co_simulation_instance_is_refused_by_name(native3_fmu_dir, tmp_path):
    fmu = native3_fmu_dir / "PneumaticCylinder.fmu"
    zipfile.ZipFile(fmu).extractall(tmp_path)
    md = read_model_description(str(fmu))
    messages = []
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(tmp_path), modelIdentifier="PneumaticCylinder",
                      instanceName="cs")
    slave.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    slave.enterInitializationMode(startTime=0.0)
    get_states = slave.dll.fmi3GetContinuousStates
    get_states.argtypes, get_states.restype = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t], ctypes.c_int
    assert get_states(slave.component, (ctypes.c_double * 2)(), 2) == 3  # fmi3Error
    with pytest.raises(FMICallException):  # and the instance is in its error state (FMI 3.0: Terminated)
        slave.exitInitializationMode()
    assert messages[:1] == ["fmi3GetContinuousStates: a Model Exchange function, and this is a co-simulation instance"]
    slave.freeInstance()
