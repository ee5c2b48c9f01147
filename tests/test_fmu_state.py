"""FMU states of the native FMUs (fmu_src/c/fmu_state.c), FMI 2.0 and FMI 3.0: a run restored from the
state stored at t1 continues bit for bit like the uninterrupted run, with the plant's dead time (its
history of delivered inputs) and the equivalent law (its command buffer, previous S and estimate); the
same with the PneumaticRig as the plant (its 9 states, its history, the previous measured y of v_from_y).

The loop here is the test's own (fmpy's classes, Gauss-Seidel: source, controller, plant), not the
master's: the reference is the same loop run without interruption."""
import struct

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy import extract

pytestmark = pytest.mark.integration
H, T1, T2 = 1e-3, 0.4, 0.8
PARAMETERS = {
    "SignalSource": {"kind": 1, "amplitude": 1.0, "omega": 1.5707963267948966},
    "SlidingModeController": {"law": 3, "M_nominal": 30.0, "gain_nominal": 13.59, "estimator_gain": 0.1,
                              "am1": 4.0, "am2": 4.0, "bm": 4.0, "loop_delay": 4.0},
    "PneumaticCylinder": {"dead_time": 3e-3},
    "PneumaticRig": {"dead_time": 2.5e-3, "v_from_y": True, "y_quantum": 0.01, "y_offset": 5.0, "kappa": 1e-4},
}
OUTPUTS = {"SignalSource": ["y"], "SlidingModeController": ["u", "e", "S", "ym", "vm"],
           "PneumaticCylinder": ["y", "v", "M", "F", "d"],
           "PneumaticRig": ["y", "v", "p1", "p2", "F_p", "F_f", "opening1", "opening2", "M"]}
LINKS = [("SignalSource", "y", "SlidingModeController", "r"), ("plant", "y", "SlidingModeController", "y"),
         ("plant", "v", "SlidingModeController", "v"), ("SlidingModeController", "u", "plant", "u")]
PLANTS = ("PneumaticCylinder", "PneumaticRig")


class Fmu:
    """One instance over fmpy, with the version's get/set of Real and Integer values."""

    def __init__(self, folder, fmi, name, unzipped):
        self.fmi, self.name = fmi, name
        self.md = read_model_description(str(folder / f"{name}.fmu"))
        self.vr = {v.name: (v.valueReference, v.type) for v in self.md.modelVariables}
        cls = FMU2Slave if fmi == 2 else FMU3Slave
        self.slave = cls(guid=self.md.guid if fmi == 2 else self.md.instantiationToken, unzipDirectory=unzipped,
                         modelIdentifier=name, instanceName=name)
        self.slave.instantiate()

    def set(self, name, value):
        vr, kind = self.vr[name]
        if kind == "Boolean":
            self.slave.setBoolean([vr], [bool(value)])
        elif kind in ("Integer", "Int32"):
            (self.slave.setInteger if self.fmi == 2 else self.slave.setInt32)([vr], [int(value)])
        else:
            (self.slave.setReal if self.fmi == 2 else self.slave.setFloat64)([vr], [float(value)])

    def get(self, names):
        return list((self.slave.getReal if self.fmi == 2 else self.slave.getFloat64)([self.vr[n][0] for n in names]))

    def step(self, t):
        self.slave.doStep(t, H)


def system(plant):
    """The instances' names in the loop's order: source, controller, plant."""
    return ("SignalSource", "SlidingModeController", plant)


def start(folder, fmi, unzipped, plant="PneumaticCylinder"):
    fmus = {name: Fmu(folder, fmi, name, unzipped[name]) for name in system(plant)}
    for name, fmu in fmus.items():
        for key, value in PARAMETERS[name].items():
            fmu.set(key, value)
        if fmi == 2:
            fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode(**({} if fmi == 2 else {"startTime": 0.0}))
        fmu.slave.exitInitializationMode()
    return fmus


def run(fmus, k0, k1):
    """Steps k0 .. k1 - 1 (t = k*H); every output after every step, as exact bit patterns."""
    trace, plant = [], list(fmus)[-1]
    role = lambda name: plant if name == "plant" else name
    for k in range(k0, k1):
        for name in fmus:
            for src, out, dst, inp in LINKS:
                if role(dst) == name:
                    fmus[name].set(inp, fmus[role(src)].get([out])[0])
            fmus[name].step(k * H)
        trace.append(tuple(struct.pack("<d", x) for name in fmus for x in fmus[name].get(OUTPUTS[name])))
    return trace


@pytest.fixture(scope="module", params=[2, 3])
def version(request, native_fmu_dir, native3_fmu_dir, tmp_path_factory):
    folder = native_fmu_dir if request.param == 2 else native3_fmu_dir
    unzipped = {name: extract(str(folder / f"{name}.fmu"), str(tmp_path_factory.mktemp(name))) for name in PARAMETERS}
    return request.param, folder, unzipped


@pytest.mark.parametrize("plant", PLANTS)
def test_a_run_restored_from_the_state_at_t1_continues_bit_for_bit(version, plant):
    fmi, folder, unzipped = version
    k1, k2 = round(T1 / H), round(T2 / H)
    fmus = start(folder, fmi, unzipped, plant)
    run(fmus, 0, k1)
    states = {name: f.slave.getFMUState() for name, f in fmus.items()}
    uninterrupted = run(fmus, k1, k2)
    assert len(set(uninterrupted)) > k2 - k1 - 5  # the outputs move: the comparison means something
    # the same instances, set back to t1 after they ran on to t2
    for name, f in fmus.items():
        f.slave.setFMUState(states[name])
    assert run(fmus, k1, k2) == uninterrupted
    # fresh instances from the serialized bytes (what a worker process would get)
    data = {name: f.slave.serializeFMUState(states[name]) for name, f in fmus.items()}
    fresh = {name: Fmu(folder, fmi, name, unzipped[name]) for name in system(plant)}
    for name, f in fresh.items():
        state = f.slave.deserializeFMUState(data[name])
        f.slave.setFMUState(state)
        f.slave.freeFMUState(state)
    assert run(fresh, k1, k2) == uninterrupted
    for group in (fmus, fresh):
        for name, f in group.items():
            if group is fmus:
                f.slave.freeFMUState(states[name])
            f.slave.terminate()
            f.slave.freeInstance()


def test_the_plant_state_holds_the_whole_dead_time_history(version):
    """The serialized plant state grows with the delivered inputs kept for the dead time: (t, u) pairs
    in [t - tau, t], so ~tau/H of them (a bigger dead time, a bigger state)."""
    fmi, folder, unzipped = version
    sizes = {}
    for tau in (0.0, 3e-3, 30e-3):
        PARAMETERS["PneumaticCylinder"]["dead_time"] = tau
        try:
            fmus = start(folder, fmi, unzipped)
            run(fmus, 0, 100)
            plant = fmus["PneumaticCylinder"].slave
            state = plant.getFMUState()
            sizes[tau] = len(plant.serializeFMUState(state))
            plant.freeFMUState(state)
            for f in fmus.values():
                f.slave.freeInstance()
        finally:
            PARAMETERS["PneumaticCylinder"]["dead_time"] = 3e-3
    assert sizes[0.0] < sizes[3e-3] < sizes[30e-3]
    assert 16 * 25 <= sizes[30e-3] - sizes[0.0] <= 16 * 40  # 16 bytes a pair, ~30 pairs
