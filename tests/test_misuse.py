"""Random misuse of every FMU binary: the host never crashes or hangs, and every call is answered as
FMI 2.0 says.

Random FMI 2.0 call sequences (tests/support/misuse/fmi2.py: all 34 functions, unknown and mistyped value
references, NULL arrays and components, NaN and inf, absurd steps, calls out of order, bad
fmi2Instantiate arguments) go through ctypes into each FMU's linux64 binary, many sequences per
child process (tests/support/misuse/run.py: a crash or a hang is blamed on the sequence the child started
last). An independent model of the FMI 2.0 state machine (tests/support/misuse/oracle.py, from the
specification and the modelDescription.xml as fmpy reads it) says for each call whether it is
legal: an illegal call must return fmi2Error with a message naming the function, a legal one OK or
Warning, a legal fmi2DoStep may also fail as the model's own Discard (with its message).

The same sequences go into each win64 binary under wine (tests/support/misuse/wine.py: a Windows host
cross-compiled with mingw-w64 makes the calls; the loader stands in front of a fake pythonfmu DLL
that aborts on any call the guard should have refused, since no Windows CPython runs here).

Default run: 200 sequences per FMU (50 under wine); `pytest -m slow tests/test_misuse.py`: 2,000 more
per FMU, under wine too. KINDS lists the FMU kinds, one line each.

The native FMI 3.0 FMUs get the same treatment by their own fuzzer (tests/support/misuse/fmi3.py, a
child process whose model of FMI 3.0's co-simulation rules is built from the model description):
2 x 400 sequences per FMU, every status and log checked, no crash.
"""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from pneucosim.builtin import build as fmus
from pneucosim.builtin import standalone
from support.misuse import run as misuse_run, wine as misuse_wine
from support.misuse.run import child_env
from support.paths import TESTS

pytestmark = pytest.mark.integration
KINDS = {  # FMU kind -> (the folder of its three built FMUs, from a pytest request; its win64 binary is the loader)
    "python": (lambda request: request.getfixturevalue("fmu_dir"), True),  # pythonfmu's, through the loaders
    "native": (lambda request: request.getfixturevalue("native_fmu_dir"), False),  # the C FMUs' own binaries
}
DEFAULT, SLOW = 200, 2000
WINE_DEFAULT, WINE_SLOW = 50, 2000
FUNCTIONS = 34  # every FMI 2.0 co-simulation function must have been called (in a run of DEFAULT sequences)
FMI3_CHILD, FMI3_SEQUENCES = "support.misuse.fmi3", 400  # per stream, two streams per FMI 3.0 FMU
needs_wine = pytest.mark.skipif(not (standalone.mingw() and misuse_wine.WINE),
                                reason="needs the mingw-w64 cross compiler and wine (see tests/test_portable.py)")


@pytest.fixture(scope="module", params=sorted(KINDS))
def kind(request):
    return request.param, Path(KINDS[request.param][0](request))


@pytest.fixture(scope="module")
def unzipped(kind, tmp_path_factory):
    """name -> (binary, unzipped folder) of each FMU of the kind."""
    out = {}
    for name in fmus.BUILTIN:
        folder = tmp_path_factory.mktemp(f"{kind[0]}-{name}")
        with zipfile.ZipFile(kind[1] / f"{name}.fmu") as z:
            z.extractall(folder)
        out[name] = (folder / "binaries" / "linux64" / f"{name}.so", folder)
    return out


def check(report, count, model=True):
    """No crash, hang or oracle mismatch, and the sequences went everywhere (model: a real model whose
    steps can fail, not fake_pythonfmu.c)."""
    shown = lambda items: "\n".join(f"seed {i['seed']}: {i.get('problems') or i.get('how', 'hang')}; last calls "
                                    f"{i['calls'][-4:]}{'; reproduced' if i.get('reproduced') else ''}\n"
                                    f"{i.get('stderr', '')[-600:]}" for i in items[:5])
    assert not report.crashes, f"{len(report.crashes)} crashes:\n{shown(report.crashes)}"
    assert not report.hangs, f"{len(report.hangs)} hangs:\n{shown(report.hangs)}"
    assert not report.problems, f"{len(report.problems)} sequences answered against FMI 2.0:\n{shown(report.problems)}"
    assert report.sequences == count
    stats = report.stats
    assert count < DEFAULT or len([k for k in stats if k.startswith("call ")]) == FUNCTIONS, sorted(stats)
    for state in ("instantiated", "initializationMode", "stepComplete", "terminated", "error") + ("stepFailed",) * model:
        assert stats[f"state {state}"] > 0, f"no call made in state {state}"
    assert stats["legal fmi2DoStep"] >= count and (stats["step status 2"] > 0 or not model)  # steps done, and failed
    refused = sum(n for k, n in stats.items() if k.startswith("call ")) - sum(
        n for k, n in stats.items() if k.startswith("legal "))
    assert refused > 10 * count  # most sequences misuse the FMU many times


@pytest.mark.parametrize("name", sorted(fmus.BUILTIN))
def test_random_misuse_never_crashes_and_is_answered_as_fmi_2_says(kind, unzipped, name):
    report = misuse_run.fuzz(*unzipped[name], range(DEFAULT))
    check(report, DEFAULT)
    if kind[0] == "native":  # canGetAndSetFMUstate: the state functions were used, legally as well
        assert all(report.stats[f"legal fmi2{f}FMUstate"] > 0 for f in ("Get", "Set", "Free", "Serialize", "DeSerialize"))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(fmus.BUILTIN))
def test_random_misuse_slow(unzipped, name):
    report = misuse_run.fuzz(*unzipped[name], range(DEFAULT, DEFAULT + SLOW))
    check(report, SLOW)


@pytest.fixture(scope="module")
def under_wine(kind, unzipped, tmp_path_factory, wine_env):
    """name -> misuse_wine's configuration for the kind's win64 binary of each FMU."""
    host = misuse_wine.build_host(tmp_path_factory.mktemp("wine-host"), wine_env)
    return {name: misuse_wine.prepare(tmp_path_factory.mktemp(f"wine-{kind[0]}-{name}"), folder, name,
                                      KINDS[kind[0]][1], host) for name, (_, folder) in unzipped.items()}


@needs_wine
@pytest.mark.parametrize("name", sorted(fmus.BUILTIN))
def test_random_misuse_of_the_win64_binary_under_wine(unzipped, under_wine, name):
    """The same sequences into the win64 binary (the loader, compiled with mingw-w64, in front of a stand-in
    for pythonfmu's DLL that aborts on any call the guard should have refused: support/misuse/wine.py)."""
    report = misuse_run.fuzz(None, unzipped[name][1], range(WINE_DEFAULT), wine=under_wine[name], batch=25)
    check(report, WINE_DEFAULT, model=False)


@pytest.mark.slow
@needs_wine
@pytest.mark.parametrize("name", sorted(fmus.BUILTIN))
def test_random_misuse_of_the_win64_binary_under_wine_slow(unzipped, under_wine, name):
    report = misuse_run.fuzz(None, unzipped[name][1], range(WINE_DEFAULT, WINE_DEFAULT + WINE_SLOW),
                             wine=under_wine[name])
    check(report, WINE_SLOW, model=False)


FATAL = """
import sys
sys.path.insert(0, sys.argv[3])
from ctypes import byref, c_double, c_uint
from support.misuse.fmi2 import Host
host = Host(sys.argv[1], sys.argv[2], sys.argv[2])
f, vr = host.f, {v.name: v.vr for v in host.table.values()}
cb = host.callbacks(True)
def new():
    return f["fmi2Instantiate"](b"p", 1, host.md.guid.encode(), host.resources, byref(cb), 0, 1)
reals = lambda *names: (c_uint * len(names))(*(vr[n] for n in names))
c = new()
print(f["fmi2SetReal"](c, reals("stribeck_velocity"), 1, (c_double * 1)(0.0)),
      f["fmi2EnterInitializationMode"](c), f["fmi2GetReal"](c, reals("F"), 1, (c_double * 1)()),
      f["fmi2GetReal"](c, reals("y"), 1, (c_double * 1)()), f["fmi2Reset"](c))
f["fmi2FreeInstance"](c)
print(*[m.replace("\\n", " ") for _, m in host.messages], sep="\\n")
c = new()
print(f["fmi2EnterInitializationMode"](c), f["fmi2ExitInitializationMode"](c), f["fmi2DoStep"](c, 0.0, 1e-3, 1))
f["fmi2FreeInstance"](c)
"""


def test_after_pythonfmus_fatal_the_instance_refuses_everything_and_frees_without_a_crash(fmu_dir, tmp_path):
    """An exception in a getter reaches pythonfmu as fmi2Fatal, and pythonfmu has then released the
    instance's Python objects. Any later call used to crash the host, fmi2FreeInstance too (it releases
    them again); now the guard refuses them and the loader leaves pythonfmu's instance allocated. The
    next instance works. The plant's F now reads nan where it is undefined, so the test's copy of the
    plant computes F as it used to: with stribeck_velocity = 0 it divides by zero."""
    with zipfile.ZipFile(fmu_dir / "PneumaticCylinder.fmu") as z:
        z.extractall(tmp_path)
    module = tmp_path / "resources" / "pneumatic_cylinder.py"
    code = module.read_text()
    assert "_or_nan(friction, self.M, self._v, self.params())" in code
    module.write_text(code.replace("_or_nan(friction, self.M, self._v, self.params())",
                                   "friction(self.M, self._v, self.params())"))
    proc = subprocess.run([sys.executable, "-c", FATAL, str(tmp_path / "binaries/linux64/PneumaticCylinder.so"),
                           str(tmp_path), str(TESTS)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    first, *messages, second = proc.stdout.splitlines()
    assert first == "0 0 4 3 3"  # set, enter: OK; F: fatal; then y and reset refused
    assert messages[0].startswith("pneucosim: Python: the Python already running in this process")
    assert "[getReal]" in messages[1] and "float division by zero" in messages[1]
    assert messages[2].startswith("fmi2GetReal: not allowed in state fatal")
    assert messages[3].startswith("fmi2Reset: not allowed in state fatal")
    assert messages[4].startswith("fmi2FreeInstance: pythonfmu's instance is left allocated")
    assert second == "0 0 0"


def spec(fmu: Path, folder: Path) -> tuple[Path, Path]:
    """(binary, spec file) of an FMU, the spec read from its modelDescription.xml by fmpy."""
    md = read_model_description(str(fmu))
    variables = [[v.valueReference, v.type, v.causality, v.variability] for v in md.modelVariables
                 if v.causality != "independent"]
    time = next(v.valueReference for v in md.modelVariables if v.causality == "independent")
    path = folder / f"{fmu.stem}.json"
    path.write_text(json.dumps({"token": md.instantiationToken, "variables": variables, "time": time}))
    binary = folder / f"{fmu.stem}.so"
    binary.write_bytes(zipfile.ZipFile(fmu).read(f"binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so"))
    return binary, path


@pytest.mark.parametrize("name", list(fmus.BUILTIN))
def test_random_fmi3_call_sequences_never_crash_and_follow_the_rules(native3_fmu_dir, tmp_path, name):
    binary, path = spec(native3_fmu_dir / f"{name}.fmu", tmp_path)
    discarded = 0
    for seed in (1, 2):  # two streams of FMI3_SEQUENCES sequences each
        proc = subprocess.run([sys.executable, "-m", FMI3_CHILD, str(binary), str(path), str(seed), str(FMI3_SEQUENCES)],
                              capture_output=True, text=True, timeout=300, env=child_env())
        assert proc.returncode == 0, (seed, proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
        counts = json.loads(proc.stdout.splitlines()[-1])
        assert counts["calls"] > 20 * FMI3_SEQUENCES * 0.5
        assert counts["illegal"] > counts["calls"] * 0.1  # the sequences really misuse the FMU
        assert counts["steps"] > FMI3_SEQUENCES  # ... and really step it
        discarded += counts["discarded"]
        assert counts["restored"] > 0  # FMU states were stored, serialized and deserialized
    assert discarded > 0  # ... up to the model's own failures (a retuned parameter it refuses)
