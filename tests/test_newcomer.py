"""What a new user tripped over (issue 25), one group per point: nothing on disk from bad input, one FMU
kind unless asked, progress on a terminal only, a design that fails in words, units everywhere,
errors in the right order, one policy for existing output, docs that match, and the papercuts."""
import io
import json
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

import pneucosim
from support.paths import ROOT, SCENARIOS
from pneucosim import progress
from pneucosim.cli import COMMANDS, main
from pneucosim.cli.parser import parser
from pneucosim.config import yamlio
from pneucosim.errors import ScenarioError, SimulationError
from pneucosim.files import staged_folder
from pneucosim.builtin import build, kinds, standalone

pytestmark = pytest.mark.integration
QUICK = str(SCENARIOS / "quickstart.yaml")
SHORT = ["--set", "master.stop_time=1", "--set", "metrics.transient=0.5"]
SHORT_SET = {"master.stop_time": 1, "metrics.transient": 0.5}


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def declared_units(fmu: Path) -> dict:
    """variable -> unit, read straight from an FMU's modelDescription.xml ('1' where none is declared)."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {v.get("name"): v[0].get("unit") or "1" for v in root.find("ModelVariables")}


# --- 1. bad input leaves nothing on disk; a job that fails after it started is marked failed ---------------

def test_bad_input_leaves_no_folder_and_the_corrected_rerun_just_works(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    typo = ["--set", "controller.deltaa=3", "--quiet"]
    for argv in (["run", QUICK, "--out", "try1"], ["run", QUICK], ["convergence", QUICK, "--steps", "2e-3,1e-3", "--out", "c"],
                 ["convergence", QUICK, "--steps", "2e-3,1e-3"], ["boundary", QUICK, "--steps", "1e-3", "--out", "b"],
                 ["reference", QUICK, "--out", "r"], ["laws", QUICK, "--steps", "1e-3", "--out", "l"]):
        assert main([*argv, *SHORT, *typo]) == 2, argv
        line = _err_line(capsys)
        assert "'deltaa' is not a variable of SlidingModeController (did you mean 'delta'?)" in line, (argv, line)
        assert list(tmp_path.iterdir()) == [], argv  # not even an empty folder
    assert main(["run", QUICK, "--out", "try1", *SHORT, "--quiet", "--no-plot"]) == 0
    assert (tmp_path / "try1" / "trace.csv").exists()


def test_bad_input_found_late_leaves_nothing_and_a_failure_marks_the_folder(tmp_path):
    with pytest.raises(ScenarioError), staged_folder(tmp_path / "late") as folder:
        (folder / "scenario.resolved.yaml").write_text("half")
        raise ScenarioError("found late")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(KeyboardInterrupt), staged_folder(tmp_path / "stopped") as folder:
        (folder / "trace.csv").write_text("time\n")
        raise KeyboardInterrupt
    assert (tmp_path / "stopped" / "failed.txt").read_text() == "failed: interrupted\n"
    assert (tmp_path / "stopped" / "trace.csv").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["stopped"]


def test_a_run_that_fails_after_it_started_leaves_its_folder_marked_failed(tmp_path, paper_raw):
    out = tmp_path / "out"
    events = [{"time": 0.3, "set": {"controller.delta": 0}}]
    with pytest.raises(SimulationError) as info:
        pneucosim.run(paper_raw, set={"master.stop_time": 0.6, "events": events}, out=out, plot=False)
    marker = (out / "failed.txt").read_text()
    assert marker.startswith("failed: ") and "delta must be > 0" in marker and str(info.value).split(":")[0] in marker
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"


# --- 2. one FMU kind unless asked: build, the cache, auto, and what is said ---------------------------------

@pytest.fixture
def plain_cache(tmp_path, monkeypatch):
    """The user cache in tmp_path, no $PNEUCOSIM_FMU_DIR, and only SignalSource built (short builds)."""
    monkeypatch.delenv("PNEUCOSIM_FMU_DIR", raising=False)
    monkeypatch.setenv("PNEUCOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(standalone, "mingw", lambda: None)
    for name in [n for n in build.BUILTIN if n != "SignalSource"]:
        monkeypatch.delitem(build.BUILTIN, name)
    return tmp_path / "cache" / "fmus"


def test_an_explicit_pythonfmu_build_never_makes_auto_take_the_slower_kind(plain_cache, capsys):
    assert kinds.preferred() == "native"
    assert main(["build", "--pythonfmu", "--no-standalone"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("pythonfmu FMUs (FMI 2.0") and str(plain_cache / "python" / "SignalSource.fmu") in out
    assert kinds.builtin("SignalSource") == plain_cache / "SignalSource.fmu"
    assert kinds.built("SignalSource", plain_cache) == ("native", 2)  # the kinds keep apart
    assert kinds.built("SignalSource", plain_cache / "python") == ("python", 2)
    assert main(["build"]) == 0
    assert capsys.readouterr().out.startswith(f"native FMUs (C, FMI 2.0) in {plain_cache}/:")
    build.build("SignalSource", plain_cache, standalone=False)  # what an older `pneucosim build` left there
    assert kinds.built("SignalSource", plain_cache) == ("python", 2)
    assert kinds.builtin("SignalSource") == plain_cache / "SignalSource.fmu"
    assert kinds.built("SignalSource", plain_cache) == ("native", 2)


def test_build_out_leaves_the_fmus_alone_and_they_serve_later_runs(plain_cache, tmp_path, capsys):
    folder = tmp_path / "mine"
    assert main(["build", "--out", str(folder)]) == 0
    assert capsys.readouterr().out.startswith(f"native FMUs (C, FMI 2.0) in {folder}/:")
    assert sorted(p.name for p in folder.iterdir()) == ["SignalSource.fmu"]  # no .lock, no *.fmu.json
    made = (folder / "SignalSource.fmu").stat().st_mtime_ns
    assert kinds.built("SignalSource", folder) == ("native", 2)
    assert kinds.builtin("SignalSource", folder) == folder / "SignalSource.fmu"
    assert (folder / "SignalSource.fmu").stat().st_mtime_ns == made  # used as it is, not rebuilt
    assert sorted(p.name for p in folder.iterdir()) == ["SignalSource.fmu"]


def test_the_run_summary_names_the_fmu_kind_the_loop_and_the_units(tmp_path, capsys):
    assert main(["run", QUICK, *SHORT, "--out", str(tmp_path / "r"), "--no-plot"]) == 0
    lines = capsys.readouterr().out.splitlines()
    manifest = json.loads((tmp_path / "r" / "manifest.json").read_text())
    kind = {f["kind"] for f in manifest["fmus"].values()}
    assert kind == {"pythonfmu"} and f"(pythonfmu FMUs, {manifest['loop']} loop) -> " in lines[0]
    e = declared_units(Path(manifest["fmus"]["controller"]["path"]))["e"]
    summary = {line.split()[0]: line.split()[1:] for line in lines[1:]}
    assert summary["max_abs_error_after_transient"][1] == e == "mm"
    assert summary["rms_error_after_transient"][1] == e and summary["tv_u_per_s"][1] == "1/s"


# --- 3. progress: on a terminal, for every long job; none when stderr is no terminal ------------------------

class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("job", ["run", "convergence", "reference", "laws", "design"])
def test_every_long_job_shows_progress_on_a_terminal_and_none_elsewhere(job, monkeypatch, capsys):
    monkeypatch.setattr(progress, "DELAY_S", 0.0)  # as if the job took longer than 2 s
    calls = {"run": lambda: pneucosim.run(QUICK, set=SHORT_SET, progress=True, trace=False),
             "convergence": lambda: pneucosim.convergence(QUICK, [2e-3, 1e-3], set=SHORT_SET, progress=True),
             "reference": lambda: pneucosim.reference(QUICK, set=SHORT_SET, progress=True),
             "laws": lambda: pneucosim.laws(QUICK, [1e-3], algorithms=["gauss-seidel"], dead_times="0",
                                            set=SHORT_SET, progress=True),
             "design": lambda: pneucosim.design(QUICK, [1e-3], algorithms=["gauss-seidel"], verify=True,
                                                set=SHORT_SET, progress=True)}
    calls[job]()
    assert capsys.readouterr().err == ""  # pytest's stderr is no terminal: no bar in logs or CI output
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    calls[job]()
    monkeypatch.undo()
    assert re.search(r"\d+%\|", terminal.getvalue()), terminal.getvalue()


# --- 4. design with a step too long for the loop: failed rows in words, never a traceback or a negative δ ----

def test_design_with_steps_too_long_for_the_loop_fails_its_rows_in_words(capsys):
    path = SCENARIOS / "boundary_paper.yaml"
    assert main(["design", str(path), "--steps", "1,0.5,0.1"]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and captured.err.startswith("pneucosim: ")
    from pneucosim.analysis.theory.loop import loop
    c1 = loop(pneucosim.load(path)).pieces[0].controller.c1
    too_long = [line for line in captured.out.splitlines() if "too long for the loop" in line]
    assert {line.split(",")[0] for line in too_long} == {"failed: h = 1", "failed: h = 0.5"}  # c1·h >= 2/3
    assert all(f"h < {2 / (3 * c1):.3g} s" in line and ", jacobi," in line for line in too_long)
    deltas = [float(x) for x in re.findall(r"delta=(-?[0-9.e+-]+)", captured.out)]
    assert all(d > 0 for d in deltas), deltas


# --- 5. units on every figure, table and summary; trace.csv keeps its names --------------------------------

def test_the_manifest_and_the_figure_give_the_units_the_fmus_declare(tmp_path, monkeypatch):
    from pneucosim.cosim import plots
    drawn = []
    real = plots.save
    monkeypatch.setattr(plots, "save", lambda fig, path, dpi=110: drawn.append(
        ([ax.get_ylabel() for ax in fig.axes], fig._suptitle.get_text())) or real(fig, path, dpi))
    result = pneucosim.run(QUICK, set=SHORT_SET, out=tmp_path / "r")
    header = (tmp_path / "r" / "trace.csv").read_text().splitlines()[0].split(",")
    fmus = {name: declared_units(Path(f["path"])) for name, f in result.manifest["fmus"].items()}
    expected = {"time": "s", **{c: fmus[c.split(".")[0]][c.split(".", 1)[1].split(":")[0]] for c in header[1:]}}
    assert result.manifest["units"] == expected and list(result.manifest["units"]) == header
    (labels, title), = drawn
    c = fmus["controller"]
    assert labels == [f"position [{fmus['plant']['y']}]", f"error e [{c['e']}]", f"command u [{c['u']}]", "S/δ [1]"]
    assert title.endswith("h = 0.001 s")


def test_the_sweep_heatmap_and_the_design_table_carry_units(tmp_path, monkeypatch, fmu_dir, capsys):
    from pneucosim.sweeps import heatmaps
    seen, real = [], heatmaps.heatmap
    monkeypatch.setattr(heatmaps, "heatmap", lambda *a, **k: seen.append(k) or real(*a, **k))
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump({"base": QUICK, "set": SHORT_SET, "grid": {"master.step": [1e-3, 2e-3],
                                                                          "controller.delta": [10, 25]}}))
    pneucosim.sweep(path, out=tmp_path / "out", workers=1)
    c = declared_units(fmu_dir / "SlidingModeController.fmu")
    (k,) = seen
    assert (k["x_label"], k["y_label"], k["metric"]) == \
        ("master.step [s]", f"controller.delta [{c['delta']}]", f"max_abs_error_after_transient [{c['e']}]")
    assert main(["design", QUICK, "--steps", "1e-3", "--algorithm", "gauss-seidel", *SHORT]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "h [s]" in head and f"delta_min [{c['delta']}]" in head and f"pred max|e| [{c['e']}]" in head


# --- 6. errors in the order that helps, with the did-you-mean ---------------------------------------------

def test_a_typo_in_a_grid_key_is_reported_before_the_heatmap_that_names_the_right_key(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump({"base": QUICK, "grid": {"master.step": [1e-3], "controller.deltaa": [10, 25]},
                                 "heatmap": {"x": "master.step", "y": "controller.delta"}}))
    with pytest.raises(ScenarioError) as info:
        pneucosim.sweep(path)
    text = str(info.value)
    assert text.startswith(f"{path}: grid.controller.deltaa = 10: ") and "(did you mean 'delta'?)" in text
    assert "heatmap" not in text


# --- 7. one policy for existing output, in each interface's own words --------------------------------------

def test_every_command_refuses_existing_output_unless_overwrite(tmp_path, capsys, paper_raw):
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(yamlio.dump({"base": QUICK, "set": SHORT_SET, "grid": {"controller.delta": [25]}}))
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "old.txt").write_text("mine")
    ssp = tmp_path / "s.ssp"
    ssp.write_text("not an archive")
    for argv in (["run", QUICK, *SHORT, "--out", str(taken)], ["sweep", str(sweep_file), "--out", str(taken)],
                 ["export-ssp", QUICK, "-o", str(ssp)], ["reference", QUICK, *SHORT, "--out", str(taken)]):
        assert main([*argv, "--quiet"]) == 2, argv
        line = _err_line(capsys)
        assert "exists already; pass --overwrite to replace it" in line and "overwrite=True" not in line, line
    assert (taken / "old.txt").exists() and ssp.read_text() == "not an archive"
    assert main(["sweep", str(sweep_file), "--out", str(taken), "--overwrite", "--workers", "1", "--quiet"]) == 0
    assert not (taken / "old.txt").exists() and (taken / "sweep.csv").exists()
    assert main(["export-ssp", QUICK, "-o", str(ssp), "--overwrite", "--quiet"]) == 0 and zipfile.is_zipfile(ssp)
    with pytest.raises(ScenarioError) as info:
        pneucosim.run(paper_raw, out=taken)
    assert "pass overwrite=True to replace it" in str(info.value) and "--overwrite" not in str(info.value)


# --- 8. the docs say what the commands do ------------------------------------------------------------------

def _synopsis(text: str, command: str) -> str:
    """The synopsis lines of one command in cli.md (its first line and the indented ones after it)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"    pneucosim {command} "))
    end = next(i for i in range(start + 1, len(lines)) if not lines[i].startswith("       "))
    return " ".join(lines[start:end])


def test_cli_md_lists_every_option_of_every_command():
    text = (ROOT / "docs" / "cli.md").read_text()
    sub = next(a for a in parser()._actions if a.dest == "command")
    missing = {name: [o for a in p._actions for o in a.option_strings if o.startswith("--") and o != "--help"
                      and o not in _synopsis(text, name)] for name, p in sub.choices.items() if name != "schema"}
    assert not any(missing.values()), missing


def test_the_docs_name_functions_that_exist_and_agree_on_numbers():
    import fmpy.validation
    assert callable(fmpy.validation.validate_fmu)
    for path in [*(ROOT / "docs").glob("*.md"), ROOT / "docs" / "fmu_variables.py", ROOT / "README.md"]:
        assert "fmpy.validate_fmu" not in path.read_text(), path
    readme = re.search(r"`quickstart.yaml` \| [^|]*\(δ_min ≈ (\d+)\)", (ROOT / "README.md").read_text()).group(1)
    assert re.search(r"delta_min ≈ (\d+)", pneucosim.load(QUICK).description).group(1) == readme
    commands = {name.replace("-", "_") for name in COMMANDS} - {"schema"}
    assert commands <= set(pneucosim.API) and all(callable(getattr(pneucosim, n)) for n in commands)
    doc = pneucosim.run.__doc__
    assert all(word in doc for word in ("set:", "progress:", "fmu_dir:", "out:", "overwrite:"))
    assert "staged_folder" not in doc and "cosim.runner" not in doc


# --- 9. papercuts ------------------------------------------------------------------------------------------

def test_version_and_a_help_blurb_for_users(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"pneucosim {pneucosim.__version__}"
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "api.py" not in text and "delegates" not in text and "pneucosim run scenarios/quickstart.yaml" in text


@pytest.mark.parametrize("command", ["boundary", "design", "convergence", "laws"])
@pytest.mark.parametrize("steps", ["-1e-4", "-1e-4:1e-3:3", "1e-4,-1e-3"])
def test_a_negative_step_gets_the_validators_message(command, steps, capsys):
    assert main([command, QUICK, "--steps", steps]) == 2
    assert _err_line(capsys) == f"pneucosim: error: --steps {steps}: every step must be > 0"


def test_a_sweep_file_given_to_run_is_named_as_one_and_validate_counts_in_words(tmp_path, capsys, paper_raw):
    sweep_file = SCENARIOS / "sweep_quick.yaml"
    assert main(["run", str(sweep_file)]) == 2
    assert _err_line(capsys) == (f"pneucosim: error: {sweep_file}: this is a sweep file (base, grid), not a "
                                 f"scenario: use pneucosim sweep {sweep_file}")
    paper_raw["events"] = [{"time": 1.0, "set": {"plant.M0": 60.0}}]
    path = tmp_path / "one.yaml"
    path.write_text(yamlio.dump(paper_raw))
    assert main(["validate", str(path)]) == 0
    assert "(2 instances, 3 connections, 1 event, order controller -> plant)" in capsys.readouterr().out
