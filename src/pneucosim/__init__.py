"""pneucosim: FMI co-simulation of sampled-data sliding mode control of a pneumatic servo.

The public API (api/), one function per job; every `pneucosim` command is a thin layer over one of them:

    run(scenario, *, set=None, out=None, ...)          one co-simulation -> RunResult (trace, metrics)
    validate(scenario, *, set=None)                    check against the FMUs -> Plan
    sweep(sweep_file, *, out=None, workers=None, ...)  a grid of runs -> SweepResult (rows)
    boundary(scenario, steps, *, algorithms=...)       the δ_min(h) study -> BoundaryResult (rows)
    design(scenario, steps, *, dead_times=None, ...)   recommended δ and predicted error per (h, τ) -> rows
    laws(scenario, steps, *, dead_times="0,0.5h")      the control laws against h -> LawsResult (rows, orders)
    valves(scenarios, steps, *, algorithms=...)        the rig's δ_min(h) per valve class -> rows
    reference(scenario), convergence(scenario, steps), export_ssp(scenario, out), build(out)
    schema('scenario' | 'sweep')                       the JSON Schema of a file format -> dict

The names are loaded on first use (PEP 562), so `import pneucosim.analysis.theory.theory` or
`import pneucosim.cosim.metrics` loads neither fmpy nor scipy's integrators.
"""
__version__ = "0.1.0"

API = ("run", "validate", "sweep", "boundary", "design", "laws", "valves", "reference", "convergence", "export_ssp",
       "build", "load", "schema")
__all__ = [*API, "__version__"]


def __getattr__(name):
    if name in API:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module 'pneucosim' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
