"""Model Exchange against fmusim, the C simulator of the Modelica Reference FMUs (docs/third-party-fmus.md,
"Model Exchange: the Reference FMUs", and docs/native-fmus.md, its fmusim bullet): an independent host that
runs the same CVODE algorithm (or forward Euler) on the same FMU calls.

Neither fmusim nor the Reference FMUs are part of this repository (the docs say how they were built), so the
module is marked slow and skips unless the environment names them:

- PNEUCOSIM_FMUSIM: the fmusim executable (the Reference FMUs' v0.0.39, the last with the C fmusim);
- PNEUCOSIM_REFERENCE_FMUS2 and PNEUCOSIM_REFERENCE_FMUS3: the folders of the FMI 2.0 and the FMI 3.0
  Reference FMUs (a CMake build's fmus/ folder, with BouncingBall.fmu, Dahlquist.fmu, VanDerPol.fmu).

The native FMUs' tests need only PNEUCOSIM_FMUSIM. Run:

    PNEUCOSIM_FMUSIM=... PNEUCOSIM_REFERENCE_FMUS2=... PNEUCOSIM_REFERENCE_FMUS3=... pytest -m slow tests/test_fmusim.py

The comparison rule is the docs': the communication grid t_k = k*h; fmusim's rows off it (at state events,
one before and one after each) are left out, and at a grid time with two rows (an event there) the row after
the event is compared, as the master's outputs at t_k are the FMU's after its events. fmusim records the two
rows of an event at one time, so its number of events is its number of rows less its number of times."""
import json
import math
import os
import shutil
import subprocess

import fmpy
import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.cosim import runner

FMUSIM = os.environ.get("PNEUCOSIM_FMUSIM")
REFERENCE = {2: os.environ.get("PNEUCOSIM_REFERENCE_FMUS2"), 3: os.environ.get("PNEUCOSIM_REFERENCE_FMUS3")}

UNSET = [name for name in ("PNEUCOSIM_FMUSIM", "PNEUCOSIM_REFERENCE_FMUS2", "PNEUCOSIM_REFERENCE_FMUS3")
         if not os.environ.get(name)]

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not FMUSIM, reason="needs fmusim: PNEUCOSIM_FMUSIM (the executable) is not set")]
needs_reference = pytest.mark.skipif(bool(UNSET), reason=f"needs fmusim and the Reference FMUs: {', '.join(UNSET)} not set")

# the Reference FMUs compared: their outputs, and the grid rows of their DefaultExperiment (stop/step + 1)
MODELS = {"VanDerPol": (("x0", "x1"), 2001), "Dahlquist": (("x",), 101), "BouncingBall": (("h", "v"), 301)}
SOLVERS = {"cvode-1e-4": ("cvode", 1e-4), "cvode-1e-8": ("cvode", 1e-8), "euler": ("euler", None)}

# The two hosts make the same calls with the same CVODE settings (or the same Euler steps), so they differ
# by rounding only: measured 4.7e-13 at most (BouncingBall's v at rtol 1e-8; Euler: VanDerPol's x1 1.4e-12,
# which the last bit between fmusim's times (k + 1)*h and the master's t_k + h carries over 2000 steps).
# Any difference in the algorithm (another step sequence, a bounce found elsewhere) is of the solver's own
# error: 1e-7 and more at rtol 1e-8 (BouncingBall against fmpy's step-bounded CVODE: 1.2e-7), 1e-4 at rtol
# 1e-4. 1e-10 lies between, a factor of 70 over the largest rounding and 1000 under that error.
AGREE = 1e-10
GLOBAL_ERROR = {1e-4: 1e-3, 1e-8: 1e-6}  # Dahlquist's distance from e^(-t) at each rtol, a factor 4 and 9 over the measured


@pytest.fixture(scope="module")
def fmusim():
    path = shutil.which(FMUSIM)
    if path is None:
        pytest.fail(f"PNEUCOSIM_FMUSIM={FMUSIM}: no such executable")
    return path


@pytest.fixture(scope="module")
def reference_fmus():
    folders = {v: os.path.abspath(REFERENCE[v]) for v in (2, 3)}
    for v, folder in folders.items():
        if not os.path.isfile(os.path.join(folder, "BouncingBall.fmu")):
            pytest.fail(f"PNEUCOSIM_REFERENCE_FMUS{v}={folder}: no BouncingBall.fmu there")
    return folders


def read_csv(path):
    """{column: values} of a CSV file of fmusim's (a header of quoted names, then numbers)."""
    with open(path) as f:
        names = [c.strip().strip('"') for c in f.readline().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


def run_fmusim(fmusim, fmu, out, *options):
    command = [fmusim, *map(str, options), "--output-file", str(out), str(fmu)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"{' '.join(command)}: exit {done.returncode}\n{done.stdout}{done.stderr}"
    return read_csv(out)


def on_grid(times, h):
    """(k, rows): the grid indices fmusim has a row at, t_k = k*h, and the last of its rows at each (the one
    after an event there); rows off the grid are left out."""
    k = np.rint(times / h).astype(int)
    near = np.flatnonzero(np.abs(times - k * h) <= 1e-9 * np.maximum(1.0, np.abs(times)))
    last = near[np.r_[k[near][1:] != k[near][:-1], True]]  # the rows are in time order
    return k[last], last


def events_of(times):
    """fmusim's events: it records a row before and one after each, at the event's time."""
    return len(times) - len(np.unique(times))


def run_master(fmu, h, stop, outputs, solver, folder):
    """The master's trace and its number of state events, the FMU in Model Exchange (the docs' scenario)."""
    raw = {"name": "fmusim", "master": {"step": h, "stop_time": stop},
           "fmus": {"m": {"fmu": str(fmu), "interface": "model-exchange", "solver": solver}},
           "output": {"interval": h, "variables": [f"m.{o}" for o in outputs]}, "metrics": None}
    result = runner.run(scenario.parse(raw), folder, plot=False)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["fmus"]["m"]["interface"] == "model-exchange"
    return result.trace, manifest["fmus"]["m"]["events"]["state"]


def bounces_by_hand(md, stop):
    """The number of the ball's bounces before `stop`, from its start values: h0 = h, fall under g; at a
    bounce v -> -e*v, and the ball rests where the speed after it is below v_min (the FMU's rule)."""
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    g, e, v_min = -start["g"], start["e"], start["v_min"]
    t, v, n = math.sqrt(2 * start["h"] / g), e * math.sqrt(2 * g * start["h"]), 0
    while t < stop:
        n += 1
        if v < v_min:
            return n
        t, v = t + 2 * v / g, e * v
    return n


def check_by_hand(model, md, method, rtol, trace, events, stop):
    """Independent of both hosts: Dahlquist's x' = -k*x by Euler's recursion x_n = (1 - k*h)^n, or near
    e^(-k*t) within CVODE's global error (measured 2.5e-4 at rtol 1e-4 and 1.1e-7 at 1e-8, in both hosts;
    bounded by GLOBAL_ERROR); BouncingBall's bounces under CVODE counted by hand."""
    if model == "Dahlquist":
        k = float(next(v.start for v in md.modelVariables if v.name == "k"))
        t, x = trace["time"], trace["m.x"]
        if method == "euler":
            h = t[1] - t[0]
            assert np.abs(x - (1 - k * h) ** np.arange(len(t))).max() < 1e-13
        else:
            assert np.abs(x - np.exp(-k * t)).max() < GLOBAL_ERROR[rtol]
    if model == "BouncingBall" and method == "cvode":
        assert events == bounces_by_hand(md, stop)
    if model != "BouncingBall":
        assert events == 0


@needs_reference
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_the_reference_fmus_in_model_exchange_equal_fmusims_runs(model, version, solver, fmusim, reference_fmus,
                                                                   tmp_path):
    """fmusim as the docs ran it (its DefaultExperiment; rtol 1e-4 is its default, no --tolerance) beside
    the master at the same settings: equal on the grid within AGREE, and the same state events. With Euler
    fmusim counts one event more where the FMU has event indicators: its memory of them starts at 0, so a
    positive one makes an event at the first step, t = h, where nothing changes (its two rows are equal)."""
    fmu = os.path.join(reference_fmus[version], f"{model}.fmu")
    outputs, n_rows = MODELS[model]
    md = fmpy.read_model_description(fmu)
    h, stop = float(md.defaultExperiment.stepSize), float(md.defaultExperiment.stopTime)
    assert round(stop / h) + 1 == n_rows  # the DefaultExperiment the docs measured
    method, rtol = SOLVERS[solver]
    options = ["--interface-type", "me", "--solver", method] + (["--tolerance", rtol] if rtol not in (None, 1e-4) else [])
    theirs = run_fmusim(fmusim, fmu, tmp_path / "fmusim.csv", *options)
    k, rows = on_grid(theirs["time"], h)
    assert list(k) == list(range(n_rows))

    master = {"method": method, "relative_tolerance": rtol} if method == "cvode" else {"method": "euler", "max_step": h}
    trace, events = run_master(fmu, h, stop, outputs, master, tmp_path / "out")
    assert np.abs(trace["time"] - k * h).max() < 1e-9
    for name in outputs:
        assert np.abs(trace[f"m.{name}"] - theirs[name][rows]).max() < AGREE, name

    artefact = int(method == "euler" and md.numberOfEventIndicators > 0)
    assert events_of(theirs["time"]) == events + artefact
    if artefact:
        first = np.flatnonzero(np.isclose(theirs["time"], h, rtol=0, atol=1e-12))
        assert len(first) == 2 and all(theirs[o][first[0]] == theirs[o][first[1]] for o in outputs)
    check_by_hand(model, md, method, rtol, trace, events, stop)


# pneucosim's native FMUs under a constant input (docs/native-fmus.md): fmusim's ME runs against its
# co-simulation runs of the same FMU, compared at the co-simulation times (every 1 ms, the FMUs' step).
# model: (u, stop time, co-simulation start values, rtol of --solver cvode, bound of cvode, bound of euler
# at 1 us). Co-simulation's RK4 (the plant at max_step 1e-6, the rig at its default) is far closer to the
# exact solution than either ME run, so the bounds are of fmusim's solver: CVode at that rtol, measured
# 2.1e-6 mm (the plant, y over 42.1 mm) and 9.6e-7 mm (the rig, over 45.3 mm), bounded five times over;
# forward Euler, first order, measured 3.6e-5 and 1.8e-4 mm at 1 us and twice that at 2 us.
NATIVE = {"PneumaticCylinder": (100.0, 2.0, {"max_step": 1e-6}, 1e-10, 1e-5, 1e-4),
          "PneumaticRig": (3000.0, 1.0, {}, 1e-8, 5e-6, 5e-4)}
H_NATIVE = 1e-3
EULER_STEPS = (1e-6, 2e-6)


def start_values(values):
    return [a for name, value in values.items() for a in ("--start-value", name, value)]


@pytest.fixture(scope="module")
def native(request):
    return {2: request.getfixturevalue("native_fmu_dir"), 3: request.getfixturevalue("native3_fmu_dir")}


@pytest.fixture(scope="module")
def co_simulation(fmusim, native, tmp_path_factory):
    """(model, version) -> fmusim's co-simulation run of the native FMU (its y), once per module."""
    runs = {}

    def run(model, version):
        if (model, version) not in runs:
            u, stop, start, *_ = NATIVE[model]
            out = tmp_path_factory.mktemp("cs") / f"{model}.csv"
            runs[model, version] = run_fmusim(fmusim, native[version] / f"{model}.fmu", out, "--interface-type", "cs",
                                              "--stop-time", stop, "--output-interval", H_NATIVE,
                                              *start_values({"u": u, **start}), "--output-variable", "y")
            assert (np.diff(runs[model, version]["y"]) >= 0).all()  # one way: no velocity reversal, no end stop
        return runs[model, version]
    return run


def run_native_me(fmusim, native, model, version, out, *solver):
    u, stop, *_ = NATIVE[model]
    return run_fmusim(fmusim, native[version] / f"{model}.fmu", out, "--interface-type", "me", *solver,
                      "--stop-time", stop, *start_values({"u": u}), "--output-variable", "y")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", NATIVE)
def test_the_native_fmus_under_fmusims_cvode_equal_their_co_simulation(model, version, fmusim, native, co_simulation,
                                                                       tmp_path):
    """The ME run's row at each co-simulation time (the last one there) within the bound; no state event."""
    _, stop, _, rtol, bound, _ = NATIVE[model]
    cs = co_simulation(model, version)
    me = run_native_me(fmusim, native, model, version, tmp_path / "me.csv", "--solver", "cvode", "--tolerance", rtol,
                       "--output-interval", H_NATIVE)
    k, rows = on_grid(me["time"], H_NATIVE)
    k_cs, rows_cs = on_grid(cs["time"], H_NATIVE)
    assert list(k) == list(k_cs) == list(range(round(stop / H_NATIVE) + 1))
    assert np.abs(me["y"][rows] - cs["y"][rows_cs]).max() < bound
    assert events_of(me["time"]) == 0


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", NATIVE)
def test_the_native_fmus_under_fmusims_euler_converge_to_their_co_simulation(model, version, fmusim, native,
                                                                            co_simulation, tmp_path):
    """Euler at 1 us within the bound, at first order (twice as far at 2 us). fmusim ends a run where its
    time is within 1e-5 (relative) of the stop time: at these steps short of it (at 2 s by 19 us), so the
    stop time itself has no row and is not compared. Its one event is the first-step artefact of the
    Reference FMUs' test above (a positive indicator against its memory's 0), where nothing changes."""
    _, stop, _, _, _, bound = NATIVE[model]
    cs = co_simulation(model, version)
    errors = []
    for step in EULER_STEPS:
        me = run_native_me(fmusim, native, model, version, tmp_path / f"{step}.csv", "--solver", "euler",
                           "--output-interval", step)
        t = me["time"]
        assert 0 < stop - t[-1] <= 1e-5 * stop
        k, rows = on_grid(t, H_NATIVE)
        assert list(k) == list(range(round(stop / H_NATIVE)))
        errors.append(np.abs(me["y"][rows] - cs["y"][k]).max())
        first = np.flatnonzero(np.isclose(t, step, rtol=0, atol=1e-15))
        assert events_of(t) == 1 and len(first) == 2 and me["y"][first[0]] == me["y"][first[1]]
    assert errors[0] < bound
    assert 1.8 < errors[1] / errors[0] < 2.2


@pytest.mark.parametrize("solver", ["cvode", "euler"])
@pytest.mark.parametrize("version", [2, 3])
def test_the_signals_step_lands_on_its_time_in_model_exchange(version, solver, fmusim, native, tmp_path):
    """A step off the output grid (0.4567 s, outputs every 10 ms) is a time event fmusim steps onto: two rows
    at that time, the left limit and then the new value, and the ME rows on the grid equal co-simulation's."""
    step_time, before, after = 0.4567, -1.0, 2.5
    fmu = native[version] / "SignalSource.fmu"
    common = ["--stop-time", 1.0, "--output-interval", 0.01, "--output-variable", "y",
              *start_values({"kind": 2, "step_time": step_time, "before": before, "after": after})]
    me = run_fmusim(fmusim, fmu, tmp_path / "me.csv", "--interface-type", "me", "--solver", solver, *common)
    cs = run_fmusim(fmusim, fmu, tmp_path / "cs.csv", "--interface-type", "cs", *common)
    t, y = me["time"], me["y"]
    at = np.flatnonzero(np.isclose(t, step_time, rtol=0, atol=1e-15))
    assert len(at) == 2 and list(y[at]) == [before, after] and events_of(t) == 1
    assert (y[t < step_time - 1e-15] == before).all() and (y[t > step_time + 1e-15] == after).all()
    k, rows = on_grid(t, 0.01)
    k_cs, rows_cs = on_grid(cs["time"], 0.01)
    assert list(k) == list(k_cs) == list(range(101)) and (y[rows] == cs["y"][rows_cs]).all()
