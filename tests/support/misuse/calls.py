"""The drawn calls of a misuse sequence (fmi2.py): variable access, steps, status queries,
missing capabilities and calls with a NULL component, each checked against oracle.py."""
from __future__ import annotations

import ctypes
import math
from collections import namedtuple
from ctypes import byref, c_char, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

from . import oracle as fmi

# Values to draw. A variable that sets what a step costs gets only values that keep a legal step fast
# (h / max_step <= 100) or that the model must refuse; huge legal steps only for models without one.
STEPS, HUGE_STEPS = (1e-4, 1e-3, 0.01), (1.0, 1e6, 1e300)
BAD_STEPS = (0.0, -0.0, -1e-3, math.inf, -math.inf, math.nan)
COST_VALUES = {"max_step": (1e-4, 1e-3, 0.0, -1.0, 1e300)}
NON_FINITE = (math.nan, math.inf, -math.inf)
# Failures of legal calls that are the models' own (not the binaries'), each allowed by name until its
# model is fixed; counted in the statistics (variables None: any call). None is left: the plant's F,
# which pythonfmu reported as fmi2Fatal for stribeck_velocity = 0, is nan there now
# (pneumatic_cylinder._or_nan), and its exit from initialisation no longer fails with round(inf) for a
# huge y0 and a tiny quantum (cylinder.quantize keeps x then).
KnownFailure = namedtuple("KnownFailure", "model function status variables texts")
KNOWN_MODEL_FAILURES = []
REALS = (0.0, -0.0, 1.0, -1.0, 0.5, 25.0, 1e-300, 5e-324, 1e300, -1e300, 1.7976931348623157e308)
INTEGERS = (0, 1, 2, 3, 4, 5, -1, 16, 17, 2**31 - 1, -2**31)
BOOLEANS, BAD_BOOLEANS = (0, 1), (2, -1, 255)
UNKNOWN_VRS = (2**31, 2**32 - 1)
CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p, None: c_int}
KINDS = ("Real", "Integer", "Boolean", "String")


def array(ctype, values):
    """A ctypes array of the values (NULL for None)."""
    return None if values is None else (ctype * max(1, len(values)))(*values)


class DrawnCalls:
    """Mixin of Sequence: self.rng, self.h (the Host), self.call, self.problem, self.failed."""

    def value(self, var, legal):
        rng = self.rng
        if var.type == "Real":
            if not legal and rng.random() < 0.25:
                return rng.choice(NON_FINITE)
            if var.name in COST_VALUES:
                return rng.choice(COST_VALUES[var.name])
            return rng.choice(REALS) if rng.random() < 0.7 else rng.gauss(0.0, 100.0)
        if var.type == "Boolean":
            return rng.choice(BAD_BOOLEANS if not legal and rng.random() < 0.3 else BOOLEANS)
        if var.type == "String":
            return None if not legal and rng.random() < 0.3 else b"text"
        return rng.choice(INTEGERS)

    def pick(self, pool):
        return self.rng.sample(pool, self.rng.randint(1, min(3, len(pool)))) if pool else []

    def access(self, inst, op, kind, legal):
        """fmi2Get<kind>/fmi2Set<kind> with value references and values drawn for legal or anything."""
        function, setting, table = f"fmi2{op.capitalize()}{kind}", op == "set", self.h.table
        of_kind = [v for v in table.values() if v.type == kind]
        shape = "valid" if legal else self.rng.choice(
            ["valid", "valid", "valid", "other-type", "unknown", "null-vr", "null-values", "empty"])
        pool = [v for v in of_kind if v.settable(inst.state)] if setting and legal else of_kind
        chosen = self.pick(pool)
        vrs = [v.vr for v in chosen]
        if shape == "other-type":
            vrs += [v.vr for v in self.pick([v for v in table.values() if v.type != kind])]
        elif shape == "unknown":
            vrs.insert(self.rng.randint(0, len(vrs)), self.rng.choice((len(table), *UNKNOWN_VRS)))
        if setting:
            values = [self.value(table[vr], legal) if vr in table and table[vr].type == kind
                      else self.value(fmi.Variable(vr, "?", kind, "", "", None, None), legal) for vr in vrs]
        else:
            values = [None] * len(vrs)
        if shape == "null-vr":
            vrs, values = None, values or [self.value(fmi.Variable(0, "?", kind, "", "", None, None), legal)]
        elif shape in ("null-values", "empty"):
            values = None
            vrs = [] if shape == "empty" else vrs
        n = len(vrs) if vrs is not None else len(values)
        if values is None:
            buffer = None
        else:
            buffer = array(CTYPES[kind], values) if setting else (CTYPES[kind] * max(1, n))()
        problem = fmi.access_problem(inst, table, kind, function, vrs, values)
        status = self.call(function, inst.component, None if vrs is None or shape == "empty" else array(c_uint, vrs),
                           n, buffer, why=problem)
        if problem:
            return self.problem(fmi.refused(inst, function, status, self.h.messages))
        if status not in (fmi.OK, fmi.WARNING):
            return self.failed(inst, function, status, vrs)
        self.stats["legal " + function] += 1
        for i, vr in enumerate(vrs):
            if setting:
                inst.values[vr] = values[i]
            elif inst.state != fmi.ERROR_STATE and vr in inst.values and kind != "String" \
                    and buffer[i] != inst.values[vr]:
                self.problem(f"{function}: {table[vr].name} = {buffer[i]!r}, but {inst.values[vr]!r} was set")

    def step(self, inst, legal):
        rng = self.rng
        h = rng.choice(STEPS)
        if not legal and rng.random() < 0.5:
            h = rng.choice(BAD_STEPS + (HUGE_STEPS if self.huge_ok else ()))
        elif self.huge_ok and rng.random() < 0.03:
            h = rng.choice(HUGE_STEPS)
        t, r = inst.end, rng.random()
        if r < 0.1:
            t = inst.end + 1e-12 * h  # within rounding: still where the last step ended
        elif not legal and r < 0.5:
            t = rng.choice((inst.end + 0.5 * h, inst.end - h, inst.end + 10.0, inst.start - 1.0) + NON_FINITE)
        problem = fmi.step_problem(inst, t, h)
        status = self.call("fmi2DoStep", inst.component, t, h, rng.randint(0, 1), why=problem)
        if problem:
            return self.problem(fmi.refused(inst, "fmi2DoStep", status, self.h.messages))
        self.stats["legal fmi2DoStep"] += 1
        self.stats[f"step status {status}"] += 1
        self.problem(fmi.step_result(inst, t, h, status, self.h.messages))
        if status > fmi.DISCARD:
            inst.state = fmi.FATAL_STATE if status == fmi.FATAL else fmi.ERROR_STATE

    def status(self, inst, legal):
        function = self.rng.choice(list(fmi.STATUS_KINDS))
        kind = self.rng.choice((0, 1, 2, 3, 2, 3) if legal or self.rng.random() < 0.7 else (4, -1, 99))
        null = not legal and self.rng.random() < 0.15
        value = CTYPES[fmi.STATUS_KINDS[function]]()
        problem = f"not allowed in {inst.state}" if inst.state not in fmi.ALLOWED["status"] else \
            "NULL value" if null else None
        status = self.call(function, inst.component, kind, None if null else byref(value), why=problem)
        if problem:
            return self.problem(fmi.refused(inst, function, status, self.h.messages))
        self.problem(fmi.status_result(inst, function, kind, status, value.value))

    def unsupported_args(self, function):
        rng, state, size = self.rng, c_void_p(), c_size_t(16)
        buffer, vrs = (c_char * 16)(), (c_uint * 2)(0, 1)
        maybe = lambda x: None if rng.random() < 0.3 else x
        return {"fmi2GetFMUstate": [maybe(byref(state))], "fmi2SetFMUstate": [maybe(ctypes.addressof(buffer))],
                "fmi2FreeFMUstate": [maybe(byref(state))], "fmi2SerializedFMUstateSize": [None, maybe(byref(size))],
                "fmi2SerializeFMUstate": [None, maybe(buffer), 16], "fmi2DeSerializeFMUstate": [maybe(buffer), 16,
                                                                                               maybe(byref(state))],
                "fmi2GetDirectionalDerivative": [vrs, 2, vrs, 2, (c_double * 2)(), maybe((c_double * 2)())],
                "fmi2SetRealInputDerivatives": [vrs, 2, (c_int * 2)(1, 1), maybe((c_double * 2)())],
                "fmi2GetRealOutputDerivatives": [maybe(vrs), 2, (c_int * 2)(1, 1), (c_double * 2)()],
                "fmi2CancelStep": []}[function]

    def unsupported(self, inst, legal):
        function = self.rng.choice(list(fmi.UNSUPPORTED))
        if getattr(self.h.md.coSimulation, fmi.UNSUPPORTED[function]):
            return  # the FMU has this capability: not modelled here
        status = self.call(function, inst.component, *self.unsupported_args(function), why="no such capability")
        self.problem(fmi.refused(inst, function, status, self.h.messages, keep_state=True))

    def null_component(self):
        """Any function but fmi2Instantiate with a NULL fmi2Component: fmi2Error, and no crash."""
        skip = ("fmi2Instantiate", "fmi2GetTypesPlatform", "fmi2GetVersion")
        function = self.rng.choice([f for f in self.h.f if f not in skip])
        kind = next((k for k in KINDS if function.endswith(k)), None)
        if kind and function[4:7] in ("Get", "Set"):
            args = [array(c_uint, [0]), 1, array(CTYPES[kind], [CTYPES[kind]().value if kind != "String" else b""])]
        else:
            args = {"fmi2SetDebugLogging": [1, 0, None], "fmi2DoStep": [0.0, 1e-3, 1],
                    "fmi2SetupExperiment": [0, 0.0, 0.0, 0, 1.0]}.get(function)
            if args is None and function in fmi.STATUS_KINDS:
                args = [fmi.LAST_SUCCESSFUL_TIME, byref(CTYPES[fmi.STATUS_KINDS[function]]())]
            elif args is None:
                args = self.unsupported_args(function) if function in fmi.UNSUPPORTED else []
        status = self.call(function, None, *args, why="NULL component")
        if function != "fmi2FreeInstance" and status != fmi.ERROR:
            self.problem(f"{function}(NULL component): status {status}, not fmi2Error")

    def platform(self, inst, legal):
        platform, version = self.call("fmi2GetTypesPlatform"), self.call("fmi2GetVersion")
        if (platform, version) != (b"default", b"2.0"):
            self.problem(f"fmi2GetTypesPlatform/fmi2GetVersion: {platform!r}, {version!r}")
