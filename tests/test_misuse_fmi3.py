"""Misuse of the native FMI 3.0 FMUs: random call sequences through ctypes, in child processes
(tests/support/misuse/fmi3.py), each call's status and log checked against an independent model of FMI
3.0's co-simulation rules built from the model description. A crash would kill the child: none may."""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from pneucosim.fmi import build as fmus
from support.misuse.run import child_env

pytestmark = pytest.mark.integration
CHILD = "support.misuse.fmi3"
SEQUENCES = 400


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
    for seed in (1, 2):  # two streams of SEQUENCES sequences each
        proc = subprocess.run([sys.executable, "-m", CHILD, str(binary), str(path), str(seed), str(SEQUENCES)],
                              capture_output=True, text=True, timeout=300, env=child_env())
        assert proc.returncode == 0, (seed, proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
        counts = json.loads(proc.stdout.splitlines()[-1])
        assert counts["calls"] > 20 * SEQUENCES * 0.5
        assert counts["illegal"] > counts["calls"] * 0.1  # the sequences really misuse the FMU
        assert counts["steps"] > SEQUENCES  # ... and really step it
        discarded += counts["discarded"]
        assert counts["restored"] > 0  # FMU states were stored, serialized and deserialized
    assert discarded > 0  # ... up to the model's own failures (a retuned parameter it refuses)
