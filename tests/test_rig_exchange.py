"""Model Exchange of the native PneumaticRig (FMI 2.0 and 3.0, one binary beside its co-simulation): the
same model as its co-simulation, with the end stops as events.

- Open loop, a held u that drives the piston into each end stop (-20000 to the head end, +20000 to the rod
  end, from t = 0.1 s): fmpy's CVode (rtol 1e-10) on the ME interface against the co-simulation
  interface's RK4 at max_step = 2e-6 s. y agrees within 1e-4 of its range (measured 8e-6: RK4 clips at
  each substep, ME at the event instant), the piston reaches the stop and stays within [0, stroke], and
  the stops are state events.
- A step and a sine, mid-stroke, at CVode's rtol 1e-8 (the issue's check): y within 1e-6 of its range.
- The 50 mm step of scenarios/rig_step_baseline.yaml (the paper's controller, 1 s) through the master with
  the ME plant (CVODE, rtol 1e-10) against the co-simulation plant at max_step = 1e-6 s: y within 1e-6 of
  its range (measured 7e-10), u within 1e-6 of its (2e-8).
- What ME cannot do (dead_time, y_quantum, v_quantum, dac_bits, v_from_y) is refused at exit
  initialisation, one message naming the option.
"""
from pathlib import Path

import numpy as np
import pytest
import yaml
from fmpy import read_model_description, simulate_fmu

from pneucosim.config import scenario
from pneucosim.cosim import runner
from support.paths import SCENARIOS

pytestmark = pytest.mark.integration
STROKE_MM, X0_MM = 300.0, 125.0  # the rig's defaults: y = 1000*(x - x0), the travel is [-125, 175] mm


@pytest.fixture(scope="module", params=[2, 3], ids=lambda v: f"fmi{v}")
def folder(request):
    return request.getfixturevalue("native_fmu_dir" if request.param == 2 else "native3_fmu_dir"), request.param


def held(u, stop):
    return np.array([(0.0, 0.0), (0.1, 0.0), (0.1, u), (stop, u)], dtype=[("time", float), ("u", float)])


@pytest.mark.parametrize("u, end", [(-20000.0, -X0_MM), (20000.0, STROKE_MM - X0_MM)])
def test_the_rig_in_model_exchange_is_its_co_simulation_up_to_the_end_stop(folder, u, end):
    path = str(folder[0] / "PneumaticRig.fmu")
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=1.5, output_interval=1e-3, input=held(u, 1.5),
                      start_values={"max_step": 2e-6})
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10, stop_time=1.5,
                      output_interval=1e-3, input=held(u, 1.5), record_events=True)
    y = np.interp(cs["time"], me["time"], me["y"])
    assert np.max(np.abs(y - cs["y"])) <= 1e-4 * np.ptp(cs["y"])
    # within the travel (the row before an impact event: where the solver located the crossing, 1e-6 mm)
    assert np.min(me["y"]) >= -X0_MM - 1e-6 and np.max(me["y"]) <= STROKE_MM - X0_MM + 1e-6
    assert np.isclose(me["y"], end, rtol=0.0, atol=1e-9).any()  # it reaches the stop exactly
    times = me["time"]
    events = times[1:][np.diff(times) == 0.0]
    assert len(events[events > 0.1 + 1e-9]) >= 1  # the impact (and the lift-offs after it) are state events


def test_the_rig_under_a_step_and_a_sine_at_rtol_1e_8_is_its_co_simulation(folder):
    """The issue's check: u a step (500 at 0.5 s) and a sine (5000 at 1 Hz), held every 10 ms, mid-stroke;
    fmpy's CVode at rtol 1e-8 on the ME interface against co-simulation at max_step = 1e-6 s: y within
    1e-6 of its range (measured 2.6e-7; 1.2e-8 at rtol 1e-10)."""
    path = str(folder[0] / "PneumaticRig.fmu")
    times = np.arange(0.0, 2.0 + 1e-12, 0.01)
    values = np.where(times < 0.5, 0.0, 500.0) + 5000.0 * np.sin(2.0 * np.pi * times)
    rows = [(times[0], values[0])] + [row for k in range(1, len(times))
                                      for row in ((times[k], values[k - 1]), (times[k], values[k]))]
    u = np.array(rows, dtype=[("time", float), ("u", float)])
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=2.0, output_interval=0.005, input=u,
                      start_values={"max_step": 1e-6})
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, stop_time=2.0,
                      output_interval=0.005, input=u, record_events=True)
    assert np.ptp(cs["y"]) > 40.0 and -X0_MM < np.min(cs["y"]) and np.max(cs["y"]) < STROKE_MM - X0_MM
    assert np.max(np.abs(np.interp(cs["time"], me["time"], me["y"]) - cs["y"])) <= 1e-6 * np.ptp(cs["y"])


@pytest.mark.parametrize("option, value", [("dead_time", 0.01), ("y_quantum", 0.01), ("v_quantum", 0.5),
                                           ("dac_bits", 12), ("v_from_y", True)])
def test_options_without_a_model_exchange_form_are_refused_by_name(folder, option, value):
    messages = []
    with pytest.raises(Exception, match=f"fmi{folder[1]}ExitInitializationMode"):
        simulate_fmu(str(folder[0] / "PneumaticRig.fmu"), fmi_type="ModelExchange", stop_time=0.1,
                     start_values={option: value}, logger=lambda *args: messages.append(args[-1].decode()))
    assert len(messages) == 1 and option in messages[0] and "Model Exchange" in messages[0]


def test_the_description_names_the_nine_states(folder):
    md = read_model_description(str(folder[0] / "PneumaticRig.fmu"))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "PneumaticRig"
    assert [d.variable.derivative.name for d in md.derivatives] == \
        ["x", "x_dot", "p1", "p2", "z", "opening1", "opening1_rate", "opening2", "opening2_rate"]
    if folder[1] == 3:
        assert [e.variable.name for e in md.eventIndicators] == ["head_stop", "rod_stop"]
    else:
        assert md.numberOfEventIndicators == 2


def test_the_50_mm_step_through_the_master_equals_the_co_simulation_plant(folder, tmp_path):
    runs = {}
    for name, plant in (("me", {"interface": "model-exchange", "solver": {"relative_tolerance": 1e-10}}), ("cs", {})):
        raw = yaml.safe_load((SCENARIOS / "rig_step_baseline.yaml").read_text())
        raw["master"].update(stop_time=1.0, fmi_version=folder[1])
        raw["fmus"]["plant"].update(plant)
        if name == "cs":
            raw["fmus"]["plant"]["parameters"]["max_step"] = 1e-6
        runs[name] = runner.run(scenario.parse(raw), Path(tmp_path / name), plot=False, fmu_dir=folder[0])
    assert runs["me"].manifest["fmus"]["plant"]["interface"] == "model-exchange"
    assert runs["cs"].manifest["fmus"]["plant"]["interface"] == "co-simulation"
    assert np.ptp(runs["cs"].trace["plant.y"]) > 40.0  # the step is under way (50 mm by about 1.5 s)
    for name in ("plant.y", "controller.u"):
        a, b = runs["me"].trace[name], runs["cs"].trace[name]
        assert np.abs(a - b).max() <= 1e-6 * np.ptp(b), name
