"""Random FMI 2.0 call sequences through ctypes into one FMU binary, checked against oracle.py.

A sequence is made from its seed: random.Random(seed) draws each call from the state the oracle
predicts, most of the time the next step of a normal run with valid arguments, else any of the 34
functions with any arguments (unknown and mistyped value references, NULL arrays, NaN and inf,
absurd steps, calls out of order, a NULL component). Run inside a child process (run.py):
this module is its main program, `python -m support.misuse.fmi2 '<json>'` in tests/, and prints `start <seed>`, one
`call ...` line before every call (so a crash names its call) and `end <seed> <json>` per sequence.

The sequence never passes a freed component (undefined in FMI: the host's bug) and never more
array elements than it allocated; it frees what it made.
"""
from __future__ import annotations

import ctypes
import json
import math
import random
import sys
from collections import Counter
from ctypes import CFUNCTYPE, byref, c_char_p, c_double, c_int, c_size_t, c_void_p
from pathlib import Path

from fmpy import read_model_description

from . import oracle as fmi
from .calls import COST_VALUES, KNOWN_MODEL_FAILURES, NON_FINITE, DrawnCalls, array
from .states import StateCalls

P = c_void_p
GETSET = {f"fmi2{op}{kind}": (c_int, [P, P, c_size_t, P]) for op in ("Get", "Set")
          for kind in ("Real", "Integer", "Boolean", "String")}
SIGNATURES = {
    "fmi2GetTypesPlatform": (c_char_p, []), "fmi2GetVersion": (c_char_p, []),
    "fmi2SetDebugLogging": (c_int, [P, c_int, c_size_t, P]),
    "fmi2Instantiate": (P, [c_char_p, c_int, c_char_p, c_char_p, P, c_int, c_int]),
    "fmi2FreeInstance": (None, [P]),
    "fmi2SetupExperiment": (c_int, [P, c_int, c_double, c_double, c_int, c_double]),
    **{f: (c_int, [P]) for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                                 "fmi2Reset", "fmi2CancelStep")},
    **GETSET,
    "fmi2GetFMUstate": (c_int, [P, P]), "fmi2SetFMUstate": (c_int, [P, P]), "fmi2FreeFMUstate": (c_int, [P, P]),
    "fmi2SerializedFMUstateSize": (c_int, [P, P, P]), "fmi2SerializeFMUstate": (c_int, [P, P, P, c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [P, P, c_size_t, P]),
    "fmi2GetDirectionalDerivative": (c_int, [P, P, c_size_t, P, c_size_t, P, P]),
    "fmi2SetRealInputDerivatives": (c_int, [P, P, c_size_t, P, P]),
    "fmi2GetRealOutputDerivatives": (c_int, [P, P, c_size_t, P, P]),
    "fmi2DoStep": (c_int, [P, c_double, c_double, c_int]),
    **{f: (c_int, [P, c_int, P]) for f in fmi.STATUS_KINDS},
}
Logger = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
Alloc, Free = CFUNCTYPE(c_void_p, c_size_t, c_size_t), CFUNCTYPE(None, c_void_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", Logger), ("allocateMemory", Alloc), ("freeMemory", Free),
                ("stepFinished", CFUNCTYPE(None, c_void_p, c_int)), ("componentEnvironment", c_void_p)]


STARTS = (0.0, 0.0, 1.0, -2.5, 1e6)
INSTANTIATE = {"normal": 70, "type": 3, "guid-null": 3, "guid-wrong": 3, "name-null": 3, "name-empty": 2,
               "callbacks-null": 3, "logger-null": 3, "resources-null": 2, "resources-missing": 2,
               "resources-http": 1, "resources-empty": 2}
MUST_FAIL = {"type", "guid-null", "guid-wrong"}


class Host:
    """The binary loaded with ctypes, a logger that records, and the resources the FMU needs."""

    def __init__(self, binary: str, folder: str, empty: str, wine: dict | None = None):
        self.messages = []
        self.remote = bool(wine)  # no FMU state calls there: the wine bridge passes no pointer to a pointer
        self.md = read_model_description(folder)
        self.table = fmi.variables(self.md)
        if wine:  # the win64 loader under wine (wine.py): the same functions, another process
            from .wine import Remote, windows_uri
            self.f = Remote(wine, self.messages).functions(SIGNATURES)
            self.resources, self.empty = windows_uri(Path(folder) / "resources"), windows_uri(empty)
        else:
            self.f = {}
            dll = ctypes.CDLL(binary)
            for name, (restype, argtypes) in SIGNATURES.items():
                fn = getattr(dll, name)
                fn.restype, fn.argtypes = restype, argtypes
                self.f[name] = fn
            self.resources = (Path(folder) / "resources").absolute().as_uri().encode()
            self.empty = Path(empty).absolute().as_uri().encode()  # a folder without resources
        self.logger = Logger(lambda env, name, status, category, message:
                             self.messages.append((status, (message or b"").decode("utf-8", "replace"))))
        libc = ctypes.CDLL(None)
        self.calloc, self.free = ctypes.cast(libc.calloc, Alloc), ctypes.cast(libc.free, Free)
        self.categories = [c.name.encode() for c in getattr(self.md, "logCategories", [])]

    def callbacks(self, logger: bool) -> Callbacks:
        cb = Callbacks(allocateMemory=self.calloc, freeMemory=self.free)
        if logger:
            cb.logger = self.logger
        return cb


def describe(arg) -> str:
    """An argument as the trace shows it: NULL, [array items], &, numbers."""
    if arg is None:
        return "NULL"
    if isinstance(arg, ctypes.Array):
        return "[" + ",".join(repr(x) for x in arg[:4]) + (",...]" if len(arg) > 4 else "]")
    if type(arg).__name__ == "CArgObject":
        return "&"
    return f"c{arg:x}"[-6:] if isinstance(arg, int) and arg > 2**32 else repr(arg)


class Sequence(DrawnCalls, StateCalls):
    """One random sequence; run() returns its statistics and the problems found."""

    def __init__(self, host: Host, seed: int, strict: bool):
        self.h, self.rng, self.strict = host, random.Random(seed), strict
        self.live: list[fmi.Instance] = []
        self.keep = {}                       # component -> its callbacks (alive until freed)
        self.fatal = set()                   # components that answered fmi2Fatal (for the trace)
        self.problems, self.stats = [], Counter()
        self.count = 0
        self.huge_ok = not any(v.name in COST_VALUES for v in host.table.values())
        cs = host.md.coSimulation  # FMU state calls only where the FMU has them (the others' draws stay as they were)
        self.state_actions = ["fmu_state"] * 2 if cs.canGetAndSetFMUstate and not host.remote else []

    # ------------------------------------------------------------ calling
    def call(self, function, *args, why=None):
        """Call function after the trace line (with why it is illegal, from the oracle); the binary's answer."""
        after = " (after an fmi2Fatal)" if args and args[0] in self.fatal else ""
        if args and any(i.component == args[0] and not i.logger for i in self.live):
            after += " (no logger)"
        print("call", function, *map(describe, args), "|", (why or "legal") + after, flush=True)
        self.h.messages.clear()
        self.stats["call " + function] += 1
        result = self.h.f[function](*args)
        if result == fmi.FATAL and function != "fmi2Instantiate" and args[0] is not None:
            self.fatal.add(args[0])
        return result

    def problem(self, text):
        if text:
            self.problems.append(text)
            self.stats["problems"] += 1

    def run(self) -> dict:
        try:
            for _ in range(self.rng.randint(10, 90)):
                self.one()
                if self.problems and self.strict:
                    break
        finally:
            for inst in list(self.live):
                self.free(inst)
        return {"problems": self.problems, "stats": dict(self.stats)}

    def one(self):
        r = self.rng.random()
        if not self.live or (len(self.live) < 2 and r < 0.02):
            return self.instantiate()
        if r < 0.05:
            return self.null_component()
        inst = self.rng.choice(self.live)
        self.stats["state " + inst.state] += 1
        if self.rng.random() < 0.7:
            return self.lifecycle(inst)
        return self.anything(inst)

    def lifecycle(self, inst):
        """The next call of a normal run, with valid arguments, for the instance's state."""
        choices = {
            fmi.INSTANTIATED: [("set", 4), ("setup", 2), ("enter", 4)],
            fmi.INIT: [("set", 3), ("get", 3), ("exit", 4)],
            fmi.STEP_COMPLETE: [("step", 12), ("set", 3), ("get", 3), ("terminate", 1), ("status", 1), ("reset", 1)]
            + [("fmu_state", 4)] * bool(self.state_actions),
            fmi.STEP_FAILED: [("get", 2), ("status", 2), ("terminate", 2), ("reset", 1), ("free", 1)],
            fmi.TERMINATED: [("get", 2), ("status", 1), ("reset", 2), ("free", 2)],
            fmi.ERROR_STATE: [("get", 1), ("reset", 2), ("free", 2)],
            fmi.FATAL_STATE: [("free", 1)],
        }[inst.state]
        self.act(inst, self.rng.choices([c for c, _ in choices], [w for _, w in choices])[0], legal=True)

    def anything(self, inst):
        action = self.rng.choice(["set", "set", "get", "get", "step", "step", "setup", "enter", "exit", "terminate",
                                  "reset", "logging", "status", "unsupported", "free", "platform"] + self.state_actions)
        self.act(inst, action, legal=False)

    def act(self, inst, action, legal):
        lifecycle = {"setup": "fmi2SetupExperiment", "enter": "fmi2EnterInitializationMode",
                     "exit": "fmi2ExitInitializationMode", "terminate": "fmi2Terminate", "reset": "fmi2Reset"}
        if action in ("set", "get"):
            self.access(inst, action, self.rng.choice(["Real", "Real", "Real", "Integer", "Boolean", "String"]), legal)
        elif action in lifecycle:
            self.transition(inst, lifecycle[action], legal)
        else:
            getattr(self, action)(inst, legal)

    # ------------------------------------------------------------ the calls
    def instantiate(self):
        variant = self.rng.choices(list(INSTANTIATE), list(INSTANTIATE.values()))[0]
        self.stats["instantiate " + variant] += 1
        name = {"name-null": None, "name-empty": b""}.get(variant, f"i{self.count}".encode())
        self.count += 1
        guid = {"guid-null": None, "guid-wrong": b"{00000000-0000-0000-0000-000000000000}"}.get(
            variant, self.h.md.guid.encode())
        resources = {"resources-null": None, "resources-missing": b"file:///nonexistent/pneucosim/resources",
                     "resources-http": b"http://localhost/resources", "resources-empty": self.h.empty}.get(
            variant, self.h.resources)
        logger = variant not in ("callbacks-null", "logger-null")
        cb = None if variant == "callbacks-null" else self.h.callbacks(logger)
        logging = self.rng.random() < 0.7
        bad_type = 2 if self.h.md.modelExchange else 0  # a type the FMU does not have (0: Model Exchange)
        c = self.call("fmi2Instantiate", name, bad_type if variant == "type" else 1, guid, resources,
                      None if cb is None else byref(cb), self.rng.randint(0, 1), int(logging),
                      why=None if variant == "normal" else variant)
        messages = list(self.h.messages)
        if not c:
            if variant == "normal":
                self.problem(f"fmi2Instantiate returned NULL for a valid call: {messages}")
            elif variant in MUST_FAIL and not any(s == fmi.ERROR for s, _ in messages):
                self.problem(f"fmi2Instantiate ({variant}): NULL without an error message")
            return
        if variant in MUST_FAIL:
            self.problem(f"fmi2Instantiate ({variant}) returned an instance")
        self.keep[c] = cb
        self.live.append(fmi.Instance((name or b"").decode(), c, logger, logging and logger,
                                      values=fmi.start_values(self.h.table)))

    def free(self, inst, legal=True):  # legal: the signature of the drawn calls (a free always is)
        self.call("fmi2FreeInstance", inst.component)
        self.fatal.discard(inst.component)
        self.live.remove(inst)
        self.keep.pop(inst.component, None)

    def transition(self, inst, function, legal):
        args, start = (), None
        if function == "fmi2SetupExperiment":
            start = self.rng.choice(STARTS if legal or self.rng.random() < 0.6 else NON_FINITE)
            args = (self.rng.randint(0, 1), self.rng.choice((1e-6, 0.0, math.nan)), start, self.rng.randint(0, 1),
                    self.rng.choice((start + 1.0, start - 1.0, math.nan)))
        problem = fmi.lifecycle_problem(inst, function, start)
        status = self.call(function, inst.component, *args, why=problem)
        if problem:
            return self.problem(fmi.refused(inst, function, status, self.h.messages))
        if status not in (fmi.OK, fmi.WARNING):
            return self.failed(inst, function, status)
        fmi.after_lifecycle(inst, function, self.h.table, start)

    def failed(self, inst, function, status, vrs=()):
        """A legal call that did not succeed: a problem, unless it is a known model failure."""
        names = {self.h.table[vr].name for vr in vrs if vr in self.h.table}
        known = [k for k in KNOWN_MODEL_FAILURES if (k.model, k.function, k.status) == (self.h.md.modelName, function, status)
                 and (k.variables is None or names & k.variables) and all(any(t in m for t in k.texts) for _, m in self.h.messages)]
        if known:
            self.stats[f"known model failure: {known[0].model} {function} {sorted(names & (known[0].variables or names))}"] += 1
        else:
            self.problem(f"{function}: legal call in {inst.state} returned status {status}: {self.h.messages}")
        inst.state = fmi.FATAL_STATE if status == fmi.FATAL else fmi.ERROR_STATE

    def logging(self, inst, legal):
        on = self.rng.randint(0, 1)
        shape = self.rng.choice(["none", "none", "null", "all", "unknown", "null-entry"])
        names = {"none": [], "null": None, "all": self.h.categories, "unknown": [b"noSuchCategory"],
                 "null-entry": [b"logAll", None]}[shape]
        n = 2 if names is None else len(names)
        problem = fmi.lifecycle_problem(inst, "fmi2SetDebugLogging") or ("NULL array" if names is None else None)
        status = self.call("fmi2SetDebugLogging", inst.component, on, n, array(c_char_p, names),
                           why=problem or ("a NULL category (may be refused)" if shape == "null-entry" else None))
        if problem or (shape == "null-entry" and status == fmi.ERROR):
            return self.problem(fmi.refused(inst, "fmi2SetDebugLogging", status, self.h.messages))
        if status != fmi.OK:
            return self.failed(inst, "fmi2SetDebugLogging", status)
        inst.logging = bool(on) and n == 0 and inst.logger



def main(config: dict):
    host = Host(config["binary"], config["folder"], config["empty"], config.get("wine"))
    for seed in config["seeds"]:
        print("start", seed, flush=True)
        result = Sequence(host, seed, config.get("strict", True)).run()
        print("end", seed, json.dumps(result), flush=True)


if __name__ == "__main__":
    main(json.loads(sys.argv[1]))
