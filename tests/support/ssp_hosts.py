"""The cases both foreign SSP hosts run (tests/test_ecos.py, tests/test_libcosim.py), and pneucosim's
own run of each, made the same way for both."""
import copy

from pneucosim.config import scenario
from pneucosim.cosim.recorder import read_trace
from pneucosim.cosim.runner import run

H, STOP = 1e-3, 1.0
CASES = {  # plant parameters, reference signal
    "paper": ({}, {"type": "sine", "amplitude": 1.0, "frequency": 0.25}),
    # every connected output is nonzero at t0, so the first step shows the host's initial exchange
    "initial": ({"y0": 0.5}, {"type": "constant", "value": 2.0}),
}


def case_scenario(raw, plant, signal, algorithm="jacobi", fmi_version=None):
    """The paper scenario raw with a case's plant parameters and reference, step H, stop STOP."""
    raw = copy.deepcopy(raw)
    raw["master"].update(algorithm=algorithm, step=H, stop_time=STOP)
    if fmi_version is not None:
        raw["master"]["fmi_version"] = fmi_version
    raw["master"].pop("order")            # default order: the controller first
    raw["fmus"]["plant"]["parameters"].update(plant)
    raw["signals"]["controller.r"] = signal
    return raw


def case_trace(raw, out, fmu_dir):
    """(names, rows) of pneucosim's run of raw, written to out/trace.csv."""
    run(scenario.parse(raw), out, plot=False, fmu_dir=fmu_dir)
    return read_trace(out / "trace.csv")
