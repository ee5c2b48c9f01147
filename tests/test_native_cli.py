"""Choosing the FMU kind from a scenario and the command line: master.fmu_kind, fmus.<name>.kind,
--fmu-dir holding native FMUs, and a sweep whose grid runs both kinds (the same metrics)."""
import json

import pytest

from support.paths import SCENARIOS
from pneucosim.cli import main
from pneucosim.config import yamlio

pytestmark = pytest.mark.integration
QUICK = ["--set", "master.stop_time=0.6", "--set", "metrics.transient=0.3"]


def kinds_of(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    return {name: f["kind"] for name, f in manifest["fmus"].items()}


def test_fmu_kind_for_the_whole_run_and_for_one_instance(native_fmu_dir, tmp_path):
    quickstart = str(SCENARIOS / "quickstart.yaml")
    assert main(["run", quickstart, *QUICK, "--set", "master.fmu_kind=native", "--fmu-dir", str(tmp_path / "f"),
                 "--out", str(tmp_path / "a"), "--no-plot", "--quiet"]) == 0
    assert kinds_of(tmp_path / "a") == {"controller": "native", "plant": "native"}
    assert main(["run", quickstart, *QUICK, "--set", "fmus.plant.kind=python", "--set", "master.fmu_kind=native",
                 "--fmu-dir", str(tmp_path / "f"), "--out", str(tmp_path / "b"), "--no-plot", "--quiet"]) == 0
    assert kinds_of(tmp_path / "b") == {"controller": "native", "plant": "pythonfmu"}
    assert (tmp_path / "a" / "trace.csv").read_bytes() == (tmp_path / "b" / "trace.csv").read_bytes()


def test_fmu_dir_holding_native_fmus_serves_the_run(native_fmu_dir, tmp_path):
    assert main(["run", str(SCENARIOS / "quickstart.yaml"), *QUICK, "--fmu-dir", str(native_fmu_dir),
                 "--out", str(tmp_path / "a"), "--no-plot", "--quiet"]) == 0
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert all(f["path"].startswith(str(native_fmu_dir)) and f["kind"] == "native" for f in manifest["fmus"].values())


def test_an_unknown_kind_is_one_line_naming_the_key(tmp_path, capsys):
    code = main(["validate", str(SCENARIOS / "quickstart.yaml"), "--set", "master.fmu_kind=fortran"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "master.fmu_kind" in err[0] and "native" in err[0], err


def test_a_sweep_over_both_kinds_gives_the_same_metrics(native_fmu_dir, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump({"base": str(SCENARIOS / "quickstart.yaml"),
                                 "set": {"master.stop_time": 0.6, "metrics.transient": 0.3},
                                 "grid": {"master.fmu_kind": ["native", "python"], "master.step": [1e-3, 2e-3]}}))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--fmu-dir",
                 str(tmp_path / "f"), "--quiet"]) == 0
    lines = (tmp_path / "out" / "sweep.csv").read_text().splitlines()
    header, rows = lines[0].split(","), [line.split(",") for line in lines[1:]]
    kind, step, error = (header.index(k) for k in ("master.fmu_kind", "master.step", "max_abs_error_after_transient"))
    by = {(r[kind], r[step]): r[error] for r in rows}
    assert len(by) == 4 and all(by[("native", h)] == by[("python", h)] for h in ("0.001", "0.002"))


def only_native(folder):
    """Every FMU stamp in folder (and below) is a native build: nothing was built as pythonfmu there."""
    stamps = [json.loads(p.read_text()) for p in folder.rglob("*.fmu.json")]
    return bool(stamps) and all(s.get("kind") == "native" for s in stamps) and not (folder / "python").exists()


def test_fmu_dir_holding_native_fmus_serves_the_studies(native_fmu_dir, tmp_path, capsys, monkeypatch):
    """boundary, design --verify and convergence run on the folder's native FMUs as they are (every
    built-in name resolves into that folder; with one worker the boundary trials run in this process)."""
    import shutil

    from pneucosim.builtin import kinds
    from pneucosim.fmi import model
    folder = tmp_path / "native"
    shutil.copytree(native_fmu_dir, folder)
    resolved, real = [], kinds.resolve
    monkeypatch.setattr(kinds, "resolve", lambda *a, **k: resolved.append(real(*a, **k)) or resolved[-1])
    q, short = str(SCENARIOS / "quickstart.yaml"), ["--set", "master.stop_time=1", "--set", "metrics.transient=0.5"]
    assert main(["convergence", q, "--steps", "2e-3,1e-3,5e-4", "--out", str(tmp_path / "c"), *short,
                 "--set", "controller.delta=200", "--fmu-dir", str(folder)]) == 0
    assert main(["design", q, "--steps", "1e-3", "--algorithm", "gauss-seidel", "--verify", *short,
                 "--fmu-dir", str(folder), "--quiet"]) == 0
    assert main(["boundary", q, "--steps", "1e-3", "--algorithm", "gauss-seidel", "--out", str(tmp_path / "b"),
                 *short, "--workers", "1", "--fmu-dir", str(folder), "--quiet"]) == 0
    capsys.readouterr()
    assert only_native(folder) and len(resolved) >= 6
    assert all(p.parent == folder and model.model_info(p).kind == "native" for p in resolved)
