"""Child process of tests/test_model_exchange.py's misuse test: random FMI 2.0 Model Exchange call sequences
on one native FMU binary, each call's status and log checked against an independent model of FMI 2.0's
Model Exchange state machine (FMI 2.0 section 3.2.3, written here from the specification, not from
the C guard's table).

    python -m support.misuse.me2 BINARY SPEC.json SEED SEQUENCES   (in tests/)

SPEC.json: {"guid", "nx", "nz", "variables": [[vr, type, causality, variability, name, start], ...],
"refused": [names of the parameters Model Exchange refuses when not 0]}. Most calls are the next step
of a normal run (instantiate, set up, initialise, event iteration, continuous-time steps: set time,
set states, get derivatives and event indicators, completed integrator step, events), the rest any ME
or co-simulation call in any state, with wrong lengths, NULL arrays, NaN and inf. An illegal call must
return fmi2Error with a message naming the function (and, but for the refused FMU state calls, put the
instance in the error state); a legal one OK or Warning, or the model's Discard or Error with its own
message (a formula that fails for random parameters). Prints one JSON line of counts; exits 1 on the
first disagreement (after printing the sequence); a crash kills the process (the parent sees a signal).
"""
import ctypes as C
import json
import math
import random
import sys

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
ME_TYPE, CS_TYPE = 0, 1
# the states that allow each call (FMI 2.0 section 3.2.3)
ALLOWED = {
    "fmi2SetupExperiment": {"instantiated"}, "fmi2EnterInitializationMode": {"instantiated"},
    "fmi2ExitInitializationMode": {"init"}, "fmi2Terminate": {"event", "ct"},
    "fmi2Reset": {"instantiated", "init", "event", "ct", "terminated", "error"},
    "fmi2SetTime": {"event", "ct"}, "fmi2SetContinuousStates": {"ct"},
    "fmi2GetContinuousStates": {"init", "event", "ct", "terminated"},
    "fmi2GetEventIndicators": {"init", "event", "ct", "terminated"},
    "fmi2GetDerivatives": {"event", "ct", "terminated"},
    "fmi2GetNominalsOfContinuousStates": {"instantiated", "event", "ct", "terminated"},
    "fmi2EnterEventMode": {"event", "ct"}, "fmi2NewDiscreteStates": {"event"},
    "fmi2EnterContinuousTimeMode": {"event"}, "fmi2CompletedIntegratorStep": {"ct"},
    "fmi2GetReal": {"init", "event", "ct", "terminated", "error"},
    "fmi2SetReal": {"instantiated", "init", "event", "ct"},
    "fmi2DoStep": set(),  # a co-simulation call: never in a Model Exchange instance
}
NEXT = {"fmi2EnterInitializationMode": "init", "fmi2ExitInitializationMode": "event", "fmi2Terminate": "terminated",
        "fmi2Reset": "instantiated", "fmi2EnterEventMode": "event", "fmi2EnterContinuousTimeMode": "ct"}
VECTORS = {"fmi2SetContinuousStates": "nx", "fmi2GetContinuousStates": "nx", "fmi2GetDerivatives": "nx",
           "fmi2GetEventIndicators": "nz", "fmi2GetNominalsOfContinuousStates": "nx"}
MODEL_CALLS = {"fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2NewDiscreteStates", "fmi2GetReal",
               "fmi2ExitInitializationMode"}  # the model's formulas run: a legal call may fail in them
REALS = [0.0, 1.0, -1.0, 0.5, 3.0, 25.0, 100.0, 1e-3, -40.0, math.nan, math.inf]
LOG = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)


class EventInfo(C.Structure):
    _fields_ = [("newDiscreteStatesNeeded", C.c_int), ("terminateSimulation", C.c_int),
                ("nominalsOfContinuousStatesChanged", C.c_int), ("valuesOfContinuousStatesChanged", C.c_int),
                ("nextEventTimeDefined", C.c_int), ("nextEventTime", C.c_double)]


class Callbacks(C.Structure):
    _fields_ = [("logger", LOG), ("allocateMemory", C.c_void_p), ("freeMemory", C.c_void_p),
                ("stepFinished", C.c_void_p), ("componentEnvironment", C.c_void_p)]


class Mismatch(Exception):
    pass


class Fuzzer:
    P, ALLOWED, NEXT, VECTORS, MODEL_CALLS = "fmi2", ALLOWED, NEXT, VECTORS, MODEL_CALLS  # a version's tables
    DERIVATIVES = "fmi2GetDerivatives"
    SETUP = ("fmi2SetupExperiment",)  # lifecycle calls beside NEXT's that misuse draws (FMI 3.0 has none)

    def __init__(self, binary, spec, rng):
        self.lib, self.spec, self.rng = C.CDLL(binary), spec, rng
        self.vars = {v[0]: v[1:] for v in spec["variables"]}
        self.nx, self.nz = spec["nx"], spec["nz"]
        self.messages = []
        self.callbacks = Callbacks(logger=LOG(lambda env, name, status, category, message:
                                              self.messages.append((status, message.decode()))))
        self.bind()
        self.inst, self.state, self.trace = None, "none", []
        self.counts = {"calls": 0, "illegal": 0, "model failures": 0, "events": 0, "sequences": 0}

    def bind(self):
        self.lib.fmi2Instantiate.restype = C.c_void_p
        self.lib.fmi2Instantiate.argtypes = [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_void_p, C.c_int, C.c_int]
        self.lib.fmi2FreeInstance.argtypes = [C.c_void_p]

    # -- the oracle's expectations ----------------------------------------------------------------
    def settable(self, vr):
        _type, causality, variability = self.vars[vr][:3]
        if self.state == "ct":
            return causality == "input" and variability == "continuous"
        if causality == "input":
            return True
        return causality == "parameter" and (self.state not in ("event",) or variability == "tunable")

    def expect(self, function, status, legal, model=False):
        """Check one answer: an illegal call is fmi2Error with a message naming the function."""
        self.counts["calls"] += 1
        messages = [m for s, m in self.messages if s >= ERROR]
        if not legal:
            self.counts["illegal"] += 1
            if status != ERROR or not any(function in m for m in messages):
                raise Mismatch(f"{function} (illegal in {self.state}) returned {status}, log {self.messages}")
            if "canGetAndSetFMUstate" not in " ".join(messages):
                self.state = "error"
            return
        if status in (OK, WARNING):
            self.state = self.NEXT.get(function, self.state)
            return
        if model and status in (DISCARD, ERROR) and messages and not any("not allowed" in m for m in messages):
            self.counts["model failures"] += 1
            self.state = "error" if status == ERROR else self.state
            return
        raise Mismatch(f"{function} (legal in {self.state}) returned {status}, log {self.messages}")

    def call(self, function, *args, legal=True, model=False):
        self.trace.append(f"{function}{tuple(args[1:])!r:.120} in {self.state}, {'legal' if legal else 'illegal'}")
        self.messages.clear()
        status = getattr(self.lib, function)(*args)
        self.expect(function, status, legal, model)
        return status

    # -- the calls ---------------------------------------------------------------------------------
    def instantiate(self):
        self.inst = self.lib.fmi2Instantiate(b"me", ME_TYPE, self.spec["guid"].encode(), b"file:///tmp", C.byref(self.callbacks),
                                             0, self.rng.random() < 0.5)
        if not self.inst:
            raise Mismatch(f"fmi2Instantiate(ModelExchange) returned NULL: {self.messages}")
        self.state, self.values = "instantiated", {vr: v[4] for vr, v in self.vars.items()}

    def vector(self, function, bad=False):
        n = getattr(self, self.VECTORS[function])
        if bad:
            n = self.rng.choice([n + 1, n + 5, max(n - 1, 0)]) if self.rng.random() < 0.7 else n
        array = None if bad and n > 0 and self.rng.random() < 0.3 else (C.c_double * max(n, 1))()
        finite = True
        if function == self.P + "SetContinuousStates" and array is not None:
            for i in range(n):
                array[i] = self.rng.choice(REALS) if bad else self.rng.uniform(-20.0, 20.0)
            finite = all(math.isfinite(array[i]) for i in range(n))
        legal = self.state in self.ALLOWED[function] and n == getattr(self, self.VECTORS[function]) and \
            (array is not None or n == 0) and finite
        self.call(function, C.c_void_p(self.inst), array, C.c_size_t(n), legal=legal,
                  model=function in self.MODEL_CALLS)

    def set_time(self, bad=False):
        t = self.rng.choice([math.nan, math.inf, -math.inf, 1.0]) if bad else self.time + self.rng.uniform(0.0, 0.05)
        legal = self.state in self.ALLOWED[self.P + "SetTime"] and math.isfinite(t)
        if self.call(self.P + "SetTime", C.c_void_p(self.inst), C.c_double(t), legal=legal) == OK:
            self.time = t

    def new_discrete_states(self, bad=False):
        info = None if bad and self.rng.random() < 0.5 else EventInfo()
        legal = self.state == "event" and info is not None
        status = self.call("fmi2NewDiscreteStates", C.c_void_p(self.inst), None if info is None else C.byref(info),
                           legal=legal, model=True)
        if legal and status == OK:
            self.counts["events"] += 1
            if info.nextEventTimeDefined and not info.nextEventTime > self.time:
                raise Mismatch(f"nextEventTime {info.nextEventTime} is not after the event at {self.time}")

    def completed(self, bad=False):
        a, b = C.c_int(7), C.c_int(7)
        pa = None if bad and self.rng.random() < 0.5 else C.byref(a)
        legal = self.state == "ct" and pa is not None
        self.call("fmi2CompletedIntegratorStep", C.c_void_p(self.inst), 0, pa, C.byref(b), legal=legal)
        if legal and (a.value, b.value) != (0, 0):
            raise Mismatch(f"fmi2CompletedIntegratorStep asked for an event or the end: {a.value}, {b.value}")

    def access(self, set_):
        vr = self.rng.choice(sorted(self.vars) + [len(self.vars) + 3])
        value = self.rng.choice(REALS)
        known = vr in self.vars and self.vars[vr][0] == "Real"
        legal = self.state in ALLOWED["fmi2SetReal" if set_ else "fmi2GetReal"] and known and \
            (not set_ or (self.settable(vr) and math.isfinite(value)))
        vrs, vals = (C.c_uint * 1)(vr), (C.c_double * 1)(value)
        status = self.call("fmi2SetReal" if set_ else "fmi2GetReal", C.c_void_p(self.inst), vrs, C.c_size_t(1), vals,
                           legal=legal, model=not set_)
        if set_ and legal and status == OK:
            self.values[vr] = value

    def lifecycle_args(self, function):
        """The arguments after the instance of a lifecycle call (only fmi2SetupExperiment has any)."""
        return (C.c_int(0), C.c_double(0.0), C.c_double(self.time), C.c_int(0), C.c_double(0.0)) \
            if function == "fmi2SetupExperiment" else ()

    def lifecycle(self, function):
        exit_init = self.P + "ExitInitializationMode"
        legal = self.state in self.ALLOWED[function]
        refused = function == exit_init and legal and \
            any(self.values[vr] != 0.0 for vr, v in self.vars.items() if v[3] in self.spec["refused"])
        status = self.call(function, C.c_void_p(self.inst), *self.lifecycle_args(function), legal=legal,
                           model=function == exit_init)
        if function == self.P + "Reset" and status == OK:
            self.values, self.time = {vr: v[4] for vr, v in self.vars.items()}, 0.0
        if refused and not (status == ERROR and any(any(n in m for n in self.spec["refused"]) for _s, m in self.messages)):
            raise Mismatch(f"{exit_init} with {self.spec['refused']} set: {status}, {self.messages}")

    def misuse(self):
        """Any call, in whatever state, often with bad arguments (one of misuse_calls, drawn evenly)."""
        self.rng.choice(self.misuse_calls())()

    def misuse_calls(self):
        """What misuse draws from: a vector call (five times as often as the rest), set time, new discrete
        states, completed integrator step, a lifecycle call, and a co-simulation step (me3 adds its own)."""
        def vector():
            self.vector(self.rng.choice(sorted(self.VECTORS)), bad=self.rng.random() < 0.6)
        return [vector] * 5 + [lambda: self.set_time(bad=self.rng.random() < 0.5),
                               lambda: self.new_discrete_states(bad=self.rng.random() < 0.5),
                               lambda: self.completed(bad=self.rng.random() < 0.5),
                               lambda: self.lifecycle(self.rng.choice(sorted(self.NEXT) + list(self.SETUP))),
                               self.do_step]

    def do_step(self):
        """A co-simulation call on a Model Exchange instance: always refused."""
        self.call("fmi2DoStep", C.c_void_p(self.inst), C.c_double(self.time), C.c_double(0.01), 0, legal=False)

    def normal(self):
        """The next call of a normal run from the current state."""
        step = {"instantiated": lambda: self.lifecycle(self.rng.choice(["fmi2SetupExperiment", "fmi2EnterInitializationMode"])),
                "init": lambda: self.lifecycle("fmi2ExitInitializationMode"),
                "event": lambda: self.new_discrete_states() if self.rng.random() < 0.6
                else self.lifecycle("fmi2EnterContinuousTimeMode"),
                "ct": self.continuous_step,
                "terminated": lambda: self.lifecycle("fmi2Reset"),
                "error": lambda: self.lifecycle("fmi2Reset")}
        step[self.state]()

    def continuous_step(self):
        """One call of a run in continuous-time mode (the version's names: P, DERIVATIVES)."""
        pick, p = self.rng.randrange(8), self.P
        if pick == 0:
            self.set_time()
        elif pick == 1:
            self.vector(f"{p}SetContinuousStates")
        elif pick in (2, 3):
            self.vector(self.rng.choice([self.DERIVATIVES, f"{p}GetEventIndicators", f"{p}GetContinuousStates"]))
        elif pick == 4:
            self.completed()
        elif pick == 5:
            self.access(self.rng.random() < 0.5)
        elif pick == 6:
            self.lifecycle(f"{p}EnterEventMode")
        else:
            self.lifecycle(f"{p}Terminate" if self.rng.random() < 0.1 else f"{p}EnterEventMode")

    def sequence(self, length):
        self.trace, self.time = [], 0.0
        self.instantiate()
        for _ in range(length):
            if self.rng.random() < 0.2:
                self.misuse()
            elif self.rng.random() < 0.1:
                self.access(self.rng.random() < 0.5)
            else:
                self.normal()
        getattr(self.lib, self.P + "FreeInstance")(C.c_void_p(self.inst))
        self.inst, self.state = None, "none"
        self.counts["sequences"] += 1


def main(fuzzer_class=Fuzzer):
    """Run SEQUENCES sequences, then one call on a NULL instance; print the counts or the first mismatch."""
    binary, spec_file, seed, sequences = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    with open(spec_file) as f:
        spec = json.load(f)
    fuzzer = fuzzer_class(binary, spec, random.Random(seed))
    try:
        for _ in range(sequences):
            fuzzer.sequence(fuzzer.rng.randint(10, 80))
        null = getattr(fuzzer.lib, fuzzer_class.DERIVATIVES)(None, None, C.c_size_t(0))  # a NULL component: an error, no crash
        if null != ERROR:
            raise Mismatch(f"{fuzzer_class.DERIVATIVES}(NULL) returned {null}")
    except Mismatch as problem:
        print("\n".join(fuzzer.trace[-12:]))
        print("MISMATCH", problem)
        sys.exit(1)
    print(json.dumps(fuzzer.counts))


if __name__ == "__main__":
    main()
