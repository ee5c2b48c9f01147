"""The C under AddressSanitizer and UndefinedBehaviorSanitizer (marker `sanitize`, run by .ci/run).

Every C file pneucosim compiles goes through one compiler command (builtin/standalone.py's compiler(): $CC,
else cc): the native FMUs (FMI 2.0 and 3.0), the loaders of the pythonfmu FMUs, the compiled loop
(cosim/kernel.c) and the recursion (analysis/theory/recursion.c). This lane sets CC to gcc with
-fsanitize=address,undefined in a fresh cache and runs the native trace tests, the compiled loop's and
the recursion's bit-for-bit tests, the default misuse fuzz and the Model Exchange tests (their fuzz too) in
a child pytest (not its wine cases: the
Windows binaries are mingw-w64's, not built with CC). The Python host loads
the sanitized libraries through ctypes, so the runtimes are preloaded (LD_PRELOAD), leak checking is
off for the interpreter (docs: NOTES "Sanitizers with a Python host"; leaks are valgrind's lane) and a
report ends the process with its own exit code: any finding fails the lane.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support.paths import ROOT

GCC = shutil.which("gcc")
ASAN_EXIT, UBSAN_EXIT = 86, 87
LANE = ["tests/test_native_traces.py", "tests/test_kernel.py",
        "tests/test_theory.py::test_compiled_recursion_equals_the_python_loop_to_the_bit", "tests/test_misuse.py",
        "tests/test_model_exchange.py", "tests/test_rig_exchange.py"]


def _runtime(name: str) -> str | None:
    path = subprocess.run([GCC, f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()
    return path if os.path.isabs(path) and os.path.exists(path) else None


RUNTIMES = [_runtime("libasan.so"), _runtime("libubsan.so")] if GCC else [None]
pytestmark = [pytest.mark.sanitize,
              pytest.mark.skipif(None in RUNTIMES, reason="needs gcc with libasan and libubsan")]


def sanitized_env(tmp_path: Path) -> dict:
    return {**os.environ, "CC": f"{GCC} -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer",
            "LD_PRELOAD": " ".join(RUNTIMES), "PNEUCOSIM_CACHE": str(tmp_path / "cache"),
            "XDG_CACHE_HOME": str(tmp_path / "xdg"), "PNEUCOSIM_FMU_DIR": str(tmp_path / "fmus"),
            "ASAN_OPTIONS": f"detect_leaks=0:exitcode={ASAN_EXIT}",
            "UBSAN_OPTIONS": f"halt_on_error=1:print_stacktrace=1:exitcode={UBSAN_EXIT}"}


@pytest.mark.parametrize("bug, exit_code, report", [
    ("char *p = malloc(4); p[4] = 1; free(p);", ASAN_EXIT, "heap-buffer-overflow"),
    ("int big = 2147483647; volatile int one = 1; big += one; (void) big;", UBSAN_EXIT, "signed integer overflow")])
def test_the_lane_reports_a_bug_in_a_library_loaded_by_python(tmp_path, bug, exit_code, report):
    """The control: the same compiler command and environment catch a planted bug (not a vacuous lane)."""
    env = sanitized_env(tmp_path)
    (tmp_path / "bug.c").write_text(f"#include <stdlib.h>\nvoid bug(void) {{ {bug} }}\n")
    subprocess.run([*env["CC"].split(), "-shared", "-fPIC", "-o", str(tmp_path / "bug.so"), str(tmp_path / "bug.c")],
                   check=True)
    proc = subprocess.run([sys.executable, "-c", f"import ctypes; ctypes.CDLL({str(tmp_path / 'bug.so')!r}).bug()"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == exit_code and report in proc.stderr, proc.stderr[-2000:]


def test_traces_compiled_loop_recursion_and_misuse_fuzz_have_no_findings(tmp_path):
    env = sanitized_env(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *LANE, "-k", "not wine"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=2400)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    assert "passed" in proc.stdout and "AddressSanitizer" not in out and "runtime error:" not in out, out[-4000:]
    built = next((tmp_path / "cache").rglob("kernel-*.so"))  # the compiled loop was built sanitized
    assert "libasan" in subprocess.run(["ldd", str(built)], capture_output=True, text=True).stdout
