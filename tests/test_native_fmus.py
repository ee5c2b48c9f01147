"""The native FMUs as files, for each FMI version: valid (FMI 2.0 or 3.0), binaries that need only the
C library and export every function of their version (and none of the other), on Linux and Windows.
FMI 2.0: the same variables as the pythonfmu FMUs (beside what Model Exchange adds), no Python and no execution tool, sources that
build them again, a build cache keyed on the sources and the platforms, and the choice between the
two kinds (builtin/kinds.py). FMI 3.0: the same variables as the FMI 2.0 FMUs (read separately from each
description), a ModelStructure that lists every output, capabilities, sources/ with a
buildDescription.xml that rebuilds the shipped binary, and the build's command line."""
import copy
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import pneucosim
from pneucosim.cli import main
from pneucosim.builtin import build as fmus, exchange, kinds, native, standalone

pytestmark = pytest.mark.integration
NAMES = list(fmus.BUILTIN)
FOLDERS = {2: "native_fmu_dir", 3: "native3_fmu_dir"}  # FMI version -> the fixture of its native FMUs
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}  # the binaries' folders
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
FUNCTIONS2 = [  # every co-simulation function of fmi2Functions.h (FMI 2.0)
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", *[f"fmi2{op}{t}" for op in ("Get", "Set") for t in ("Real", "Integer", "Boolean", "String")],
    "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
    *[f"fmi2Get{t}Status" for t in ("", "Real", "Integer", "Boolean", "String")]]
FUNCTIONS3 = [  # every function of fmi3Functions.h (FMI 3.0)
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution", "fmi3FreeInstance", "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode", "fmi3EnterEventMode", "fmi3Terminate", "fmi3Reset",
    *[f"fmi3{op}{t}" for op in ("Get", "Set") for t in ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16",
                                                         "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String",
                                                         "Binary", "Clock")],
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies", "fmi3GetFMUState", "fmi3SetFMUState",
    "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep", "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition"]
FUNCTIONS = {2: FUNCTIONS2, 3: FUNCTIONS3}


@pytest.fixture(params=sorted(FOLDERS), ids=lambda version: f"fmi{version}")
def built(request):
    """(FMI version, the folder of the native FMUs of that version)."""
    return request.param, request.getfixturevalue(FOLDERS[request.param])


def description(path):
    return ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validates_the_native_fmu(built, name):
    version, folder = built
    path = str(folder / f"{name}.fmu")
    assert validate_fmu(path) == []
    md = read_model_description(path)
    assert md.fmiVersion == f"{version}.0" and md.coSimulation is not None
    # Model Exchange beside co-simulation: the plant and signal, both versions (tests/test_model_exchange.py)
    assert (md.modelExchange is not None) == (name in exchange.MODELS)


@pytest.mark.parametrize("name", NAMES)
def test_the_linux_binary_needs_only_libc_and_libm_and_exports_its_version(built, tmp_path, name):
    version, folder = built
    zipfile.ZipFile(folder / f"{name}.fmu").extractall(tmp_path)
    binary = str(tmp_path / "binaries" / PLATFORMS[version][0] / f"{name}.so")
    out = subprocess.run(["readelf", "-d", binary], capture_output=True, text=True, check=True).stdout
    needed = sorted(line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line)
    assert needed == ["libc.so.6", "libm.so.6"]
    symbols = subprocess.run(["nm", "-D", "--defined-only", binary], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in symbols.splitlines()}
    assert exported >= set(FUNCTIONS[version])
    assert not any(s.startswith(f"fmi{5 - version}") for s in exported)  # one FMI version per binary


@pytest.mark.skipif(standalone.mingw() is None, reason="mingw-w64 is not installed")
@pytest.mark.parametrize("name", NAMES)
def test_the_windows_binary_imports_only_system_dlls(built, tmp_path, name):
    version, folder = built
    zipfile.ZipFile(folder / f"{name}.fmu").extractall(tmp_path)
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    out = subprocess.run([objdump, "-p", str(tmp_path / "binaries" / PLATFORMS[version][1] / f"{name}.dll")],
                         capture_output=True, text=True, check=True).stdout
    dlls = {line.split(":")[1].strip().lower() for line in out.splitlines() if "DLL Name" in line}
    assert dlls and dlls <= {"kernel32.dll", "msvcrt.dll"}
    exports = out[out.index("[Ordinal/Name Pointer] Table"):]
    assert all(f in exports for f in FUNCTIONS[version])


@pytest.mark.parametrize("name", NAMES)
def without_model_exchange(root, name):
    """root without what the Model Exchange interface adds (exchange.py), checked to be only that: the
    added state locals (exchange.LOCALS) and the der(x) variables after the model's own, <Derivatives>,
    their InitialUnknowns, and the unit definitions only they use."""
    states = [state for state, _unit, _text in exchange.MODELS.get(name, ((), 0))[0]]
    locals_ = [local for local, _unit, _text in exchange.LOCALS.get(name, ())]
    variables = root.find("ModelVariables")
    scalars = variables.findall("ScalarVariable")
    n_extra = len(locals_) + len(states)
    extra = scalars[len(scalars) - n_extra:] if n_extra else []
    assert [v.get("name") for v in extra] == locals_ + [f"der({x})" for x in states]
    index = {v.get("name"): str(i) for i, v in enumerate(scalars, 1)}
    assert [v.find("Real").get("derivative") for v in extra[len(locals_):]] == [index[x] for x in states]
    for v in extra:
        variables.remove(v)
    structure = root.find("ModelStructure")
    derivatives = structure.find("Derivatives")
    assert [u.get("index") for u in ([] if derivatives is None else derivatives)] == \
        [index[f"der({x})"] for x in states]
    if derivatives is not None:
        structure.remove(derivatives)
    initial = structure.find("InitialUnknowns")
    added = {index[v.get("name")] for v in extra}
    for unknown in list(initial if initial is not None else []):
        if unknown.get("index") in added:
            initial.remove(unknown)
    used = {r.get("unit") for v in variables for r in v if r.get("unit")}
    units = root.find("UnitDefinitions")
    for unit in list(units if units is not None else []):
        if unit.get("name") not in used:
            units.remove(unit)
    ET.indent(root)
    return root


@pytest.mark.parametrize("name", NAMES)
def test_the_same_variables_units_and_structure_as_the_pythonfmu_fmu(native_fmu_dir, fmu_dir, name):
    ours, theirs = description(native_fmu_dir / f"{name}.fmu"), description(fmu_dir / f"{name}.fmu")
    ours = without_model_exchange(ours, name)
    ET.indent(theirs)
    for section in ("ModelVariables", "UnitDefinitions", "ModelStructure", "LogCategories"):
        a, b = ours.find(section), theirs.find(section)
        assert (a is None) == (b is None)
        if a is not None:
            assert ET.tostring(a) == ET.tostring(b), section
    assert ours.get("modelName") == theirs.get("modelName") == name
    assert ours.get("guid") != theirs.get("guid")  # another implementation of the same model


@pytest.mark.parametrize("name", NAMES)
def test_no_python_and_no_execution_tool(native_fmu_dir, name):
    path = native_fmu_dir / f"{name}.fmu"
    cosim = description(path).find("CoSimulation")
    assert cosim.get("needsExecutionTool") == "false"
    listed = [f.get("name") for f in cosim.find("SourceFiles")]
    files = zipfile.ZipFile(path).namelist()
    assert listed == native.c_files(name) and all(f"sources/{f}" in files for f in listed)
    assert not [f for f in files if f.endswith(".py") or "pythonfmu" in f or f.startswith("resources/")]
    assert f"binaries/linux64/{name}.so" in files


def test_the_shipped_sources_build_a_binary_that_gives_the_same_trace(native_fmu_dir, paper_raw, tmp_path):
    """A tool on another platform compiles sources/ as listed: here with the plain C compiler and no
    pneucosim flags but -ffp-contract=off; the rebuilt plant gives the shipped plant's trace."""
    name = "PneumaticCylinder"
    src = tmp_path / "unzipped"
    zipfile.ZipFile(native_fmu_dir / f"{name}.fmu").extractall(src)
    listed = [f.get("name") for f in description(native_fmu_dir / f"{name}.fmu").find("CoSimulation/SourceFiles")]
    rebuilt = tmp_path / f"{name}.so"
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", "-O1", "-ffp-contract=off", f"-I{src / 'sources'}",
                                            "-o", str(rebuilt), *(str(src / "sources" / f) for f in listed), "-lm"],
                   check=True, capture_output=True)
    folder = tmp_path / "rebuilt"
    shutil.copytree(native_fmu_dir, folder)
    with zipfile.ZipFile(native_fmu_dir / f"{name}.fmu") as zin, zipfile.ZipFile(folder / f"{name}.fmu", "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, rebuilt.read_bytes() if item.filename.endswith(f"linux64/{name}.so") else zin.read(item))
    paper_raw["master"]["stop_time"] = 0.8
    shipped = pneucosim.run(copy.deepcopy(paper_raw), plot=False, fmu_dir=native_fmu_dir)
    again = pneucosim.run(copy.deepcopy(paper_raw), plot=False, fmu_dir=folder)
    assert again.manifest["fmus"]["plant"]["path"].startswith(str(folder))
    assert shipped.trace.tobytes() == again.trace.tobytes()


def test_build_native_from_the_cli_and_the_cache(tmp_path, capsys, monkeypatch):
    assert main(["build", "--native", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert all(str(tmp_path / f"{n}.fmu") in printed for n in NAMES)
    before = {n: (tmp_path / f"{n}.fmu").stat().st_mtime_ns for n in NAMES}
    assert native.ensure_built("PneumaticCylinder", tmp_path).stat().st_mtime_ns == before["PneumaticCylinder"]
    monkeypatch.setattr(standalone, "mingw", lambda: None)  # the toolchain changed: a new build, no win64
    again = native.ensure_built("PneumaticCylinder", tmp_path)
    assert again.stat().st_mtime_ns != before["PneumaticCylinder"]
    assert not any("win64" in f for f in zipfile.ZipFile(again).namelist())


def test_kinds_share_a_folder_without_overwriting(tmp_path, monkeypatch):
    """auto takes what the folder holds, else the preferred kind; an explicit kind that the folder
    does not hold goes to its subfolder."""
    monkeypatch.setattr(standalone, "mingw", lambda: None)  # keep the builds short
    assert kinds.preferred() == "native"
    first = kinds.builtin("SignalSource", tmp_path)
    assert first == tmp_path / "SignalSource.fmu" and kinds.built_kind("SignalSource", tmp_path) == "native"
    python = kinds.builtin("SignalSource", tmp_path, "python")
    assert python == tmp_path / "python" / "SignalSource.fmu"
    assert kinds.built_kind("SignalSource", tmp_path) == "native"
    assert kinds.builtin("SignalSource", tmp_path, "native") == first
    assert kinds.builtin("SignalSource", tmp_path / "python") == python  # auto: what that folder holds


def test_without_a_c_compiler_auto_means_pythonfmu(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(standalone, "compiler", lambda: (_ for _ in ()).throw(pneucosim.errors.BuildError("no cc")))
    assert kinds.preferred() == "python"


def test_fmpy_simulates_each_native_fmu_alone_like_the_pythonfmu_one(native_fmu_dir, fmu_dir):
    """fmpy's own master (simulate_fmu), with start values and its own output sampling."""
    import numpy as np
    from fmpy import simulate_fmu
    runs = {}
    for folder in (native_fmu_dir, fmu_dir):
        plant = simulate_fmu(str(folder / "PneumaticCylinder.fmu"), stop_time=0.5, output_interval=1e-3,
                             start_values={"y0": 0.5, "u": 300.0, "dead_time": 2.5e-3})
        source = simulate_fmu(str(folder / "SignalSource.fmu"), stop_time=1.0, output_interval=1e-2,
                              start_values={"kind": 3, "period": 0.3, "width": 0.1})
        runs[folder] = (plant, source)
    (plant, source), (py_plant, py_source) = runs[native_fmu_dir], runs[fmu_dir]
    assert len(plant) == 501 and plant["y"][0] == 0.5 and plant["y"][-1] != 0.5
    for name in ("y", "v", "M", "F", "d"):
        assert np.array_equal(plant[name], py_plant[name]), name
    assert np.array_equal(source["y"], py_source["y"]) and set(source["y"]) == {0.0, 1.0}


def test_the_ssp_export_carries_the_native_fmus_and_runs_in_fmpy(native_fmu_dir, paper_raw, tmp_path):
    import numpy as np
    from fmpy.ssp.simulation import simulate_ssp

    from pneucosim.config import scenario
    from pneucosim.export import ssp
    paper_raw["master"].update(algorithm="jacobi", stop_time=1.0)
    paper_raw["master"].pop("order")
    path = ssp.export(scenario.parse(copy.deepcopy(paper_raw)), tmp_path / "s.ssp", native_fmu_dir)
    with zipfile.ZipFile(path) as z:
        inner = [n for n in z.namelist() if n.endswith(".fmu")]
        assert len(inner) == 3
        for n in inner:
            z.extract(n, tmp_path)
            assert description(tmp_path / n).get("generationTool") == native.GENERATION_TOOL, n
    result = simulate_ssp(str(path), **ssp.fmpy_options(path))
    ours = pneucosim.run(copy.deepcopy(paper_raw), plot=False, fmu_dir=native_fmu_dir).trace
    assert np.max(np.abs(result["plant.y"] - ours["plant.y"][1:])) <= 1e-9
    assert np.max(np.abs(ours["plant.y"])) > 0.1


def test_an_output_undefined_where_it_is_read_is_nan_in_both_kinds(native_fmu_dir, fmu_dir):
    """F = (...)*exp(-|v|/stribeck_velocity): with stribeck_velocity = 0 Python raises when it is read;
    both kinds answer nan with status OK (pythonfmu turned the exception into fmi2Fatal)."""
    import math

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    for folder in (native_fmu_dir, fmu_dir):
        path = str(folder / "PneumaticCylinder.fmu")
        md = read_model_description(path)
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="PneumaticCylinder",
                        instanceName="p")
        fmu.instantiate()
        fmu.setReal([vrs["stribeck_velocity"], vrs["v0"]], [0.0, 1.0])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        F, M = fmu.getReal([vrs["F"], vrs["M"]])
        assert math.isnan(F) and M == 30.0, folder
        fmu.terminate()
        fmu.freeInstance()


def start_value(text):
    """A start attribute as a number: a Boolean's is written true or false (the rig's v_from_y)."""
    return {"true": 1.0, "false": 0.0}[text] if text in ("true", "false") else float(text)


@pytest.mark.parametrize("name", NAMES)
def test_the_same_variables_as_the_fmi2_fmu(native3_fmu_dir, native_fmu_dir, name):
    """Every FMI 2.0 variable, read by fmpy from the FMI 2.0 FMU, is in the FMI 3.0 FMU with the same
    value reference, causality, variability, unit, start, minimum and description; FMI 3.0 adds only
    the independent variable time and, for a model with Model Exchange, its event indicators' variables
    between the FMI 2.0 ones (the der(x) last) and time (exchange.INDICATORS: FMI 3.0's <EventIndicator>
    names a variable)."""
    two = read_model_description(str(native_fmu_dir / f"{name}.fmu"))
    three = read_model_description(str(native3_fmu_dir / f"{name}.fmu"))
    by_name = {v.name: v for v in three.modelVariables}
    indicators = [z for z, _text in exchange.INDICATORS.get(name, ())]
    variables = two.modelVariables
    assert [v.name for v in three.modelVariables] == [v.name for v in variables] + indicators + ["time"]
    for a in variables:
        b = by_name[a.name]
        assert (b.valueReference, b.type, b.causality, b.variability, b.description, b.unit, b.min) == \
               (a.valueReference, FMI3_TYPE[a.type], a.causality, a.variability, a.description, a.unit, a.min)
        assert (a.start is None) == (b.start is None)
        if a.start is not None:
            assert start_value(a.start) == start_value(b.start)
    time = by_name["time"]
    assert (time.causality, time.variability, time.start) == ("independent", "continuous", None)
    assert time.valueReference == len(variables) + len(indicators)
    assert [by_name[z].valueReference for z in indicators] == list(range(len(variables), len(variables) + len(indicators)))
    assert two.modelName == three.modelName and two.description == three.description
    assert {u.name for u in two.unitDefinitions} <= {u.name for u in three.unitDefinitions}


@pytest.mark.parametrize("name", NAMES)
def test_model_structure_lists_every_output_without_feedthrough(native3_fmu_dir, name):
    md = read_model_description(str(native3_fmu_dir / f"{name}.fmu"))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs and [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)  # outputs change only in fmi3DoStep
    locals_ = [v for v in md.modelVariables if v.name in {x for x, _unit, _text in exchange.LOCALS.get(name, ())}]
    # ME: the added state locals and der(x) too
    assert [u.variable for u in md.initialUnknowns] == outputs + locals_ + [d.variable for d in md.derivatives]


@pytest.mark.parametrize("name", NAMES)
def test_capabilities_say_what_the_wrapper_does(native3_fmu_dir, name):
    root = ET.fromstring(zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").read("modelDescription.xml"))
    cosim = root.find("CoSimulation")
    assert root[0].tag == ("ModelExchange" if name in exchange.MODELS else "CoSimulation")
    assert cosim.get("modelIdentifier") == name
    assert {k: cosim.get(k) for k in ("needsExecutionTool", "hasEventMode", "providesIntermediateUpdate")} == \
        dict.fromkeys(("needsExecutionTool", "hasEventMode", "providesIntermediateUpdate"), "false")
    assert cosim.get("canGetAndSetFMUState") == cosim.get("canSerializeFMUState") == "true"  # fmu_state.c
    me = root.find("ModelExchange")
    if me is not None:  # fmu_state.c refuses FMU states of an ME instance
        assert me.get("modelIdentifier") == name and me.get("needsExecutionTool") == "false"
        assert me.get("canGetAndSetFMUState") == me.get("canSerializeFMUState") == "false"


@pytest.mark.parametrize("name", NAMES)
def test_build_description_lists_the_sources_that_rebuild_the_binary(native3_fmu_dir, tmp_path, name):
    """A tool compiles the SourceFileSet of sources/buildDescription.xml with its compilerOptions:
    the result exports the same FMI 3.0 functions as the shipped binary."""
    zipfile.ZipFile(native3_fmu_dir / f"{name}.fmu").extractall(tmp_path)
    build = ET.parse(tmp_path / "sources" / "buildDescription.xml").getroot()
    config = build.find("BuildConfiguration")
    assert build.get("fmiVersion") == "3.0" and config.get("modelIdentifier") == name
    files = config.find("SourceFileSet")
    listed = [f.get("name") for f in files.findall("SourceFile")]
    assert listed[0] == "fmi3_wrapper.c" and all((tmp_path / "sources" / f).is_file() for f in listed)
    rebuilt = tmp_path / f"{name}.so"
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", "-O1", *files.get("compilerOptions").split(),
                                            f"-I{tmp_path / 'sources'}", "-o", str(rebuilt),
                                            *(str(tmp_path / "sources" / f) for f in listed), "-lm"],
                   check=True, capture_output=True)
    shipped = tmp_path / "binaries" / "x86_64-linux" / f"{name}.so"
    names = [subprocess.run(["nm", "-D", "--defined-only", str(b)], capture_output=True, text=True,
                            check=True).stdout.split()[2::3] for b in (shipped, rebuilt)]
    assert sorted(n for n in names[0] if n.startswith("fmi3")) == sorted(n for n in names[1] if n.startswith("fmi3"))


def test_build_fmi3_from_the_cli_and_the_api(tmp_path, capsys):
    assert main(["build", "--native", "--fmi", "3", "--out", str(tmp_path), "--quiet"]) == 0
    assert all(read_model_description(str(tmp_path / f"{n}.fmu")).fmiVersion == "3.0" for n in NAMES)
    assert pneucosim.build(tmp_path, native=True, fmi=3) == [tmp_path / f"{n}.fmu" for n in NAMES]
    assert main(["build", "--pythonfmu", "--fmi", "3", "--out", str(tmp_path / "py")]) == 1
    assert "only the native FMUs are built as FMI 3.0" in capsys.readouterr().err
