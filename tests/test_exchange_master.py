"""The master runs a Model Exchange FMU as a unit (fmi/exchange.py): it integrates it between
communication points with fmpy's CVODE (or forward Euler), handles its state and time events and its
requests to terminate, and reports its failures in one line.

The FMU is tests/support/c_fmu/ball.c (tests/support/cfmu.py): a bouncing ball, whose bounce times
and heights are known by hand, beside a lag x' = -x + u with a jump at a time event, whose values under
the master's zero-order hold are known by hand as well; and fmpy's own ME loop (simulate_fmu), an
independent host of the same FMU. Its FMI 3.0 twin (tests/support/c_fmu/ball3.c, the same model under
FMI 3.0's ME functions) checks the master's FMI 3.0 path against the same hand solutions."""
import json
import math

import fmpy
import numpy as np
import pytest

from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.master import Execution
from pneucosim.cosim.system import plan
from pneucosim.errors import BuildError, FMUError, ScenarioError
from support.cfmu import build_ball, build_ball3, build_counter, needs_cc

pytestmark = [pytest.mark.integration, needs_cc]

G, E, V_MIN, H0 = 9.81, 0.7, 0.1, 1.0
H, STOP, T_KICK = 0.1, 3.0, 0.55


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    return build_ball(tmp_path_factory.mktemp("ball"))


@pytest.fixture(scope="module")
def ball3(tmp_path_factory):
    return build_ball3(tmp_path_factory.mktemp("ball3"))


def _raw(ball, **fmu):
    unit = {"fmu": str(ball), "parameters": {"t_kick": T_KICK}, "solver": {"relative_tolerance": 1e-10}, **fmu}
    return {"name": "ball", "master": {"step": H, "stop_time": STOP}, "fmus": {"b": unit},
            "signals": {"b.u": {"type": "sine", "frequency": 0.5}}, "metrics": None,
            "output": {"interval": H, "variables": ["b.h", "b.v", "b.x", "b.bounces"]}}


def _run(raw, folder):
    result = runner.run(scenario.parse(raw), folder, plot=False)
    return result, json.loads((folder / "manifest.json").read_text())


def bounces_by_hand():
    """[(time, speed after)] of every bounce until the ball rests (speed after < V_MIN: 0)."""
    t, v, out = math.sqrt(2 * H0 / G), E * math.sqrt(2 * G * H0), []
    while True:
        out.append((t, v if v >= V_MIN else 0.0))
        if v < V_MIN:
            return out
        t, v = t + 2 * v / G, E * v


def ball_by_hand(t):
    """(h, v, bounces so far) at time t."""
    t0, v0, n = 0.0, 0.0, 0
    h0 = H0
    for tb, vb in bounces_by_hand():
        if tb > t:
            break
        t0, v0, h0, n = tb, vb, 0.0, n + 1
    if n and v0 == 0.0:
        return 0.0, 0.0, n
    s = t - t0
    return h0 + v0 * s - G * s * s / 2, v0 - G * s, n


def lag_by_hand(times):
    """x at the communication points: x' = -x + u_k over each step (u_k = sin(pi t_k), held), x += 1 at
    T_KICK inside its step."""
    x, out = 0.0, [0.0]
    for t in times[:-1]:
        u = math.sin(math.pi * t)
        if t < T_KICK < t + H:
            x = u + (x - u) * math.exp(-(T_KICK - t)) + 1.0
            x = u + (x - u) * math.exp(-(t + H - T_KICK))
        else:
            x = u + (x - u) * math.exp(-H)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_model_exchange_unit_follows_the_hand_solution(version, request, tmp_path):
    fmu = request.getfixturevalue("ball" if version == "2.0" else "ball3")
    result, manifest = _run(_raw(fmu), tmp_path)
    trace = result.trace
    by_hand = np.array([ball_by_hand(t) for t in trace["time"]])
    assert np.abs(trace["b.h"] - by_hand[:, 0]).max() < 1e-6
    assert np.abs(trace["b.v"] - by_hand[:, 1]).max() < 1e-6
    assert (trace["b.bounces"] == by_hand[:, 2]).all()
    assert np.abs(trace["b.x"] - lag_by_hand(trace["time"])).max() < 1e-7
    unit = manifest["fmus"]["b"]
    assert manifest["loop"] == "python" and unit["interface"] == "model-exchange" and unit["fmi_version"] == version
    assert unit["solver"] == {"method": "cvode", "relative_tolerance": 1e-10, "max_step": None}
    steps = round(STOP / H)
    assert unit["events"] == {"state": len(bounces_by_hand()), "time": 1, "step": 0,
                              "input": steps - 1}  # u = sin(pi t) changes at every point but t = 0


def test_it_equals_fmpys_own_model_exchange_loop(ball, tmp_path):
    """A constant input (no input events): fmpy's simulate_fmu with CVODE at the same tolerance."""
    raw = _raw(ball)
    raw["signals"] = {"b.u": {"type": "constant", "value": 0.5}}
    result, _ = _run(raw, tmp_path)
    theirs = fmpy.simulate_fmu(str(ball), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                               stop_time=STOP, output_interval=H, start_values={"t_kick": T_KICK, "u": 0.5},
                               output=["h", "v", "x", "bounces"])
    _, last = np.unique(theirs["time"], return_index=True)  # fmpy records both sides of an event at a point
    rows = theirs[np.r_[last[1:] - 1, len(theirs) - 1]]  # the row after each point's event
    rows = np.concatenate([theirs[:1], rows])
    on_grid = [np.argmin(abs(rows["time"] - t)) for t in result.trace["time"]]
    for name in ("h", "v", "x"):
        assert np.abs(result.trace[f"b.{name}"] - rows[name][on_grid]).max() < 1e-6, name


def test_forward_euler_converges_at_first_order(ball, tmp_path):
    errors = []
    for k, max_step in enumerate((1e-3, 5e-4)):
        raw = _raw(ball, solver={"method": "euler", "max_step": max_step})
        raw["master"]["stop_time"] = 0.4  # before the first bounce
        result, manifest = _run(raw, tmp_path / str(k))
        errors.append(np.abs(result.trace["b.h"] - [ball_by_hand(t)[0] for t in result.trace["time"]]).max())
        assert manifest["fmus"]["b"]["solver"]["method"] == "euler"
    assert 1.8 < errors[0] / errors[1] < 2.2  # h' = v exact in v, first order in h: G*max_step*t/2
    assert errors[0] == pytest.approx(G * 1e-3 * 0.4 / 2, rel=0.05)


def test_a_request_to_terminate_ends_the_run_at_that_step(ball, tmp_path):
    raw = _raw(ball, parameters={"t_kick": T_KICK, "stop_after": 2})
    result, manifest = _run(raw, tmp_path)
    second = bounces_by_hand()[1][0]
    step = math.floor(second / H)
    assert manifest["status"] == "stopped"
    assert manifest["stopped_by"] == {"instance": "b", "time": pytest.approx(step * H), "step": step}
    assert result.trace["time"][-1] == pytest.approx(step * H)


def test_a_failing_fmu_call_is_one_line_and_keeps_the_trace(ball, tmp_path, capsys):
    raw = _raw(ball, parameters={"t_kick": T_KICK, "fail_after": 1})
    path = tmp_path / "ball.yaml"
    path.write_text(json.dumps(raw))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plot"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "b: fmi2GetDerivatives failed with status error" in err[0] and "the ball broke" in err[0]
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["status"] == "failed"
    first = bounces_by_hand()[0][0]
    rows = (tmp_path / "out" / "trace.csv").read_text().splitlines()
    assert len(rows) - 1 == math.floor(first / H) + 1  # every point before the failing step


def test_the_interface_is_checked_against_the_fmu(ball, tmp_path):
    with pytest.raises(ScenarioError, match=r"^fmus\.b\.interface: Ball \(Ball\.fmu\) has no co-simulation "
                                            r"interface; it has: model-exchange$"):
        plan(scenario.parse(_raw(ball, interface="co-simulation")))
    counter = build_counter(tmp_path)
    raw = {"name": "c", "master": {"step": H, "stop_time": 1.0}, "metrics": None,
           "fmus": {"c": {"fmu": str(counter), "solver": {"method": "euler"}}}}
    with pytest.raises(ScenarioError, match=r"^fmus\.c\.solver: only for interface model-exchange"):
        plan(scenario.parse(raw))
    with pytest.raises(ScenarioError, match=r"fmus\.b\.solver\.method"):
        scenario.parse(_raw(ball, solver={"method": "rk45"}))


def test_the_compiled_loop_refuses_a_model_exchange_unit(ball):
    execution = Execution(plan(scenario.parse(_raw(ball))), loop="c")
    with pytest.raises(BuildError, match="co-simulation FMU instances"):
        execution.run()


def test_a_solver_failure_names_the_unit(ball, tmp_path):
    """CVODE cannot meet a tolerance it is not allowed enough steps for: FMUError naming CVode."""
    raw = _raw(ball, solver={"relative_tolerance": 1e-300})
    with pytest.raises(FMUError, match=r"^b: CVode failed with status error at t="):
        runner.run(scenario.parse(raw), tmp_path, plot=False)


def test_an_fmi3_unit_stops_and_fails_as_an_fmi2_one(ball3, tmp_path, capsys):
    result, manifest = _run(_raw(ball3, parameters={"t_kick": T_KICK, "stop_after": 2}), tmp_path / "stop")
    step = math.floor(bounces_by_hand()[1][0] / H)
    assert manifest["status"] == "stopped"
    assert manifest["stopped_by"] == {"instance": "b", "time": pytest.approx(step * H), "step": step}
    path = tmp_path / "ball3.yaml"
    path.write_text(json.dumps(_raw(ball3, parameters={"t_kick": T_KICK, "fail_after": 1})))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plot"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "b: fmi3GetContinuousStateDerivatives failed with status error" in err[0]
    assert "the ball broke" in err[0]


@pytest.mark.parametrize("version", [2, 3])
def test_forward_euler_counts_each_bounce_once(ball, ball3, tmp_path, version):
    """After an event forward Euler starts from the FMU's indicators after it: the bounce that moved h from
    below 0 to 0 is one state event, not a second one at the next Euler step."""
    raw = _raw(ball if version == 2 else ball3, solver={"method": "euler", "max_step": 1e-3})
    result, manifest = _run(raw, tmp_path)
    bounces = int(result.trace["b.bounces"][-1])  # the FMU's own count, in its event update
    assert bounces >= len(bounces_by_hand())
    assert manifest["fmus"]["b"]["events"]["state"] == bounces


# --- the built-in plant's Model Exchange interface in the closed loop (native FMI 2.0 PneumaticCylinder)

def _quickstart(stop=3.0, **plant):
    from support.paths import SCENARIOS
    import yaml
    raw = yaml.safe_load((SCENARIOS / "quickstart.yaml").read_text())
    raw["master"]["stop_time"], raw["metrics"]["transient"], raw["output"]["interval"] = stop, 1.0, 1e-3
    raw["fmus"]["plant"].update(plant)
    return raw


def test_the_model_exchange_plant_closes_the_loop_as_the_co_simulation_plant(native_fmu_dir, tmp_path):
    """The quickstart loop, 3 s at h = 1 ms: the plant through Model Exchange (CVODE, rtol 1e-10) and the
    co-simulation controller, against the all-co-simulation run whose plant takes RK4 substeps of 1e-5 s:
    the same trajectory within 1e-6 of y's range (measured 4e-8), the commands within 1e-4 of u's."""
    me = _quickstart(interface="model-exchange", solver={"relative_tolerance": 1e-10})
    cs = _quickstart()
    cs["fmus"]["plant"]["parameters"]["max_step"] = 1e-5
    a = runner.run(scenario.parse(me), tmp_path / "me", plot=False, fmu_dir=native_fmu_dir)
    b = runner.run(scenario.parse(cs), tmp_path / "cs", plot=False, fmu_dir=native_fmu_dir)
    assert a.manifest["fmus"]["plant"]["interface"] == "model-exchange" and a.manifest["loop"] == "python"
    assert b.manifest["fmus"]["plant"]["interface"] == "co-simulation"
    moving = np.sign(b.trace["plant.v"])
    reversals = int(np.sum(np.diff(moving[moving != 0]) != 0))  # sign changes of v (not the start from rest)
    assert a.manifest["fmus"]["plant"]["events"]["state"] >= reversals >= 1
    for name, tol in (("plant.y", 1e-6), ("plant.v", 1e-5), ("controller.u", 1e-4)):
        assert np.abs(a.trace[name] - b.trace[name]).max() <= tol * np.ptp(b.trace[name]), name


def test_the_fmi3_model_exchange_plant_closes_the_loop_as_the_fmi2_one(native_fmu_dir, native3_fmu_dir, tmp_path):
    """The same quickstart loop (2 s) with master.fmi_version 3: the FMI 3.0 plant through the master's FMI 3.0
    Model Exchange path and the FMI 3.0 controller give the FMI 2.0 run's trace and event counts exactly."""
    runs = {}
    for version, folder in ((2, native_fmu_dir), (3, native3_fmu_dir)):
        raw = _quickstart(stop=2.0, interface="model-exchange", solver={"relative_tolerance": 1e-10})
        raw["master"]["fmi_version"] = version
        runs[version] = runner.run(scenario.parse(raw), tmp_path / str(version), plot=False, fmu_dir=folder)
    two, three = runs[2], runs[3]
    assert [three.manifest["fmus"][u]["fmi_version"] for u in ("plant", "controller")] == ["3.0", "3.0"]
    assert [two.manifest["fmus"][u]["fmi_version"] for u in ("plant", "controller")] == ["2.0", "2.0"]
    assert three.manifest["fmus"]["plant"]["interface"] == "model-exchange"
    assert three.manifest["fmus"]["plant"]["events"] == two.manifest["fmus"]["plant"]["events"]
    assert three.manifest["fmus"]["plant"]["events"]["state"] >= 1
    for name in ("plant.y", "plant.v", "controller.u"):
        assert np.array_equal(three.trace[name], two.trace[name]), name


def test_boundary_runs_on_the_model_exchange_plant(native_fmu_dir):
    """δ_min at h = 1 ms with the Model Exchange plant: the bracket of the co-simulation plant's study."""
    import pneucosim
    from support.paths import SCENARIOS
    study = SCENARIOS / "boundary_paper.yaml"
    me = {"fmus.plant.interface": "model-exchange", "fmus.plant.solver.relative_tolerance": 1e-10}
    rows = [pneucosim.boundary(study, [1e-3], algorithms=["gauss-seidel"], workers=1, set=s,
                               fmu_dir=native_fmu_dir).rows[0] for s in (me, None)]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["delta_lo"] == rows[1]["delta_lo"] and rows[0]["delta_hi"] == rows[1]["delta_hi"]
    assert rows[0]["best_max_abs_error"] == pytest.approx(rows[1]["best_max_abs_error"], rel=1e-3)
