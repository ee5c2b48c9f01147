"""Build the tests' tiny C FMU (tests/support/c_fmu/counter.c): compiled with the system C compiler against
fmpy's FMI 2.0 headers, a hand-written modelDescription.xml beside it, zipped into an .fmu.

Its variables and behaviour are described in counter.c: Real x, y, u, stop_at; Integer counter, mode,
complete; Boolean odd. It asks to stop (fmi2Discard, then fmi2Terminated = true) at the first step at
or after stop_at when mode = 0; with complete = 1 it does that step first and says so
(fmi2LastSuccessfulTime = t + h), as the Reference FMU Stair does with the step to t = 9 s.
"""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

SOURCE = Path(__file__).parent / "c_fmu" / "counter.c"
GUID = "{7b2ad1c4-5d0e-4c1b-9f7e-counter00001}"
CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")

VARIABLES = [  # name, type, vr, causality, variability, start
    ("x", "Real", 0, "output", "continuous", "0"),
    ("u", "Real", 1, "input", "continuous", "0"),
    ("y", "Real", 2, "output", "continuous", "0"),
    ("stop_at", "Real", 3, "parameter", "fixed", "1e300"),
    ("counter", "Integer", 0, "output", "discrete", "0"),
    ("mode", "Integer", 1, "parameter", "fixed", "0"),
    ("complete", "Integer", 2, "parameter", "fixed", "0"),
    ("odd", "Boolean", 0, "output", "discrete", "false"),
]


def _description() -> str:
    rows = []
    for name, kind, vr, causality, variability, start in VARIABLES:
        initial = ' initial="exact"' if causality == "output" else ""
        attrs = f' start="{start}"' if start is not None else ""
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}"{initial}><{kind}{attrs}/></ScalarVariable>')
    outputs = "".join(f'<Unknown index="{i + 1}"/>' for i, v in enumerate(VARIABLES) if v[3] == "output")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Counter" guid="{GUID}" description="tests/support/c_fmu/counter.c"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>{outputs}</Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def _build(folder, source: Path, identifier: str, description: str, platform: str, *flags) -> Path:
    """folder/<Name>.fmu from one C file: the library compiled with -Wall -Werror, and the description."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / f"{identifier}.so"
    subprocess.run([CC, "-shared", "-fPIC", "-O1", "-Wall", "-Werror", *flags, "-o", str(library), str(source)],
                   check=True, capture_output=True, text=True)
    fmu = folder / f"{identifier.capitalize()}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description)
        z.write(library, f"binaries/{platform}/{identifier}.so")
    return fmu


def build_counter(folder: Path) -> Path:
    """folder/Counter.fmu, built from tests/support/c_fmu/counter.c."""
    return _build(folder, SOURCE, "counter", _description(), "linux64", "-I", str(Path(fmpy.__file__).parent / "c-code"))


SOURCE3 = SOURCE.with_name("counter3.c")
DESCRIPTION3 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Counter3" instantiationToken="{counter3}"
  description="tests/support/c_fmu/counter3.c" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="counter3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="exact" start="0"/>
    <Int32 name="counter" valueReference="2" causality="output" variability="discrete" initial="exact" start="0"/>
    <Boolean name="odd" valueReference="3" causality="output" variability="discrete" initial="exact" start="false"/>
    <Boolean name="even" valueReference="4" causality="output" variability="discrete" initial="exact" start="true"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/><Output valueReference="2"/><Output valueReference="3"/><Output valueReference="4"/>
  </ModelStructure>
</fmiModelDescription>
"""


def build_counter3(folder: Path) -> Path:
    """folder/Counter3.fmu (FMI 3.0 CS), built from tests/support/c_fmu/counter3.c."""
    return _build(folder, SOURCE3, "counter3", DESCRIPTION3, "x86_64-linux")


BALL_REALS = ("h", "v", "der(h)", "der(v)", "x", "der(x)", "u", "g", "e", "v_min", "kick", "t_kick", "h0")
BALL_STARTS = {"g": "9.81", "e": "0.7", "v_min": "0.1", "kick": "1", "t_kick": "1e300", "h0": "1", "u": "0"}


def _attr(name: str, value) -> str:
    """' name="value"', or nothing for None."""
    return "" if value is None else f' {name}="{value}"'


def _ball_reals() -> list:
    """(vr, name, causality and variability attributes, the vr of the state it is the derivative of or
    None, start or None) of ball.c's Reals, for either version's description."""
    out = []
    for vr, name in enumerate(BALL_REALS):
        if name.startswith("der("):
            out.append((vr, name, 'causality="local" variability="continuous"', BALL_REALS.index(name[4:-1]), None))
        elif name in ("h", "v", "x"):
            out.append((vr, name, 'causality="output" variability="continuous" initial="calculated"', None, None))
        else:
            causality, variability = ("input", "continuous") if name == "u" else ("parameter", "fixed")
            out.append((vr, name, f'causality="{causality}" variability="{variability}"', None, BALL_STARTS[name]))
    return out


def _ball_description() -> str:
    """tests/support/c_fmu/ball.c's model description: FMI 2.0 Model Exchange only."""
    rows = [f'<ScalarVariable name="{name}" valueReference="{vr}" {attrs}><Real'
            f'{_attr("derivative", None if state is None else state + 1)}{_attr("start", start)}/></ScalarVariable>'
            for vr, name, attrs, state, start in _ball_reals()]
    rows += ['<ScalarVariable name="bounces" valueReference="0" causality="output" variability="discrete" '
             'initial="exact"><Integer start="0"/></ScalarVariable>',
             *(f'<ScalarVariable name="{n}" valueReference="{vr}" causality="parameter" variability="fixed">'
               f'<Integer start="0"/></ScalarVariable>' for vr, n in ((1, "stop_after"), (2, "fail_after")))]
    outputs = "".join(f'<Unknown index="{i}"/>' for i in (1, 2, 5, 14))
    derivatives = "".join(f'<Unknown index="{i}"/>' for i in (3, 4, 6))
    body = "\n    ".join(rows)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Ball" guid="{{ball-0001}}" description="tests/support/c_fmu/ball.c"
  variableNamingConvention="structured" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="ball"/>
  <ModelVariables>
    {body}
  </ModelVariables>
  <ModelStructure>
    <Outputs>{outputs}</Outputs>
    <Derivatives>{derivatives}</Derivatives>
    <InitialUnknowns>{"".join(f'<Unknown index="{i}"/>' for i in range(1, 7))}</InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_ball(folder: Path) -> Path:
    """folder/Ball.fmu (FMI 2.0 Model Exchange), built from tests/support/c_fmu/ball.c."""
    return _build(folder, SOURCE.with_name("ball.c"), "ball", _ball_description(), "linux64",
                  "-I", str(Path(fmpy.__file__).parent / "c-code"))


BALL3_INTEGERS = ("bounces", "stop_after", "fail_after")  # Int32, vr 20, 21, 22 (ball3.c)


def _ball3_description() -> str:
    """tests/support/c_fmu/ball3.c's model description: FMI 3.0 Model Exchange only, ball.c's variables
    (Float64 vr as ball.c's Reals, Int32 from vr 20) and an independent time (vr 13)."""
    rows = ['<Float64 name="time" valueReference="13" causality="independent" variability="continuous"/>']
    rows += [f'<Float64 name="{name}" valueReference="{vr}" {attrs}{_attr("derivative", state)}{_attr("start", start)}/>'
             for vr, name, attrs, state, start in _ball_reals()]
    for k, name in enumerate(BALL3_INTEGERS):
        kind = ('causality="output" variability="discrete" initial="exact"' if k == 0 else
                'causality="parameter" variability="fixed"')
        rows.append(f'<Int32 name="{name}" valueReference="{20 + k}" {kind} start="0"/>')
    outputs = "".join(f'<Output valueReference="{vr}"/>' for vr in (0, 1, 4, 20))
    derivatives = "".join(f'<ContinuousStateDerivative valueReference="{vr}"/>' for vr in (2, 3, 5))
    unknowns = "".join(f'<InitialUnknown valueReference="{vr}"/>' for vr in range(6))
    body = "\n    ".join(rows)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Ball3" instantiationToken="{{ball-0001}}"
  description="tests/support/c_fmu/ball3.c" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="ball3"/>
  <ModelVariables>
    {body}
  </ModelVariables>
  <ModelStructure>
    {outputs}{derivatives}{unknowns}<EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
"""


def build_ball3(folder: Path) -> Path:
    """folder/Ball3.fmu (FMI 3.0 Model Exchange), built from tests/support/c_fmu/ball3.c (which includes
    ball.c's model)."""
    return _build(folder, SOURCE.with_name("ball3.c"), "ball3", _ball3_description(), "x86_64-linux",
                  "-I", str(Path(fmpy.__file__).parent / "c-code"))
