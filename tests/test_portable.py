"""FMUs that travel: the loader finds a CPython >= 3.10 on the target by itself, any such CPython runs
the FMUs with the same results, the host never aborts, and pneucosim imports without POSIX-only modules.

The C host (tests/support/c_host/host.c) runs the coupled loop with an empty environment. "A machine without
the build's Python" is made on this one, as root, with a private mount namespace: `unshare -m` and a
tmpfs over the build interpreter's prefix (sys.base_prefix), which hides it from the host alone. The
other interpreters are discovered (pyenv's versions folder, PATH, the standard folders), never named
here: every CPython >= 3.10 with a shared libpython that is not the build's is tried.
"""
import glob
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from pneucosim.builtin import build as fmus, standalone
from support.host import STEPS, coupled_args, logged_python, needs_cc, pneucosim_trace
from support.paths import C_HOST

pytestmark = pytest.mark.integration

PROBE = ("import sys, sysconfig; g = sysconfig.get_config_var; "
         "print(sys.version_info[0], sys.version_info[1], 1 if g('Py_GIL_DISABLED') else 0); "
         "print(g('LIBDIR') or ''); print(g('INSTSONAME') or ''); print(sys.base_prefix); "
         "print(sysconfig.get_path('stdlib'))")


def probe(exe):
    """(minor, libpython, prefix, stdlib) of a CPython 3 >= 3.10 with a shared libpython, else None."""
    try:
        out = subprocess.run([exe, "-I", "-S", "-c", PROBE], capture_output=True, text=True, timeout=60,
                             env={}).stdout.splitlines()
        major, minor, free_threaded = map(int, out[0].split())
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return None
    lib = Path(out[1]) / out[2]
    if major != 3 or minor < 10 or free_threaded or ".so" not in out[2] or not lib.is_file():
        return None
    return minor, str(lib), out[3], out[4]


def discover():
    """{realpath of libpython: (exe, minor, libpython, prefix, stdlib)} of the CPythons on this machine."""
    root = os.environ.get("PYENV_ROOT", os.path.expanduser("~/.pyenv"))
    names = sorted(glob.glob(f"{root}/versions/*/bin/python3.*"))
    for folder in ["/usr/local/bin", "/usr/bin", "/bin"] + os.environ.get("PATH", "").split(os.pathsep):
        names += sorted(glob.glob(f"{folder}/python3") + glob.glob(f"{folder}/python3.*"))
    found = {}
    for exe in dict.fromkeys(names):  # in that order: the first name of an interpreter names it
        if re.fullmatch(r"python3(\.\d+)?", Path(exe).name) and os.access(exe, os.X_OK):
            info = probe(exe)
            if info and os.path.realpath(info[1]) not in found:
                found[os.path.realpath(info[1])] = (exe, *info)
    return found


BUILD = standalone.build_python()
INTERPRETERS = discover()
OTHERS = {lib: i for lib, i in INTERPRETERS.items()
          if BUILD is None or lib != os.path.realpath(BUILD.libpython)}


def can_unshare():
    if os.geteuid() != 0 or not shutil.which("unshare"):
        return False
    return subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


needs_unshare = pytest.mark.skipif(not can_unshare(), reason="needs root and `unshare -m` (a private mount "
                                                              "namespace) to hide an interpreter")


def hidden(folders, cmd):
    """cmd run with an empty environment in a private mount namespace where folders are empty tmpfs."""
    mounts = " && ".join(f"{shutil.which('mount')} -t tmpfs none '{f}'" for f in folders)
    script = f"{mounts} && exec {shutil.which('env')} -i " + " ".join(f"'{c}'" for c in cmd)
    return [shutil.which("unshare"), "-m", "/bin/sh", "-c", script]


def run(cmd, env=None):
    return subprocess.run(list(map(str, cmd)), env=env or {}, capture_output=True, text=True, timeout=300)


def check_trace(proc, reference):
    assert proc.returncode == 0, proc.stderr[-3000:]
    c_trace = [[float(x) for x in line.split()] for line in proc.stdout.splitlines()]
    assert len(c_trace) == len(reference) == STEPS + 1
    diff = max(abs(a - b) for row, ref in zip(c_trace, reference) for a, b in zip(row, ref))
    assert diff <= 1e-12, f"max |C host - pneucosim| = {diff:.3g}"


@pytest.fixture(scope="module")
def reference(fmu_dir, tmp_path_factory):
    """pneucosim's own run of the case the C host runs (in this interpreter)."""
    return pneucosim_trace(fmu_dir, tmp_path_factory.mktemp("reference"))


@pytest.fixture
def fmu_copies(unzipped, tmp_path):
    """A private copy of the unzipped FMUs (a test may write their resources/python.txt)."""
    args = coupled_args(unzipped)
    for i in (3, 11):  # the two FMU folders in the host's arguments
        copy = tmp_path / Path(args[i]).name
        shutil.copytree(args[i], copy)
        args[i] = str(copy)
    return args


@needs_cc
@needs_unshare
@pytest.mark.skipif(BUILD is None, reason="the build interpreter has no shared libpython")
def test_build_prefix_hidden_the_fmus_find_another_python_by_themselves(host, fmu_copies, reference):
    others = [i for i in OTHERS.values() if not i[3].startswith(sys.base_prefix)]
    if not any(Path(i[0]).parent.as_posix() in ("/usr/local/bin", "/usr/bin", "/bin") for i in others):
        pytest.skip("no other CPython >= 3.10 with a shared libpython in /usr/local/bin, /usr/bin or /bin")
    proc = run(hidden([sys.base_prefix], [host, "coupled", *fmu_copies]))
    check_trace(proc, reference)
    logged = logged_python(proc.stderr)["SlidingModeController"]
    assert sys.base_prefix not in logged and "from the build interpreter" not in logged
    assert "Tried" not in proc.stderr


@needs_cc
@pytest.mark.parametrize("how", ["PNEUCOSIM_PYTHON", "python.txt"])
@pytest.mark.parametrize("lib", sorted(OTHERS), ids=[f"3.{OTHERS[k][1]}:{OTHERS[k][0]}" for k in sorted(OTHERS)])
def test_each_other_python_chosen_explicitly_gives_the_same_trace(host, fmu_copies, reference, lib, how):
    exe, minor, libpython, prefix, _ = OTHERS[lib]
    env = {}
    if how == "PNEUCOSIM_PYTHON":
        env["PNEUCOSIM_PYTHON"] = exe  # an executable, asked for its libpython
        origin = f"PNEUCOSIM_PYTHON={exe}"
    else:  # the file names the library itself (after a comment line, as a user may write it)
        for i in (3, 11):
            (Path(fmu_copies[i]) / "resources" / "python.txt").write_text(f"# chosen by hand\n  {libpython}\n")
        origin = f"resources/python.txt={libpython}"
    proc = run([host, "coupled", *fmu_copies], env)
    check_trace(proc, reference)
    logged = logged_python(proc.stderr)
    assert logged["SlidingModeController"].startswith(f"pneucosim: Python 3.{minor} from {origin}: ")
    assert logged["PneumaticCylinder"] == f"pneucosim: Python: the Python already running in this process ({libpython})"


def test_at_least_two_other_minor_versions_are_present():
    minors = sorted({i[1] for i in OTHERS.values()} - {sys.version_info[1]})
    if len(minors) < 2:
        pytest.skip(f"only {['3.%d' % m for m in minors]} besides this 3.{sys.version_info[1]} found here: "
                    f"the explicit-choice test needs two other minor versions with a shared libpython")
    assert all(m >= 10 for m in minors)


def failure(proc):
    """The loader's one failure message, after checking the host survived it."""
    assert proc.returncode == 3, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    assert "Fatal Python error" not in proc.stderr and "Python path configuration" not in proc.stderr
    assert "host: SlidingModeController: fmi2Instantiate returned NULL" in proc.stderr
    messages = [line for line in proc.stderr.splitlines() if "pneucosim: cannot start Python" in line]
    assert len(messages) == 1 and messages[0].startswith("[SlidingModeController] logStatusError (3): ")
    assert "PNEUCOSIM_PYTHON" in messages[0] and "python.txt" in messages[0]
    return messages[0]


@needs_cc
def test_an_explicit_choice_that_points_at_nothing_is_an_error_not_a_fallback(host, fmu_copies):
    message = failure(run([host, "coupled", *fmu_copies], {"PNEUCOSIM_PYTHON": "/no/such/python3"}))
    assert "PNEUCOSIM_PYTHON=/no/such/python3: no such file" in message
    assert "build interpreter" not in message  # not looked further: the choice was explicit
    for i in (3, 11):
        (Path(fmu_copies[i]) / "resources" / "python.txt").write_text("python3.99\n")
    message = failure(run([host, "coupled", *fmu_copies]))
    assert "resources/python.txt=python3.99: no such command" in message


@needs_cc
def test_a_host_pythonhome_without_a_standard_library_fails_cleanly(host, fmu_copies, tmp_path):
    empty = tmp_path / "empty-home"
    (empty / "lib").mkdir(parents=True)  # folders without a standard library: CPython would abort()
    message = failure(run([host, "coupled", *fmu_copies], {"PYTHONHOME": str(empty)}))
    assert f"PYTHONHOME={empty} (set by the host) holds no standard library" in message


@needs_cc
@needs_unshare
def test_no_python_anywhere_instantiation_fails_with_one_message_and_the_host_lives(host, fmu_copies):
    # hide the build's prefix and the standard library of every python3* the loader would find itself
    findable = [i for i in INTERPRETERS.values() if Path(i[0]).parent.as_posix() in ("/usr/local/bin", "/usr/bin", "/bin")]
    folders = sorted({sys.base_prefix} | {i[4] for i in findable if not i[4].startswith(sys.base_prefix)})
    message = failure(run(hidden(folders, [host, "coupled", *fmu_copies])))
    assert "no usable Python found" in message and "PNEUCOSIM_PYTHON: not set" in message
    assert "resources/python.txt: no setting" in message and "the build interpreter" in message
    if findable:  # each one was asked, and could not run without its standard library
        assert any(f"{exe}: did not run" in message for exe, *_ in findable), message


@needs_cc
def test_the_loader_exports_what_pythonfmus_binary_exports_and_needs_no_libpython(unzipped):
    if not shutil.which("nm") or not shutil.which("readelf"):
        pytest.skip("needs nm and readelf (binutils)")
    folder, model_identifier, _ = unzipped["PneumaticCylinder"][0]
    binaries = Path(folder) / "binaries" / "linux64"

    def exports(path):
        out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True).stdout
        return sorted(line.split()[-1] for line in out.splitlines() if " T fmi2" in line)

    loader, real = binaries / f"{model_identifier}.so", binaries / f"{model_identifier}.pythonfmu.so"
    assert exports(loader) == exports(real) and len(exports(loader)) == 34
    needed = subprocess.run(["readelf", "-d", str(loader)], capture_output=True, text=True).stdout
    assert "NEEDED" in needed and "libpython" not in needed


@pytest.mark.parametrize("lib", sorted(INTERPRETERS), ids=[f"3.{INTERPRETERS[k][1]}:{INTERPRETERS[k][0]}"
                                                           for k in sorted(INTERPRETERS)])
def test_fmu_code_imports_only_the_standard_library_and_its_resources(fmu_dir, tmp_path, lib):
    """Each FMU's slave module, imported by that interpreter with no site-packages (-I -S) and only its
    resources folder added: every module loaded comes from the standard library or from resources/."""
    exe = INTERPRETERS[lib][0]
    check = ("import sys, sysconfig, importlib\n"
             "res = sys.argv[1]; sys.path.insert(0, res)\n"
             "importlib.import_module(open(res + '/slavemodule.txt').read().strip())\n"
             "roots = (res, sysconfig.get_path('stdlib'), sysconfig.get_path('platstdlib'))\n"
             "bad = [n for n, m in sys.modules.items() if getattr(m, '__file__', None)\n"
             "       and not m.__file__.startswith(roots)]\n"
             "print('outside:', bad)\n")
    for name in fmus.BUILTIN:
        folder = tmp_path / name
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            z.extractall(folder)
        proc = run([exe, "-I", "-S", "-c", check, folder / "resources"])
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert proc.stdout.strip() == "outside: []"


def test_every_pneucosim_module_imports_with_the_posix_only_modules_blocked():
    """What Windows lacks (fcntl, termios, resource, pwd, grp) blocked in a fresh interpreter; the modules
    are discovered (pkgutil.walk_packages over every pneucosim package that gets loaded)."""
    script = r'''
import importlib, importlib.abc, pkgutil, sys, warnings
BLOCKED = {"fcntl", "termios", "resource", "pwd", "grp"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{name} is blocked (POSIX only)")
for name in BLOCKED:
    sys.modules.pop(name, None)
sys.meta_path.insert(0, Block())
warnings.simplefilter("ignore")  # e.g. filelock: "only soft file lock is available" without fcntl
import pneucosim
from pneucosim.builtin import build as fmus
sys.path.append(str(fmus.FMU_SRC))  # the slave scripts import their sibling modules, as inside an FMU
done, failed, walked = {"pneucosim"}, [], set()
while True:
    packages = [m for n, m in list(sys.modules.items()) if n.startswith("pneucosim") and hasattr(m, "__path__")
                and n not in walked]
    if not packages:
        break
    for package in packages:
        walked.add(package.__name__)
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if info.name in done:
                continue
            done.add(info.name)
            try:
                importlib.import_module(info.name)
            except Exception as exc:
                failed.append(f"{info.name}: {exc!r}")
print(len(done), "modules;", "failed:", failed, "subpackage modules:", sum(n.count(".") > 1 for n in done))
print("blocked loaded:", sorted(BLOCKED & set(sys.modules)))
'''
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    count, rest = proc.stdout.split(" modules;", 1)
    assert int(count) > 20 and "failed: []" in rest and "blocked loaded: []" in rest, proc.stdout
    assert int(rest.split("subpackage modules:")[1].split()[0]) > 0, proc.stdout  # subpackages walked too


# ---------------------------------------------------------------- win64: the loader cross-compiled with
# mingw-w64, checked statically and under wine (no Windows CPython can be installed here, so only the
# failing path runs: see docs/loader.md#win64)

MINGW = standalone.mingw()
OBJDUMP = shutil.which("x86_64-w64-mingw32-objdump")
WINE = next((w for w in (shutil.which("wine64"), "/usr/lib/wine/wine64", shutil.which("wine"))
             if w and os.access(w, os.X_OK)), None)
needs_mingw = pytest.mark.skipif(not (MINGW and OBJDUMP), reason="the mingw-w64 cross compiler is not installed "
                                                                 "(apt-get install gcc-mingw-w64-x86-64)")
needs_wine = pytest.mark.skipif(WINE is None, reason="wine is not installed (apt-get install --no-install-recommends wine64)")


def pe_exports(path):
    out = subprocess.run([OBJDUMP, "-p", str(path)], capture_output=True, text=True).stdout
    table = out.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    return sorted(line.split()[-1] for line in table.splitlines() if line.split() and line.split()[-1].startswith("fmi2"))


def pe_imports(path):
    out = subprocess.run([OBJDUMP, "-p", str(path)], capture_output=True, text=True).stdout
    return sorted(line.split("DLL Name:")[1].strip() for line in out.splitlines() if "DLL Name:" in line)


@needs_mingw
def test_the_win64_loader_exports_what_pythonfmus_dll_exports_and_imports_no_python(unzipped):
    folder, model_identifier, _ = unzipped["PneumaticCylinder"][0]
    binaries = Path(folder) / "binaries" / "win64"
    loader, real = binaries / f"{model_identifier}.dll", binaries / f"{model_identifier}.pythonfmu.dll"
    assert real.is_file(), "the build kept no pythonfmu win64 binary: was mingw-w64 found at build time?"
    assert pe_exports(loader) == pe_exports(real) and len(pe_exports(loader)) == 34
    assert "python3.dll" in pe_imports(real)
    assert not [name for name in pe_imports(loader) if name.lower().startswith("python")]


@pytest.fixture(scope="module")
def wine_host(tmp_path_factory, wine_env):
    """(run, dll, exports): the Windows test host compiled with mingw-w64, run under wine (the session's prefix)."""
    folder = tmp_path_factory.mktemp("wine")
    exe = folder / "win_host.exe"
    headers = Path(__import__("fmpy").__file__).parent / "c-code"
    proc = subprocess.run([MINGW, "-O2", "-Wall", f"-I{headers}", "-o", str(exe),
                           str(C_HOST / "win_host.c")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    base = wine_env

    def run_wine(*args, env=None):
        return subprocess.run([WINE, str(exe), *map(str, args)], env={**base, **(env or {})},
                              capture_output=True, text=True, timeout=300)
    return run_wine


def windows_path(path):
    return "Z:" + str(path).replace("/", "\\")


@needs_mingw
@needs_wine
def test_the_win64_loader_under_wine_without_a_windows_python_fails_cleanly(wine_host, unzipped, tmp_path):
    source, model_identifier, guid = unzipped["SlidingModeController"][0]
    folder = tmp_path / "fmu"
    shutil.copytree(source, folder)
    dll = folder / "binaries" / "win64" / f"{model_identifier}.dll"
    names = pe_exports(folder / "binaries" / "win64" / f"{model_identifier}.pythonfmu.dll")
    uri = "file:///" + windows_path(folder / "resources").replace("\\", "/")

    proc = wine_host(windows_path(dll), guid, uri, *names)  # a Windows without any Python
    assert proc.stdout.splitlines()[:3] == [f"exports {len(names)}", "version 2.0", "platform default"]
    assert proc.returncode == 3, proc.stderr[-3000:]
    messages = [line for line in proc.stderr.splitlines() if "pneucosim: cannot start Python" in line]
    assert len(messages) == 1 and messages[0].startswith("[instance] logStatusError (3): "), proc.stderr
    assert "no usable Python found" in messages[0] and "PNEUCOSIM_PYTHON: not set" in messages[0]
    assert "resources\\python.txt: no setting" in messages[0] and "python.txt." in messages[0]
    assert "no CPython 3.10 or newer registered" in messages[0] and "Fatal Python error" not in proc.stderr

    # an explicit choice that points at nothing is an error, named in the message
    proc = wine_host(windows_path(dll), guid, uri, env={"PNEUCOSIM_PYTHON": "C:\\NoPython\\python.exe"})
    assert proc.returncode == 3 and "PNEUCOSIM_PYTHON=C:\\NoPython\\python.exe: no such file" in proc.stderr

    # a folder that looks like an installation but has no standard library: refused before CPython starts
    fake = tmp_path / "Python312"
    fake.mkdir()
    for name in ("python312.dll", "python3.dll"):
        (fake / name).write_bytes(b"")
    (folder / "resources" / "python.txt").write_text(f"# chosen by hand\n{windows_path(fake / 'python312.dll')}\n")
    proc = wine_host(windows_path(dll), guid, uri)
    assert proc.returncode == 3 and "no standard library (no " in proc.stderr, proc.stderr
