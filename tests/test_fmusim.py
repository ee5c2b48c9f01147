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

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not FMUSIM, reason="PNEUCOSIM_FMUSIM (the fmusim executable) is not set")]
needs_reference = pytest.mark.skipif(
    not (REFERENCE[2] and REFERENCE[3]),
    reason="PNEUCOSIM_REFERENCE_FMUS2 and PNEUCOSIM_REFERENCE_FMUS3 (the Reference FMUs' folders) are not both set")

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
