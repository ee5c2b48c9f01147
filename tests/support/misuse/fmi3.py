"""Child process of tests/test_misuse.py's FMI 3.0 test: random FMI 3.0 call sequences on one native FMU binary, each
call's status and log checked against an independent model of FMI 3.0's co-simulation rules (below,
from the model description's variables, not from the C table).

    python -m support.misuse.fmi3 BINARY SPEC.json SEED SEQUENCES   (in tests/)

SPEC.json: {"token": instantiationToken, "variables": [[vr, type, causality, variability], ...],
"time": vr of the independent variable}. Prints one JSON line of counts; exits 1 on the first
disagreement (after printing the sequence that led to it); a crash kills the process (the parent
sees a signal).
"""
import ctypes as C
import json
import math
import random
import sys

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
GET_STATES = {"init", "step", "discarded", "terminated", "error"}
SET_STATES = {"instantiated", "init", "step"}
STATE_STATES = {"instantiated", "init", "step", "discarded", "terminated"}  # the FMU state functions
JUNK = (C.c_char * 64)()  # a pointer that is no FMU state
REALS = [0.0, 1.0, -1.0, 0.5, 1e-3, 2.0, 25.0, math.nan, math.inf]
INTS = [0, 1, 2, 3, 4, 16, 17, -1]
LOG = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
VR = C.c_uint32


class Mismatch(Exception):
    pass


class Fuzzer:
    def __init__(self, binary, spec, rng):
        self.lib, self.spec, self.rng = C.CDLL(binary), spec, rng
        self.vars = {vr: (t, c, v) for vr, t, c, v in spec["variables"]}
        self.vars[spec["time"]] = ("Float64", "independent", "continuous")
        self.messages = []
        self.logger = LOG(lambda env, status, category, message: self.messages.append((status, message.decode())))
        self.inst, self.state, self.next = None, "none", 0.0
        self.counts = {"calls": 0, "illegal": 0, "steps": 0, "discarded": 0, "restored": 0}
        self.stored, self.blobs = {}, []  # the live instance's FMU states; serialized ones of any instance
        for name, restype in (("fmi3InstantiateCoSimulation", C.c_void_p), ("fmi3GetVersion", C.c_char_p),
                              ("fmi3FreeInstance", None)):
            getattr(self.lib, name).restype = restype

    # -- the oracle ---------------------------------------------------------------------------------
    def settable(self, vr):
        _, causality, variability = self.vars[vr]
        if causality == "input":
            return True
        return causality == "parameter" and (self.state != "step" or variability == "tunable")

    def access_ok(self, kind, set_, vrs, values, n_values, value_ok=lambda x: True):
        if n_values != len(vrs) or (self.state not in (SET_STATES if set_ else GET_STATES)):
            return False
        if vrs and values is None:
            return False
        for i, vr in enumerate(vrs):
            if vr not in self.vars or self.vars[vr][0] != kind:
                return False
            if set_ and (vr == self.spec["time"] or not self.settable(vr) or not value_ok(values[i])):
                return False
        return True

    # -- one call -----------------------------------------------------------------------------------
    def call(self, name, legal, *args, unsupported=False, statuses=(OK, WARNING)):
        """Call name(inst, *args); check the status and the log against `legal`; return the status."""
        self.messages.clear()
        status = getattr(self.lib, name)(C.c_void_p(self.inst), *args)
        self.counts["calls"] += 1
        errors = [m for s, m in self.messages if s >= DISCARD]
        if self.inst is None:
            expect(status == ERROR and not self.messages, f"{name} on NULL: status {status}, log {self.messages}")
            return status
        if unsupported or not legal:
            self.counts["illegal"] += 1
            expect(status == ERROR, f"{name} (illegal in {self.state}): status {status}")
            expect(len(errors) == 1 and name in errors[0], f"{name}: expected one message naming it, got {errors}")
            if not unsupported:
                self.state = "error"
            return status
        expect(status in statuses, f"{name} (legal in {self.state}): status {status}, log {errors}")
        expect((status >= DISCARD) == bool(errors), f"{name}: status {status} with error messages {errors}")
        if status == ERROR:
            self.state = "error"
        return status

    def arrays(self, ctype, pool, kind):
        """(vrs, values or None, n_values) at random: known, unknown and wrong-type value references."""
        n = self.rng.choice([0, 1, 1, 2, 3])
        known = [vr for vr, (t, _, _) in self.vars.items() if t == kind] or list(self.vars)
        if self.rng.random() < 0.3:  # retune a parameter mid-run: where the models' own failures come from
            known = [vr for vr, (t, c, v) in self.vars.items() if t == kind and c == "parameter" and v == "tunable"] \
                or known
        vrs = [self.rng.choice(known) if self.rng.random() < 0.8 else self.rng.choice([*self.vars, 999, 2**31])
               for _ in range(n)]
        values = [self.rng.choice(pool) for _ in range(n)] if self.rng.random() < 0.95 else None
        n_values = n if self.rng.random() < 0.9 else n + 1
        return vrs, values, n_values, (VR * max(n, 1))(*vrs), None if values is None else (ctype * max(n, 1))(*values)

    def set_get(self, kind, ctype, pool, set_):
        vrs, values, n_values, c_vrs, c_values = self.arrays(ctype, pool, kind)
        if not set_ and c_values is None and self.rng.random() < 0.5:
            values, c_values = [0] * len(vrs), (ctype * max(len(vrs), 1))()
        finite = (lambda x: math.isfinite(x)) if kind == "Float64" else (lambda x: True)
        legal = self.access_ok(kind, set_, vrs, values, n_values, finite)
        name = f"fmi3{'Set' if set_ else 'Get'}{kind}"
        self.call(name, legal, c_vrs, C.c_size_t(len(vrs)), c_values, C.c_size_t(n_values),
                  statuses=(OK, WARNING) if set_ else (OK, WARNING, ERROR))

    def no_such_type(self):
        set_ = self.rng.random() < 0.5
        vrs, _, n_values, c_vrs, _ = self.arrays(C.c_float, [0.0], "Float32")
        legal = n_values == len(vrs) and not vrs and self.state in (SET_STATES if set_ else GET_STATES)
        self.call(f"fmi3{'Set' if set_ else 'Get'}Float32", legal, c_vrs, C.c_size_t(len(vrs)),
                  (C.c_float * 4)(), C.c_size_t(n_values))

    def instantiate(self):
        good = self.rng.random() < 0.9
        token = self.spec["token"].encode() if good else b"{not-this-build}"
        event_mode = self.rng.random() < 0.05
        name = b"fuzz" if self.rng.random() < 0.95 else b""
        self.messages.clear()
        inst = self.lib.fmi3InstantiateCoSimulation(name, token, None, False, self.rng.random() < 0.5, event_mode,
                                                    False, None, C.c_size_t(0), None, self.logger, None)
        legal = good and not event_mode and name
        expect(bool(inst) == bool(legal), f"instantiate(legal={legal}) gave {inst}")
        expect(legal or (len(self.messages) == 1 and b"fmi3Instantiate" in self.messages[0][1].encode()),
               f"a refused instantiation logs one message: {self.messages}")
        if inst:
            self.inst, self.state, self.next = inst, "instantiated", 0.0
            self.stored = {}  # address of a stored FMU state of this instance -> (state, next step's start)

    def fmu_state(self):
        """An FMU state call, legal or misused: a pointer that is no state of this instance (a plain
        buffer, or a state of the instance before, now freed with it), a wrong size, truncated or
        altered bytes. Legal in every state but error (free: there too); a set restores the state."""
        rng, ok = self.rng, self.state in STATE_STATES
        op = rng.choice(["get", "set", "set", "free", "serialize", "serialize", "deserialize", "deserialize"])
        own = list(self.stored)
        op = op if own or op == "deserialize" else "get"
        bad = rng.random() < 0.25
        if op == "get":
            pointer = C.c_void_p(C.addressof(JUNK) if bad else (rng.choice(own) if own and rng.random() < 0.3 else None))
            if self.call("fmi3GetFMUState", ok and not bad, C.byref(pointer)) == OK:
                self.stored[pointer.value] = (self.state, self.next)
        elif op in ("set", "free"):
            pointer = C.addressof(JUNK) if bad or not own else rng.choice(own)
            legal = not (bad or not own) and (ok or (op == "free" and self.state == "error"))
            if op == "set":
                if self.call("fmi3SetFMUState", legal, C.c_void_p(pointer)) == OK and legal:
                    self.state, self.next = self.stored[pointer]
            else:
                holder = C.c_void_p(pointer)
                if self.call("fmi3FreeFMUState", legal, C.byref(holder)) == OK and legal:
                    expect(holder.value is None, "fmi3FreeFMUState leaves *FMUState NULL")
                    del self.stored[pointer]
        elif op == "serialize" and own:
            pointer, size = C.c_void_p(rng.choice(own)), C.c_size_t()
            if self.call("fmi3SerializedFMUStateSize", ok, pointer, C.byref(size)) != OK or not ok:
                return
            n = size.value - (1 if bad else 0)
            buffer = (C.c_uint8 * n)()
            if self.call("fmi3SerializeFMUState", not bad, pointer, buffer, C.c_size_t(n)) == OK and not bad:
                self.blobs = [(bytes(buffer), self.stored[pointer.value])] + self.blobs[:7]
        elif op == "deserialize" and self.blobs:
            data, snap = rng.choice(self.blobs)
            data = rng.choice([data[:rng.randrange(len(data))], data + b"\0", b"X" + data[1:]]) if bad else data
            pointer = C.c_void_p()
            buffer = (C.c_uint8 * len(data)).from_buffer_copy(data)
            if self.call("fmi3DeserializeFMUState", ok and not bad, buffer, C.c_size_t(len(data)),
                         C.byref(pointer)) == OK and ok and not bad:
                self.stored[pointer.value] = snap
                self.counts["restored"] += 1

    def do_step(self, valid=False):
        t = self.next if valid else self.rng.choice([self.next, self.next, self.next + 1.0, math.nan])
        h = 1e-3 if valid else self.rng.choice([1e-3, 1e-3, 0.02, 0.0, -1e-3, math.nan, math.inf])
        outs = [C.c_bool(True), C.c_bool(True), C.c_bool(True)]
        last = C.c_double(-1.0)
        null = not valid and self.rng.random() < 0.05
        legal = (self.state == "step" and math.isfinite(h) and h > 0 and math.isfinite(t) and t == self.next
                 and not null)
        status = self.call("fmi3DoStep", legal, C.c_double(t), C.c_double(h), C.c_bool(True),
                           *[None if null else C.byref(o) for o in outs], None if null else C.byref(last),
                           statuses=(OK, WARNING, DISCARD))
        if legal:
            expect([o.value for o in outs] == [False, False, False], f"fmi3DoStep flags {[o.value for o in outs]}")
            expect(last.value == (t + h if status <= WARNING else t), f"lastSuccessfulTime {last.value}")
            self.counts["steps" if status <= WARNING else "discarded"] += 1
            self.state = "step" if status <= WARNING else "discarded"
            self.next = t + h if status <= WARNING else self.next

    def one(self):
        """One random call."""
        r, state = self.rng.random(), self.state
        if state == "error" and r < 0.5:
            r = 0.8  # Reset
        elif self.rng.random() < 0.4:  # a step along the lifecycle, so that sequences reach Step Mode
            r = {"instantiated": 0.1, "init": 0.2, "step": 0.3}.get(state, r)
            if state == "step":
                return self.do_step(valid=True)
        if self.inst is None:
            return self.instantiate() if r < 0.9 else self.call("fmi3DoStep", False, C.c_double(0), C.c_double(1e-3),
                                                               C.c_bool(True), None, None, None, None)
        if r < 0.05:
            self.lib.fmi3FreeInstance(C.c_void_p(self.inst))
            self.inst, self.state = None, "none"
        elif r < 0.15:
            start = self.rng.choice([0.0, 0.0, 0.5, math.nan]) if r != 0.1 else 0.0
            if self.call("fmi3EnterInitializationMode", state == "instantiated" and math.isfinite(start),
                         C.c_bool(False), C.c_double(0), C.c_double(start), C.c_bool(True), C.c_double(9.0)) == OK:
                self.state, self.next = "init", start
        elif r < 0.22:
            if self.call("fmi3ExitInitializationMode", state == "init") <= WARNING and state == "init":
                self.state = "step"
        elif r < 0.45:
            self.do_step()
        elif r < 0.60:
            self.set_get("Float64", C.c_double, REALS, self.rng.random() < 0.5)
        elif r < 0.68:
            self.set_get("Int32", C.c_int32, INTS, self.rng.random() < 0.5)
        elif r < 0.71:
            self.set_get("Boolean", C.c_bool, [True, False], self.rng.random() < 0.5)
        elif r < 0.74:
            self.no_such_type()
        elif r < 0.79:
            if self.call("fmi3Terminate", state in ("step", "discarded")) == OK:
                self.state = "terminated"
        elif r < 0.84 or (state == "error" and r < 0.95):
            if self.call("fmi3Reset", True) == OK:
                self.state, self.next = "instantiated", 0.0
        elif r < 0.87:
            self.call(self.rng.choice(["fmi3EnterEventMode", "fmi3EnterStepMode"]), False)
        elif r < 0.93 or (state == "step" and r < 0.98):
            self.fmu_state()
        else:
            n = self.rng.choice([0, 1, 2])
            null = self.rng.random() < 0.3
            self.call("fmi3SetDebugLogging", not (n and null), C.c_bool(self.rng.random() < 0.5), C.c_size_t(n),
                      None if null else (C.c_char_p * 2)(b"logAll", b"logStatusError"))


def expect(condition, what):
    if not condition:
        raise Mismatch(what)


def main():
    binary, spec_path, seed, sequences = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    spec = json.load(open(spec_path))
    fuzz = Fuzzer(binary, spec, random.Random(seed))
    expect(fuzz.lib.fmi3GetVersion() == b"3.0", "fmi3GetVersion")
    for k in range(sequences):
        trail = []
        try:
            for _ in range(fuzz.rng.randint(1, 40)):
                trail.append(fuzz.state)
                fuzz.one()
        except Mismatch as exc:
            print(json.dumps({"mismatch": str(exc), "sequence": k, "states": trail}))
            sys.exit(1)
        if fuzz.inst is not None:
            fuzz.lib.fmi3FreeInstance(C.c_void_p(fuzz.inst))
            fuzz.inst, fuzz.state = None, "none"
    print(json.dumps(fuzz.counts))


if __name__ == "__main__":
    main()
