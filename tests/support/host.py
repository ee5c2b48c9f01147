"""The plain C FMI host (c_host/host.c) the standalone, portable, exit and native-host tests run:
compiled with the system C compiler against fmpy's FMI 2.0 headers, run with an empty environment on
the unzipped FMUs; and pneucosim's own run of the case it runs. The conftest's fixtures `host` and
`unzipped` give the compiled host and the unzipped pythonfmu FMUs."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest
import yaml
from fmpy import read_model_description

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.builtin import build as fmus
from support.paths import C_HOST, SCENARIOS

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")
HOST_SRC = C_HOST / "host.c"
QUICKSTART = SCENARIOS / "quickstart.yaml"
H, STEPS, DELTA = 1e-3, 1000, 25.0


def compile_host(folder: Path) -> Path:
    """The C host, compiled into folder."""
    exe = folder / "host"
    headers = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run([CC, "-std=c99", "-O2", "-Wall", f"-I{headers}", "-o", str(exe),
                           str(HOST_SRC), "-ldl", "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def unzip_each(fmu_dir, tmp_path_factory, prefix=""):
    """name -> (host arguments DIR ID GUID, {variable: value reference}) of each unzipped FMU of fmu_dir
    (any kind)."""
    out = {}
    for name in fmus.BUILTIN:
        folder = tmp_path_factory.mktemp(prefix + name)
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            z.extractall(folder)
        md = read_model_description(str(folder))
        out[name] = ([str(folder), md.coSimulation.modelIdentifier, md.guid],
                     {v.name: str(v.valueReference) for v in md.modelVariables})
    return out


def run_host(host, *args):
    """Run the host with an empty environment; returns the completed process."""
    return subprocess.run([str(host), *map(str, args)], env={}, capture_output=True, text=True, timeout=300)


def coupled_args(unzipped):
    ctrl, cv = unzipped["SlidingModeController"]
    plant, pv = unzipped["PneumaticCylinder"]
    return [STEPS, H, DELTA, *ctrl, *(cv[n] for n in ("y", "v", "r", "u", "delta")),
            *plant, *(pv[n] for n in ("u", "y", "v"))]


def pneucosim_trace(fmu_dir, out_dir):
    """(time, y, u) columns of pneucosim's own Gauss-Seidel run of the same case."""
    raw = yaml.safe_load(QUICKSTART.read_text())
    raw["master"].update(stop_time=STEPS * H, step=H)
    raw["fmus"]["controller"]["parameters"] = {"delta": DELTA, "law": "sat"}
    raw["fmus"]["plant"]["parameters"] = {}  # the C host sets no plant parameter either
    raw["output"] = {"interval": H, "variables": ["plant.y", "controller.u"]}
    raw["metrics"] = None
    runner.run(scenario.parse(raw), out_dir, plot=False, fmu_dir=fmu_dir)
    names, data = read_trace(out_dir / "trace.csv")
    assert names == ["time", "plant.y", "controller.u"]
    return data


def logged_python(stderr):
    """instance -> the loader's log line saying which interpreter it uses."""
    return {line[1:].split("]")[0]: line.split("): ", 1)[1] for line in stderr.splitlines()
            if line.startswith("[") and "pneucosim: Python" in line}
