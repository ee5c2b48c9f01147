"""PyFMI, an FMI importer written elsewhere (Modelon's, over FMI Library), runs the paper loop of both
FMU kinds like pneucosim's own master.

    python bench/pyfmi_host.py [--stop 1] [--h 1e-3]

Needs a Python in which pneucosim is installed and `import pyfmi` works. PyFMI is no dependency of
pneucosim and has no current release on PyPI: it was built by hand from its sources (PyFMI 2.21.0 over
FMI Library 3.0.4, docs/tools/pyfmi.md). Without it the script stops with one line.

Builds the native FMI 2.0 FMUs and the pythonfmu FMUs into a temporary folder and prints each FMU's
needsExecutionTool. For each kind, exports scenarios/quickstart.yaml (--h, --stop; every step
recorded) as an SSP and takes the system from it: the controller, the plant and the SignalSource that
gives r = sin(pi*t/2), the connections, and each component's parameter values. In a child process
per kind and algorithm, PyFMI loads each FMU with pyfmi.load_fmu, sets the parameters and runs:

    jacobi        pyfmi.Master(models, connections).simulate(0, stop) with step_size = h, fixed step:
                  the only coupling PyFMI's Master has (its `execution: parallel` evaluates the same
                  Jacobi algorithm on threads)
    gauss-seidel  not in PyFMI's Master: this script's own loop over PyFMI's FMUModelCS2 objects (each
                  model in the order [controller, plant, source] gets its inputs from the latest
                  outputs, then do_step(t_k, h))

then calls terminate() and free_instance() on each model and drops it. PyFMI's deallocator calls
fmi2Terminate once more, with the NULL instance that FMI Library leaves after freeing: the call that
once crashed the pythonfmu FMUs. The child must exit 0 after that.

Prints one row per kind and algorithm: max |delta y| and max |delta u| over every step against
pneucosim's run of the same scenario with the same algorithm (pneucosim.run on the same FMU folder,
its trace.csv), the same against pneucosim's other coupling (which the comparison must tell apart),
and whether terminate + free_instance passed.
"""
import argparse
import contextlib
import gc
import json
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "quickstart.yaml"
KINDS = {"native": "native", "pythonfmu": "python"}  # label: master.fmu_kind (native: FMI 2.0 in C)
ALGORITHMS = ("jacobi", "gauss-seidel")
WATCHED = (("plant", "y"), ("controller", "u"))
SSD = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
       "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
       "pc": "urn:pneucosim:ssp:1"}


def require_pyfmi():
    """The pyfmi module, or exit with one line saying why it cannot be imported."""
    try:
        import pyfmi
    except Exception as exc:  # ImportError, or a missing FMI Library behind it
        sys.exit(f"pyfmi_host.py: pyfmi is not importable ({type(exc).__name__}: {exc}); "
                 f"run this in a Python where PyFMI is installed (docs/tools/pyfmi.md)")
    return pyfmi


def build(kind: str, out: Path) -> dict:
    """Build the FMUs of master.fmu_kind `kind` into out; {model name: needsExecutionTool as written}."""
    import pneucosim
    paths = pneucosim.build(out, force=True, native=kind == "native")
    flags = {}
    for path in paths:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        flags[Path(path).stem] = root.find("CoSimulation").get("needsExecutionTool")
    return flags


def settings(kind: str, algorithm: str, h: float, stop: float) -> dict:
    """The scenario's --set values: the coupling, h, stop, every step recorded, the FMU kind."""
    return {"master.algorithm": algorithm, "master.step": h, "master.stop_time": stop, "metrics": None,
            "output.interval": h, "master.fmu_kind": kind}


def system(archive: Path, fmu_dir: Path) -> dict:
    """From the SSP: {fmus: {component: FMU file in fmu_dir}, parameters: {component: {name: value}},
    connections: [[from, output, to, input]], order, start, stop}."""
    with zipfile.ZipFile(archive) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        fmus, parameters = {}, {}
        for c in root.iter(f"{{{SSD['ssd']}}}Component"):
            name = c.get("name")
            fmus[name] = str(fmu_dir / Path(c.get("source")).name)
            parameters[name] = {}
            for binding in c.iter(f"{{{SSD['ssd']}}}ParameterBinding"):
                values = ET.fromstring(z.read(binding.get("source")))
                for p in values.iter(f"{{{SSD['ssv']}}}Parameter"):
                    typed = p[0]
                    kind = typed.tag.rpartition("}")[2]
                    raw = typed.get("value")
                    parameters[name][p.get("name")] = (float(raw) if kind == "Real" else int(raw) if kind == "Integer"
                                                       else raw == "true")
    connections = [[c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector")]
                   for c in root.iter(f"{{{SSD['ssd']}}}Connection")]
    master = root.find(".//pc:Master", SSD)
    order = master.get("order").split()
    experiment = root.find("ssd:DefaultExperiment", SSD)
    return {"fmus": fmus, "parameters": parameters, "connections": connections,
            "order": order + [name for name in fmus if name not in order],
            "start": float(experiment.get("startTime")), "stop": float(experiment.get("stopTime"))}


def pneucosim_trace(kind: str, algorithm: str, h: float, stop: float, fmu_dir: Path, out: Path):
    """pneucosim's run of the scenario on the FMUs of fmu_dir: {"time" and the watched "instance.variable": list}."""
    import pneucosim
    from pneucosim.cosim.recorder import read_trace
    pneucosim.run(SCENARIO, set=settings(kind, algorithm, h, stop), out=out, plot=False, fmu_dir=fmu_dir)
    names, rows = read_trace(out / "trace.csv")
    wanted = ["time"] + [f"{i}.{v}" for i, v in WATCHED]
    return {name: [float(x) for x in rows[:, names.index(name)]] for name in wanted}


def run_pyfmi(spec: dict, work: Path) -> dict:
    """PyFMI's run of spec (system() plus algorithm and h) in a child process: its recorded columns, exit
    code, stderr's tail and whether terminate + free_instance and the deallocation passed."""
    work.mkdir(parents=True, exist_ok=True)
    (work / "spec.json").write_text(json.dumps(spec))
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(work / "spec.json")],
                          cwd=work, capture_output=True, text=True, timeout=600)
    result = work / "result.json"
    out = json.loads(result.read_text()) if result.exists() else {}
    out.update(returncode=done.returncode, stderr=done.stderr[-2000:])
    out["freed"] = bool(out.get("freed")) and done.returncode == 0
    return out


def child(spec_path: Path):
    """Run one spec in PyFMI; writes result.json beside the spec (PyFMI's own prints go to stderr)."""
    pyfmi = require_pyfmi()
    spec = json.loads(spec_path.read_text())
    with contextlib.redirect_stdout(sys.stderr):
        models = {name: pyfmi.load_fmu(path, log_level=2) for name, path in spec["fmus"].items()}
        for name, values in spec["parameters"].items():
            for variable, value in values.items():
                models[name].set(variable, value)
        if spec["algorithm"] == "jacobi":
            columns = master_run(pyfmi, models, spec)
        else:
            columns = gauss_seidel_run(models, spec)
        for model in models.values():
            model.terminate()
            model.free_instance()
        del model, models
        gc.collect()  # every FMUModelCS2 deallocated here: fmi2Terminate(NULL), then the FMU unloaded
    (spec_path.parent / "result.json").write_text(json.dumps({**columns, "freed": True}))


def master_run(pyfmi, models: dict, spec: dict) -> dict:
    """pyfmi.Master, fixed-step Jacobi, results in memory."""
    connections = [(models[a], out, models[b], inp) for a, out, b, inp in spec["connections"]]
    master = pyfmi.Master(list(models.values()), connections)
    options = master.simulate_options()
    options.update(step_size=spec["h"], result_handling="memory")
    res = master.simulate(spec["start"], spec["stop"], options=options)
    columns = {"time": [float(t) for t in res[models["plant"]]["time"]]}
    for instance, variable in WATCHED:
        columns[f"{instance}.{variable}"] = [float(x) for x in res[models[instance]][variable]]
    return columns


def gauss_seidel_run(models: dict, spec: dict) -> dict:
    """Each step k: every model in spec's order sets its inputs from the latest outputs, then do_step(t_k, h)."""
    h, start = spec["h"], spec["start"]
    n = round((spec["stop"] - start) / h)
    vr = {(name, v): m.get_variable_valueref(v) for name, m in models.items()
          for v in m.get_model_variables()}
    feeds = {name: [(a, vr[a, out], vr[b, inp]) for a, out, b, inp in spec["connections"] if b == name]
             for name in models}
    for m in models.values():
        m.initialize(start_time=start, stop_time=spec["stop"], stop_time_defined=True)

    def record(t):
        columns["time"].append(t)
        for instance, variable in WATCHED:
            columns[f"{instance}.{variable}"].append(float(models[instance].get_real([vr[instance, variable]])[0]))

    columns = {"time": [], **{f"{i}.{v}": [] for i, v in WATCHED}}
    record(start)
    for k in range(n):
        t = start + k * h
        for name in spec["order"]:
            m = models[name]
            for source, out_ref, in_ref in feeds[name]:
                m.set_real([in_ref], models[source].get_real([out_ref]))
            status = m.do_step(t, h, True)
            if status != 0:
                raise RuntimeError(f"{name}: do_step({t}, {h}) returned status {status}")
        record(start + (k + 1) * h)
    return columns


def compare(kind: str, fmu_dir: Path, work: Path, h: float, stop: float) -> list[dict]:
    """One row per algorithm: PyFMI against pneucosim on the FMUs of fmu_dir (kind: master.fmu_kind)."""
    import pneucosim
    archive = pneucosim.export_ssp(SCENARIO, work / f"{kind}.ssp", set=settings(kind, "jacobi", h, stop),
                                   fmu_dir=fmu_dir)
    base = system(archive, fmu_dir)
    ours = {a: pneucosim_trace(kind, a, h, stop, fmu_dir, work / f"pneucosim-{kind}-{a}") for a in ALGORITHMS}
    rows = []
    for algorithm in ALGORITHMS:
        theirs = run_pyfmi({**base, "algorithm": algorithm, "h": h}, work / f"pyfmi-{kind}-{algorithm}")
        row = {"kind": kind, "algorithm": algorithm, "freed": theirs["freed"], "returncode": theirs["returncode"],
               "stderr": theirs["stderr"], "rows": len(theirs.get("time", []))}
        if "time" in theirs:
            other = ours[ALGORITHMS[1 - ALGORITHMS.index(algorithm)]]
            same = ours[algorithm]
            if len(theirs["time"]) != len(same["time"]):
                raise SystemExit(f"{kind} {algorithm}: PyFMI recorded {len(theirs['time'])} rows, pneucosim "
                                 f"{len(same['time'])}")
            row["dt"] = max(abs(a - b) for a, b in zip(theirs["time"], same["time"]))
            for key in [f"{i}.{v}" for i, v in WATCHED]:
                row[key] = max(abs(a - b) for a, b in zip(theirs[key], same[key]))
                row[f"{key} other"] = max(abs(a - b) for a, b in zip(theirs[key], other[key]))
                row[f"{key} size"] = max(abs(a) for a in same[key])
        rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=1.0)
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child)
    pyfmi = require_pyfmi()
    print(f"PyFMI {pyfmi.__version__} ({Path(pyfmi.__file__).parent}); quickstart loop, {args.stop:g} s at "
          f"h = {args.h:g} ({round(args.stop / args.h)} steps), r = sin(pi*t/2), delta = 25")
    rows = []
    with tempfile.TemporaryDirectory(prefix="pyfmi-host-") as tmp:
        for label, kind in KINDS.items():
            fmu_dir = Path(tmp) / label
            flags = build(kind, fmu_dir)
            print(f"{label} FMUs: " + ", ".join(f"{m} needsExecutionTool={f}" for m, f in flags.items()))
            rows += [{**r, "kind": label} for r in compare(kind, fmu_dir, Path(tmp) / f"work-{label}", args.h, args.stop)]
    print()
    print("| kind | algorithm | max abs dy | max abs du | vs pneucosim's other coupling: dy, du | terminate+free |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        if "plant.y" not in r:
            print(f"| {r['kind']} | {r['algorithm']} | – | – | – | failed (exit {r['returncode']}) |")
            print(r["stderr"], file=sys.stderr)
            continue
        print(f"| {r['kind']} | {r['algorithm']} | {r['plant.y']:.1e} | {r['controller.u']:.1e} | "
              f"{r['plant.y other']:.1e}, {r['controller.u other']:.1e} | "
              f"{'ok' if r['freed'] else 'FAILED (exit %d)' % r['returncode']} |")
    return 0 if all(r["freed"] and "plant.y" in r for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
