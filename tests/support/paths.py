"""Where things are: the checkout, its scenarios, the tests' own folders; and the small paper scenario
the tests start from (the paper_raw fixture gives a fresh copy)."""
from pathlib import Path

SUPPORT = Path(__file__).resolve().parent
TESTS = SUPPORT.parent
ROOT = TESTS.parent
SCENARIOS = ROOT / "scenarios"
C_HOST = SUPPORT / "c_host"  # the C FMI hosts and test libraries
C_FMU = SUPPORT / "c_fmu"  # the tests' own C FMUs (cfmu.py builds them)
PY_FMU = SUPPORT / "py_fmu"  # a pythonfmu slave of the tests' own

PAPER_RAW = {
    "name": "test",
    "master": {"algorithm": "gauss-seidel", "order": ["controller", "plant"], "step": 1e-3,
               "start_time": 0.0, "stop_time": 2.0},
    "fmus": {"controller": {"fmu": "SlidingModeController", "parameters": {"delta": 25.0, "law": "sat"}},
             "plant": {"fmu": "PneumaticCylinder", "parameters": {}}},
    "connections": [["plant.y", "controller.y"], ["plant.v", "controller.v"], ["controller.u", "plant.u"]],
    "signals": {"controller.r": {"type": "sine", "amplitude": 1.0, "frequency": 0.25}},
    "output": {"interval": 1e-3, "variables": ["plant.y", "plant.v", "controller.u", "controller.e",
                                               "controller.S", "controller.ym"]},
    "metrics": {"transient": 0.5},
}
