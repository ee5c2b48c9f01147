"""Child process of tests/test_model_exchange.py's FMI 3.0 misuse test: random FMI 3.0 Model Exchange call
sequences on one native FMU binary, each call's status and log checked against an independent model of
FMI 3.0's Model Exchange state machine (FMI 3.0 sections 2.3 and 3.2, the "Allowed Function Calls" of
each state, written here from the specification). The version-neutral oracle and calls are me2.py's.

    python -m support.misuse.me3 BINARY SPEC.json SEED SEQUENCES   (in tests/)

SPEC.json: me2.py's, with "token" for "guid" and "states" (the value references of the continuous states).
The table below is FMI 3.0.2's, checked strictly (where it differs from FMI 2.0's, the FMU's guard follows
its FMI 3.0 column: fmu_src/c/guard.c). After an fmi3Error FMI 3.0 puts the FMU in Terminated: the
oracle's "error" state allows what Terminated allows.
"""
import ctypes as C
import math

from support.misuse import me2
from support.misuse.me2 import OK, REALS, Mismatch

ALL = {"instantiated", "init", "event", "ct", "terminated", "error"}
AFTER_INIT = {"init", "event", "ct", "terminated", "error"}
ALLOWED = {
    "fmi3EnterInitializationMode": {"instantiated"}, "fmi3ExitInitializationMode": {"init"},
    "fmi3EnterEventMode": {"ct"}, "fmi3UpdateDiscreteStates": {"event"}, "fmi3EnterContinuousTimeMode": {"event"},
    "fmi3CompletedIntegratorStep": {"ct"}, "fmi3SetTime": {"ct"}, "fmi3SetContinuousStates": {"ct"},
    "fmi3GetContinuousStates": AFTER_INIT, "fmi3GetContinuousStateDerivatives": AFTER_INIT,
    "fmi3GetEventIndicators": AFTER_INIT, "fmi3GetNominalsOfContinuousStates": AFTER_INIT,
    "fmi3GetNumberOfEventIndicators": {"instantiated", "event"},
    "fmi3GetNumberOfContinuousStates": {"instantiated", "event"},
    "fmi3Terminate": {"event", "ct"}, "fmi3Reset": ALL, "fmi3GetFloat64": AFTER_INIT,
    "fmi3SetFloat64": {"instantiated", "init", "event", "ct"},
    "fmi3DoStep": set(),  # a co-simulation call: never in a Model Exchange instance
}
NEXT = {"fmi3EnterInitializationMode": "init", "fmi3ExitInitializationMode": "event", "fmi3Terminate": "terminated",
        "fmi3Reset": "instantiated", "fmi3EnterEventMode": "event", "fmi3EnterContinuousTimeMode": "ct"}
VECTORS = {"fmi3SetContinuousStates": "nx", "fmi3GetContinuousStates": "nx", "fmi3GetContinuousStateDerivatives": "nx",
           "fmi3GetEventIndicators": "nz", "fmi3GetNominalsOfContinuousStates": "nx"}
MODEL_CALLS = {"fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3UpdateDiscreteStates",
               "fmi3GetFloat64", "fmi3ExitInitializationMode"}
LOG = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
B = C.c_bool


class Fuzzer(me2.Fuzzer):
    P, ALLOWED, NEXT, VECTORS, MODEL_CALLS = "fmi3", ALLOWED, NEXT, VECTORS, MODEL_CALLS
    DERIVATIVES = "fmi3GetContinuousStateDerivatives"
    SETUP = ()

    def __init__(self, binary, spec, rng):
        super().__init__(binary, spec, rng)
        self.logger = LOG(lambda env, status, category, message: self.messages.append((status, message.decode())))

    def bind(self):
        self.lib.fmi3InstantiateModelExchange.restype = C.c_void_p
        self.lib.fmi3FreeInstance.argtypes = [C.c_void_p]

    def instantiate(self):
        self.inst = self.lib.fmi3InstantiateModelExchange(b"me", self.spec["token"].encode(), b"file:///tmp", B(0),
                                                          B(self.rng.random() < 0.5), None, self.logger)
        if not self.inst:
            raise Mismatch(f"fmi3InstantiateModelExchange returned NULL: {self.messages}")
        self.state, self.values = "instantiated", {vr: v[4] for vr, v in self.vars.items()}

    def new_discrete_states(self, bad=False):
        flags, when = [B(True) for _ in range(5)], C.c_double(-1.0)
        pointers = [C.byref(f) for f in flags] + [C.byref(when)]
        if bad and self.rng.random() < 0.5:
            pointers[self.rng.randrange(6)] = None
        legal = self.state in ALLOWED["fmi3UpdateDiscreteStates"] and None not in pointers
        status = self.call("fmi3UpdateDiscreteStates", C.c_void_p(self.inst), *pointers, legal=legal, model=True)
        if legal and status == OK:
            self.counts["events"] += 1
            if flags[4].value and not when.value > self.time:
                raise Mismatch(f"nextEventTime {when.value} is not after the event at {self.time}")

    def completed(self, bad=False):
        a, b = B(True), B(True)
        pointers = [C.byref(a), C.byref(b)]
        if bad and self.rng.random() < 0.5:
            pointers[self.rng.randrange(2)] = None
        legal = self.state in ALLOWED["fmi3CompletedIntegratorStep"] and None not in pointers
        self.call("fmi3CompletedIntegratorStep", C.c_void_p(self.inst), B(False), *pointers, legal=legal)
        if legal and (a.value, b.value) != (False, False):
            raise Mismatch(f"fmi3CompletedIntegratorStep asked for an event or the end: {a.value}, {b.value}")

    def settable(self, vr):
        if self.vars[vr][1] == "independent":
            return False
        return super().settable(vr)

    def access(self, set_):
        vr = self.rng.choice(sorted(self.vars) + [len(self.vars) + 3])
        value, bad = self.rng.choice(REALS), self.rng.random() < 0.15
        n_values, values = (self.rng.choice([0, 2]), None if self.rng.random() < 0.5 else (C.c_double * 2)(value)) \
            if bad else (1, (C.c_double * 1)(value))
        function = "fmi3SetFloat64" if set_ else "fmi3GetFloat64"
        known = vr in self.vars and self.vars[vr][0] == "Float64"
        legal = self.state in ALLOWED[function] and known and n_values == 1 and values is not None and \
            (not set_ or (self.settable(vr) or self.continuous_state(vr)) and math.isfinite(value))
        status = self.call(function, C.c_void_p(self.inst), (C.c_uint32 * 1)(vr), C.c_size_t(1), values,
                           C.c_size_t(n_values), legal=legal, model=not set_)
        if set_ and legal and status == OK:
            self.values[vr] = value

    def continuous_state(self, vr):
        """FMI 3.0.2 lets Event and Continuous-Time Mode set continuous states too (fmi3SetFloat64; in Event
        Mode those with reinit = false, which all of these FMUs' states are)."""
        return self.state in ("event", "ct") and vr in self.spec["states"]

    def number_of(self, bad=False):
        function, expected = self.rng.choice([("fmi3GetNumberOfContinuousStates", self.nx),
                                              ("fmi3GetNumberOfEventIndicators", self.nz)])
        n = C.c_size_t(99)
        pointer = None if bad and self.rng.random() < 0.5 else C.byref(n)
        legal = self.state in ALLOWED[function] and pointer is not None
        status = self.call(function, C.c_void_p(self.inst), pointer, legal=legal)
        if legal and status == OK and n.value != expected:
            raise Mismatch(f"{function} gave {n.value}, the description says {expected}")

    def lifecycle_args(self, function):
        """fmi3EnterInitializationMode's tolerance, start and stop time; no other lifecycle call has any."""
        return (B(self.rng.random() < 0.5), C.c_double(1e-6), C.c_double(self.time), B(False), C.c_double(0.0)) \
            if function == "fmi3EnterInitializationMode" else ()

    def do_step(self):
        """A co-simulation call on a Model Exchange instance: always refused."""
        flags, last = [B() for _ in range(3)], C.c_double()
        self.call("fmi3DoStep", C.c_void_p(self.inst), C.c_double(self.time), C.c_double(0.01), B(False),
                  *[C.byref(f) for f in flags], C.byref(last), legal=False)

    def misuse_calls(self):
        """me2's, and the number of states or event indicators before the co-simulation step."""
        calls = super().misuse_calls()
        return calls[:-1] + [lambda: self.number_of(bad=self.rng.random() < 0.5)] + calls[-1:]

    def normal(self):
        """The next call of a normal run from the current state."""
        step = {"instantiated": lambda: self.number_of() if self.rng.random() < 0.2
                else self.lifecycle("fmi3EnterInitializationMode"),
                "init": lambda: self.vector("fmi3GetContinuousStates") if self.rng.random() < 0.2
                else self.lifecycle("fmi3ExitInitializationMode"),
                "event": lambda: self.new_discrete_states() if self.rng.random() < 0.6
                else self.lifecycle("fmi3EnterContinuousTimeMode"),
                "ct": self.continuous_step,
                "terminated": lambda: self.lifecycle("fmi3Reset"),
                "error": lambda: self.lifecycle("fmi3Reset")}
        step[self.state]()


def main():
    me2.main(Fuzzer)


if __name__ == "__main__":
    main()
