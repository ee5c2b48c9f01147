"""PyFMI (Modelon's FMI importer over FMI Library) runs the paper loop of both FMU kinds like pneucosim.

Runs only where PyFMI was installed by hand: it is no dependency of pneucosim, has no current
release on PyPI and is built from its sources over FMI Library (docs/tools/pyfmi.md), so this module is
marked slow and skips when `import pyfmi` fails; neither the default run nor CI has PyFMI.
    pytest -q -m slow tests/test_pyfmi.py   # in a Python with both pneucosim and pyfmi

The work is bench/pyfmi_host.py's (loaded from the file): scenarios/quickstart.yaml, 1 s at 1 ms, exported
as an SSP for the system (controller, plant, SignalSource, connections, parameter values); PyFMI
loads each FMU with pyfmi.load_fmu and runs it in pyfmi.Master (fixed-step Jacobi) and in the
script's own Gauss-Seidel loop over PyFMI's FMUModelCS2 objects (the Master has no Gauss-Seidel), each
in a child process that then calls terminate() and free_instance() on every model and drops it
(PyFMI's deallocator then calls fmi2Terminate(NULL), which once crashed the pythonfmu FMUs). y and u
must equal pneucosim's run with the same coupling on the same FMUs to 1e-9 at every step (measured:
0.0), differ from its other coupling, and every child must exit 0.
"""
import importlib.util

import pytest

from support.paths import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.integration]

H, STOP = 1e-3, 1.0
TOL = 1e-9


def _bench():
    spec = importlib.util.spec_from_file_location("pyfmi_host", ROOT / "bench" / "pyfmi_host.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("kind", ["native", "python"])
def test_pyfmi_runs_the_loop_like_pneucosim(kind, fmu_dir, native_fmu_dir, tmp_path):
    pytest.importorskip("pyfmi", reason="PyFMI is not installed (it is built by hand, docs/tools/pyfmi.md)")
    folder = native_fmu_dir if kind == "native" else fmu_dir
    rows = _bench().compare(kind, folder, tmp_path, H, STOP)
    assert [r["algorithm"] for r in rows] == ["jacobi", "gauss-seidel"]
    for r in rows:
        what = f"{kind} {r['algorithm']}"
        assert r["returncode"] == 0 and r["freed"], f"{what}: terminate + free_instance: exit {r['returncode']}\n{r['stderr']}"
        assert r["rows"] == round(STOP / H) + 1, what
        assert r["dt"] <= 1e-12, f"{what}: times differ by {r['dt']:.3g}"
        for key in ("plant.y", "controller.u"):
            assert r[key] <= TOL, f"{what}: max |PyFMI - pneucosim| in {key} = {r[key]:.3g} > {TOL:.3g}"
            assert r[f"{key} size"] > 0.1, f"{what}: {key} never moved"
        assert r["controller.u other"] > 1e3 * TOL, f"{what}: indistinguishable from pneucosim's other coupling"
