"""Where pneucosim puts what it builds for itself: the user cache folder, never the working folder."""
import os
import subprocess
import sys

import pytest

from support.paths import SCENARIOS
from pneucosim import files
from pneucosim.builtin import build as fmus

pytestmark = pytest.mark.integration


def test_a_run_writes_nothing_into_the_working_folder(tmp_path):
    work, cache = tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PNEUCOSIM_FMU_DIR"}
    env["PNEUCOSIM_CACHE"] = str(cache)
    proc = subprocess.run([sys.executable, "-m", "pneucosim", "run", str(SCENARIOS / "quickstart.yaml"),
                           "--set", "master.stop_time=0.5", "--set", "metrics.transient=0.2",
                           "--out", str(tmp_path / "out"), "--no-plot", "--quiet"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert list(work.iterdir()) == []
    assert sorted(p.name for p in (cache / "fmus").glob("*.fmu")) == ["PneumaticCylinder.fmu",
                                                                      "SlidingModeController.fmu"]
    assert (tmp_path / "out" / "trace.csv").is_file()


def test_the_default_folders(monkeypatch, tmp_path):
    monkeypatch.delenv("PNEUCOSIM_FMU_DIR", raising=False)
    monkeypatch.setenv("PNEUCOSIM_CACHE", str(tmp_path))
    assert files.cache_dir() == tmp_path and fmus.default_fmu_dir() == tmp_path / "fmus"
    monkeypatch.delenv("PNEUCOSIM_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform == "linux":
        assert files.cache_dir() == tmp_path / "xdg" / "pneucosim"
    monkeypatch.setenv("PNEUCOSIM_FMU_DIR", str(tmp_path / "mine"))
    assert fmus.default_fmu_dir() == tmp_path / "mine"
