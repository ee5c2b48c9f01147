"""libcosim (the Open Simulation Platform's C++ co-simulation library, through PyPI's libcosimpy) runs
the exported SSP of the paper loop with the native FMUs like pneucosim's Jacobi run.

libcosimpy 0.0.6 (in the `test` extra) wraps libcosimc 0.11.2, whose wheel holds libcosimc.so: no
other package, no environment. CosimExecution.from_ssp_file loads the archive (its ParameterBindings
to the .ssv files: the first parameter set of each component, ours the only one) with a fixed step.

libcosim's fixed-step algorithm (src/cosim/algorithm/fixed_step_algorithm.cpp, 0.11): at start
every FMU is set up (fmi2SetupExperiment, fmi2EnterInitializationMode, outputs read), then N rounds
of "every FMU: inputs set, outputs read; every connection: output copied to the input" (N = the
number of FMUs), then fmi2ExitInitializationMode and the outputs read, then one more exchange.
Each step k: every FMU's inputs set (fmi2SetReal), fmi2DoStep(t_k, h), outputs read (fmi2GetReal)
(on a worker pool of hardware_concurrency - 1 threads), then every connection's output copied to
its input for step k + 1. So step k of every FMU sees the others' outputs at t_k, the exchange after
initialisation included: pneucosim's `jacobi`. libcosim counts time in integer nanoseconds and passes
t_k and the step to fmi2DoStep as doubles converted from them (t_(k+1) - t_k, not h exactly), hence a
difference of rounding size, not zero: y and u must agree to 1e-9 (the bound fmpy.ssp meets,
tests/test_ssp.py). The test skips only when libcosimpy is not installed.
"""

import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.export import ssp
from support.ssp_hosts import CASES, STOP, H, case_scenario, case_trace  # the same cases as Ecos's, run the same way

pytestmark = pytest.mark.integration

libcosim = pytest.importorskip("libcosimpy.CosimExecution", reason="libcosimpy is not installed "
                               "(it is in the test extra: pip install -e '.[test]')")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

NS = 10 ** 9
TOL = 1e-9
WATCHED = (("plant", "y"), ("controller", "u"))


def run_libcosim(path, n):
    """{(instance, variable): (step numbers, times in ns, values) after steps 1..n} from libcosim."""
    log_output_level(CosimLogLevel.WARNING)  # libcosim logs every FMI Library call at its default level
    execution = libcosim.CosimExecution.from_ssp_file(str(path), step_size=round(H * NS))
    observer = CosimObserver.create_time_series()
    assert execution.add_observer(observer)
    refs = {}
    for name, variable in WATCHED:
        index = execution.slave_index_from_instance_name(name)
        vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}[variable]
        assert observer.start_time_series(index, vr, CosimVariableType.REAL)
        refs[name, variable] = index, vr
    assert execution.simulate_until(round(STOP * NS))
    assert execution.status().current_time == round(STOP * NS)
    out = {}
    for key, (index, vr) in refs.items():  # from step 1: libcosimpy trims samples by counting step number 0
        times, steps, values = observer.time_series_real_samples(index, vr, from_step=1, sample_count=n)
        out[key] = np.array(steps), np.array(times), np.array(values)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_libcosim_runs_the_ssp_like_the_pneucosim_jacobi_run(case, paper_raw, native_fmu_dir, tmp_path):
    raw = case_scenario(paper_raw, *CASES[case])
    path = ssp.export(scenario.parse(raw), tmp_path / "loop.ssp", native_fmu_dir)
    n = round(STOP / H)
    theirs = run_libcosim(path, n)

    names, ours = case_trace(raw, tmp_path / "jacobi", native_fmu_dir)
    _, gauss_seidel = case_trace(case_scenario(paper_raw, *CASES[case], algorithm="gauss-seidel"), tmp_path / "gs",
                             native_fmu_dir)
    assert len(ours) == n + 1
    for (name, variable), (steps, times, values) in theirs.items():
        assert list(steps) == list(range(1, n + 1))  # a sample after every step, the step number k
        assert list(times) == [k * round(H * NS) for k in range(1, n + 1)]  # at t_k, in integer ns
        column = names.index(f"{name}.{variable}")
        want = ours[1:, column]
        diff = float(np.max(np.abs(values - want)))
        assert diff <= TOL, f"{name}.{variable}: max |libcosim - pneucosim jacobi| = {diff:.3g} > {TOL:.3g}"
        assert np.max(np.abs(want)) > 0.1  # the loop moved
        # libcosim is Jacobi: one step of computation delay, unlike pneucosim's controller-first Gauss-Seidel
        other = float(np.max(np.abs(values - gauss_seidel[1:, column])))
        assert other > 1e3 * TOL, f"{name}.{variable}: max |libcosim - pneucosim gauss-seidel| = {other:.3g}"
    if case == "initial":  # the first sample saw y0 and r(t0): without the initial exchange u(t_1) = 0
        assert abs(theirs["controller", "u"][2][0]) > 1.0
