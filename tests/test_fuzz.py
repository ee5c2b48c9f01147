"""Bad input tried by machine: every shipped scenario and sweep file, mutated structurally.

A mutant is made from a shipped file by 1-3 operations on its tree (any node replaced by a value of
any YAML type, a key deleted or renamed, a list emptied) and, sometimes, one on its text (cut at
any byte, a control character or NUL inserted, a line duplicated: often a duplicate key). For each:

- the loader returns a valid scenario (sweep) or raises ScenarioError, on one line;
- through the CLI, in-process (cli.main, stderr captured): `validate` exits 0 or 2 with exactly one
  line on stderr; a valid mutant is run (`run`, stop_time capped at 20 steps, no figure) and
  exits 0, 1 (a simulation failure) or 2, one line; an invalid one is also given to one of `run`,
  `boundary`, `reference`, `convergence`, `export-ssp` (chosen by hypothesis), which must exit 2
  with one line. A sweep mutant is read and checked against the FMUs; when that fails, `sweep` must
  exit 2 with one line (a valid sweep mutant is not run: it would run its whole grid).

The same for the option values (--steps, --set, --workers, --scheduler, --interval) as random text.
The default run tries 500 documents and 300 option values; `pytest -m slow` tries 10,000 documents.
"""
import math
import shutil
import tempfile
import uuid
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from support.paths import SCENARIOS
from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.config.yamlio import loads
from pneucosim.errors import ScenarioError
from pneucosim.sweeps import spec as sweep_spec

FILES = sorted(SCENARIOS.glob("*.yaml"))
TREES = {path.name: loads(path.read_text()) for path in FILES}
OTHERS = ("run", "boundary", "reference", "convergence", "export-ssp")
# no shrinking: a failure is reported as found (shrinking a mutant through the CLI takes minutes)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
                phases=[Phase.explicit, Phase.reuse, Phase.generate], report_multiple_bugs=True)

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10), st.integers(), st.sampled_from([10**400, -10**30, 2**63]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1.0, 0.0]),
    st.text(max_size=12), st.sampled_from(["", "gauss", "plant.y", "controller.", ".", "../x", "1e-3x", "\x00", "\x7f"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                        st.dictionaries(st.text(max_size=6) | scalars, inner, max_size=3)),
                      max_leaves=6)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, child in node.items():
            yield from _paths(child, (*prefix, key))
    elif isinstance(node, list):
        for i, child in enumerate(node):
            yield from _paths(child, (*prefix, i))


def _get(node, path):
    for part in path:
        node = node[part]
    return node


def _mutate(data, tree):
    """One structural operation on a copy of tree."""
    tree = yaml.safe_load(yaml.safe_dump(tree))  # a deep copy with plain types
    path = data.draw(st.sampled_from(list(_paths(tree))))
    op = data.draw(st.sampled_from(["replace", "replace", "delete", "rename", "empty"]))
    if not path:
        return data.draw(values) if op == "replace" else tree
    parent, last = _get(tree, path[:-1]), path[-1]
    if op == "replace":
        parent[last] = data.draw(values)
    elif op == "delete":
        del parent[last]
    elif op == "rename" and isinstance(parent, dict):
        new = data.draw(st.one_of(st.text(max_size=8), st.just(str(last)[:-1]), st.just(f"{last}x"), scalars))
        try:
            parent[new] = parent.pop(last)
        except TypeError:  # an unhashable new key
            pass
    elif op == "empty" and isinstance(parent[last], (list, dict)):
        parent[last] = type(parent[last])()
    return tree


def _text(data, tree) -> bytes:
    text = yaml.safe_dump(tree, sort_keys=False, allow_unicode=True).encode()
    op = data.draw(st.sampled_from(["none", "none", "cut", "control", "duplicate"]))
    if op == "cut":
        return text[:data.draw(st.integers(0, len(text)))]
    if op == "control":
        at = data.draw(st.integers(0, len(text)))
        char = data.draw(st.sampled_from(["\x00", "\x01", "\x07", "\x1b", "\t", "\x7f", "\r", "\ufeff", "\u2028"]))
        return text[:at] + char.encode() + text[at:]
    if op == "duplicate":
        lines = text.splitlines(keepends=True) or [b""]
        i = data.draw(st.integers(0, len(lines) - 1))
        return b"".join(lines[:i + 1] + lines[i:])
    return text


def _one_line(capsys, code, allowed):
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if not line.startswith("pneucosim: warning:")]
    assert code in allowed, err
    assert len(errors) == (0 if code == 0 else 1), err
    assert "Traceback" not in err
    return err


@pytest.fixture
def folder():
    """A folder holding copies of the shipped files (so that a sweep mutant finds its base)."""
    path = Path(tempfile.mkdtemp(prefix="pneucosim-fuzz-"))
    for f in FILES:
        shutil.copy(f, path / f.name)
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _check_document(data, folder, capsys):
    name = data.draw(st.sampled_from(sorted(TREES)))
    tree = TREES[name]
    for _ in range(data.draw(st.integers(1, 3))):
        tree = _mutate(data, tree)
    path = folder / f"m{uuid.uuid4().hex[:8]}.yaml"
    path.write_bytes(_text(data, tree))
    if "sweep" in name:
        try:
            sweep_spec.check(sweep_spec.read(path))
        except ScenarioError:
            event("sweep: invalid, `sweep` exit 2")
            _one_line(capsys, main(["sweep", str(path), "--out", str(folder / "out" / uuid.uuid4().hex), "--quiet"]), {2})
            return
        event("sweep: valid (read and checked, not run)")
        return
    try:
        s = scenario.read(path)
    except ScenarioError:  # the CLI below must put it on one line
        s = None
    code = checked = main(["validate", str(path), "--quiet"])
    _one_line(capsys, code, {0, 2})
    if s is None:
        assert code == 2
        other = data.draw(st.sampled_from(OTHERS))
        argv = [other, str(path)] + (["--steps", "1e-3"] if other in ("boundary", "convergence") else []) + \
            (["--out", str(folder / "out" / uuid.uuid4().hex)])
        _one_line(capsys, main(argv), {2})
        event("scenario: invalid, exit 2")
        return
    m = s.master
    stop = m.start_time + 20 * m.step
    caps = ["--set", f"master.stop_time={stop!r}"] + (["--set", "metrics.transient=0"] if s.metrics else [])
    code = main(["run", str(path), "--out", str(folder / "out" / uuid.uuid4().hex), "--quiet", "--no-plot", *caps])
    _one_line(capsys, code, {0, 1, 2})
    event(f"scenario: loads, validate exit {checked}, run exit {code}")


@settings(max_examples=500, **SETTINGS)
@given(data=st.data())
@pytest.mark.integration
def test_mutated_documents_give_a_result_or_one_line(data, folder, capsys, fmu_dir):
    _check_document(data, folder, capsys)


@pytest.mark.slow
@settings(max_examples=10_000, **SETTINGS)
@given(data=st.data())
@pytest.mark.integration
def test_mutated_documents_many(data, folder, capsys, fmu_dir):
    _check_document(data, folder, capsys)


OPTIONS = [("boundary", "--steps"), ("convergence", "--steps"), ("run", "--set"), ("validate", "--set"),
           ("sweep", "--workers"), ("boundary", "--workers"), ("sweep", "--scheduler"), ("reference", "--interval")]
option_text = st.one_of(st.text(max_size=20), st.sampled_from(
    ["", "0", "-1", "nan", "inf", "1e400", "1:2:0", "1e-3:1e-2:100000000", "-1:1:3", "1,,2", "a=", "=1", "x.y=1",
     "master.step=[1", "master.step=\x00", "plant=1", "controller.delta.x=1", "99999999999999999999", "\x00"]))


@settings(max_examples=300, **SETTINGS)
@given(option=st.sampled_from(OPTIONS), value=option_text)
@pytest.mark.integration
def test_bad_option_values_give_one_line_and_exit_2(option, value, folder, capsys, fmu_dir):
    """Each option value is given to a command whose file is valid; a value that the command accepts
    would start a study or a sweep, so those are recognised first and not run (see below)."""
    command, flag = option
    target = folder / ("sweep_quick.yaml" if command == "sweep" else "quickstart.yaml")
    if flag == "--steps" and _accepted_steps(value) or flag == "--workers" and value.strip().isdecimal() and int(value) > 0 \
            or flag == "--scheduler" or flag == "--interval" and _positive(value):
        if flag == "--scheduler":  # any text is an address: give it an invalid sweep so nothing connects
            bad = folder / "bad.yaml"
            bad.write_text("base: quickstart.yaml\ngrid: {}\n")
            _one_line(capsys, main(["sweep", str(bad), flag, value, "--out", str(folder / "o")]), {2})
        return
    if flag == "--set":
        _set_value(command, target, value, folder, capsys)
        return
    argv = [command, str(target), flag, value, "--out", str(folder / "out" / uuid.uuid4().hex), "--quiet"]
    if command in ("boundary", "convergence") and flag != "--steps":
        argv += ["--steps", "0"]  # invalid: nothing runs
    _one_line(capsys, main(argv), {2})


def _set_value(command, target, value, folder, capsys):
    """--set VALUE: validate, or a run capped at 20 steps of the resulting scenario when it is valid."""
    if command == "validate":
        _one_line(capsys, main(["validate", str(target), "--set", value, "--quiet"]), {0, 2})
        return
    from pneucosim import api
    from pneucosim.config import overrides
    try:
        s = api.load(target, dict([overrides.parse_override(value)]))
    except ScenarioError:
        _one_line(capsys, main(["run", str(target), "--set", value, "--quiet"]), {2})
        return
    stop = s.master.start_time + 20 * s.master.step
    caps = ["--set", f"master.stop_time={stop!r}"] + (["--set", "metrics.transient=0"] if s.metrics else [])
    code = main(["run", str(target), "--set", value, *caps, "--out", str(folder / "out" / uuid.uuid4().hex),
                 "--quiet", "--no-plot"])
    _one_line(capsys, code, {0, 1, 2})


def _accepted_steps(text):
    from pneucosim.cli import _steps
    try:
        _steps(text)
        return True
    except ScenarioError:
        return False


def _positive(text):
    try:
        return math.isfinite(float(text)) and float(text) > 0
    except ValueError:
        return False
