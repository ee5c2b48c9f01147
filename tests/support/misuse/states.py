"""The drawn FMU state calls of a misuse sequence (fmi2.py), for FMUs whose model description
says canGetAndSetFMUstate and canSerializeFMUstate (the native ones): get, set, free, size, serialize
and deserialize, legal or misused (NULL pointers, a state of another instance or any other pointer,
a wrong size, truncated, altered or foreign bytes), each checked against oracle.py's rules. Only
in-process (ctypes): the wine bridge does not pass pointers to pointers."""
from __future__ import annotations

import ctypes
from ctypes import byref, c_char, c_size_t, c_void_p

from . import oracle as fmi

FUNCTIONS = ("get", "get", "set", "set", "free", "serialize", "deserialize", "deserialize")  # deserialize twice: with
# the plant's Model Exchange variables the default run of PneumaticCylinder drew no legal one


class StateCalls:
    """Mixin of Sequence: self.rng, self.h (the Host), self.live, self.call, self.problem, self.failed."""

    def fmu_state(self, inst, legal):
        cs = self.h.md.coSimulation
        if self.h.remote or not (cs.canGetAndSetFMUstate and cs.canSerializeFMUstate):
            return
        if not hasattr(self, "serialized"):
            self.serialized, self.junk = [], (c_char * 64)()  # bytes -> Snapshot; a buffer that is no state
        getattr(self, "_" + self.rng.choice(FUNCTIONS))(inst, legal)

    def _foreign(self, inst) -> int:
        """A pointer that is no state of inst: another live instance's state, or a plain buffer."""
        others = [a for i in self.live if i is not inst for a in i.states]
        return self.rng.choice(others) if others and self.rng.random() < 0.7 else ctypes.addressof(self.junk)

    def _shape(self, inst, legal, shapes):
        shape = "own" if legal else self.rng.choice(shapes)
        return "new" if shape == "own" and not inst.states and "new" in shapes else shape

    def _pointer(self, inst, shape) -> int | None:
        return {"own": lambda: self.rng.choice(list(inst.states)) if inst.states else None,
                "foreign": lambda: self._foreign(inst)}.get(shape, lambda: None)()

    def _allowed(self, inst, function):
        key = function if function in fmi.ALLOWED else "fmu_state"
        return None if inst.state in fmi.ALLOWED[key] else f"not allowed in {inst.state}"

    def _answer(self, inst, function, status, problem) -> bool:
        """True when a legal call succeeded; else the problem is checked or reported."""
        if problem:
            self.problem(fmi.refused(inst, function, status, self.h.messages))
            return False
        if status != fmi.OK:
            self.failed(inst, function, status)
            return False
        self.stats["legal " + function] += 1
        return True

    def _get(self, inst, legal):
        shape = self._shape(inst, legal, ["new", "own", "null", "foreign"])
        state = c_void_p(self._pointer(inst, shape))
        old = state.value
        problem = self._allowed(inst, "fmi2GetFMUstate") or {"null": "NULL pointer", "foreign": "not its state"}.get(shape)
        status = self.call("fmi2GetFMUstate", inst.component, None if shape == "null" else byref(state), why=problem)
        if self._answer(inst, "fmi2GetFMUstate", status, problem):
            if old is not None and state.value != old:
                self.problem(f"fmi2GetFMUstate: a state of the instance was not reused ({old:x} -> {state.value})")
            inst.states[state.value] = inst.snapshot()

    def _set(self, inst, legal):
        shape = self._shape(inst, legal and inst.states, ["own", "null", "foreign"])
        pointer = self._pointer(inst, shape)
        problem = self._allowed(inst, "fmi2SetFMUstate") or (None if pointer in inst.states else "not its state")
        status = self.call("fmi2SetFMUstate", inst.component, pointer, why=problem)
        if self._answer(inst, "fmi2SetFMUstate", status, problem):
            inst.restore(inst.states[pointer])

    def _free(self, inst, legal):
        shape = self._shape(inst, legal, ["own", "null-value", "null", "foreign"])
        state = c_void_p(self._pointer(inst, shape))
        pointer = state.value
        problem = self._allowed(inst, "fmi2FreeFMUstate") or {"null": "NULL pointer", "foreign": "not its state"}.get(shape)
        status = self.call("fmi2FreeFMUstate", inst.component, None if shape == "null" else byref(state), why=problem)
        if self._answer(inst, "fmi2FreeFMUstate", status, problem):
            inst.states.pop(pointer, None)
            if state.value is not None:
                self.problem(f"fmi2FreeFMUstate: *FMUstate is {state.value:x} after the free, not NULL")

    def _serialize(self, inst, legal):
        shape = self._shape(inst, legal and inst.states, ["own", "foreign", "short", "null-buffer"])
        pointer = self._pointer(inst, "own" if shape in ("short", "null-buffer") else shape)
        size = c_size_t(0)
        problem = self._allowed(inst, "fmi2SerializedFMUstateSize") or (None if pointer in inst.states else "not its state")
        status = self.call("fmi2SerializedFMUstateSize", inst.component, pointer, byref(size), why=problem)
        if not self._answer(inst, "fmi2SerializedFMUstateSize", status, problem):
            return
        n = size.value - (shape == "short")
        buffer = (c_char * max(n, 1))()
        problem = {"short": "size too small", "null-buffer": "NULL buffer"}.get(shape)
        status = self.call("fmi2SerializeFMUstate", inst.component, pointer, None if shape == "null-buffer" else buffer,
                           n, why=problem)
        if self._answer(inst, "fmi2SerializeFMUstate", status, problem):
            self.serialized = [(bytes(buffer.raw[:n]), inst.states[pointer])] + self.serialized[:7]

    def _deserialize(self, inst, legal):
        if not self.serialized:
            return self._serialize(inst, True)
        data, snap = self.rng.choice(self.serialized)
        shape = "valid" if legal else self.rng.choice(["valid", "truncated", "longer", "altered", "garbage",
                                                       "null-bytes", "null", "foreign"])
        data = {"truncated": data[:self.rng.randrange(len(data))], "longer": data + b"\0",
                "altered": b"X" + data[1:], "garbage": b"\x01" * 40}.get(shape, data)
        state = c_void_p(self._foreign(inst) if shape == "foreign" else None)
        problem = self._allowed(inst, "fmi2DeSerializeFMUstate") or (None if shape == "valid" else shape)
        buffer = (c_char * max(len(data), 1))(*data)
        status = self.call("fmi2DeSerializeFMUstate", inst.component, None if shape == "null-bytes" else buffer,
                           len(data), None if shape == "null" else byref(state), why=problem)
        if self._answer(inst, "fmi2DeSerializeFMUstate", status, problem):
            inst.states[state.value] = snap
