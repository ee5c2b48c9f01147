/* Whole-array loops over the physics and signal formulas of fmu_src/c (the C restatement of
 * fmu_src/*.py that the native FMUs are built from, equal to the Python bit for bit,
 * tests/test_native_physics.py): the master-side signals of a block of steps (config/signals.py,
 * make_block_signal), the perfect-tracking samples of the time-varying model
 * (analysis/theory/theory.py, samples) and the reference orbit of the rig theory's worst instant
 * (analysis/theory/rig.py, worst_instant) with its friction's describing function (friction_damping). toolchain.py compiles this file with fmu_src/c on the
 * include path and -ffp-contract=off. Each function returns 0, or the py_error of the first sample
 * whose formula Python would raise on; the caller then runs its Python loop, which raises it.
 * Plain C, no Python headers.
 */
#include <stddef.h>
#include <string.h>

#include "pymath.c"
#include "cylinder.c"
#include "smc.c"
#include "rig.c"
#include "signal_math.c"

/* out[i] = the signal at ts[i]. kind: PC_KIND_*; par: sine (amplitude, omega, phase, offset), step
 * (time, before, after), pulse (low, high, period, width, start), table (interpolation) with the n_points
 * times and values. */
int pc_signal_block(int kind, const double *par, const double *times, const double *values, size_t n_points,
                    const double *ts, size_t n, double *out)
{
    py_error err = PY_OK;
    size_t i;
    switch (kind) {
    case PC_KIND_SINE:
        for (i = 0; i < n; i++)
            out[i] = pc_sine(ts[i], par[0], par[1], par[2], par[3], &err);
        break;
    case PC_KIND_STEP:
        for (i = 0; i < n; i++)
            out[i] = pc_step(ts[i], par[0], par[1], par[2]);
        break;
    case PC_KIND_PULSE:
        for (i = 0; i < n; i++)
            out[i] = pc_pulse(ts[i], par[0], par[1], par[2], par[3], par[4], &err);
        break;
    case PC_KIND_TABLE:
        for (i = 0; i < n; i++)
            out[i] = pc_table(ts[i], times, values, n_points, (int) par[0], &err);
        break;
    default:
        return -1;
    }
    return (int) err;
}

/* theory.samples for the rows a .. b - 1 of one parameter piece: plant (the 7 CylinderParams), controller
 * (the 17 ControllerParams, law as a double), phi its transition matrix for h. t and r: the times and
 * reference values of rows base, base + 1, ...; column j of a row (t, ym, vm, r, bK, c1, sigma, w, q2ff)
 * goes to out[dest[j] * stride + k], or nowhere when dest[j] < 0; *ym and *vm: the reference model's
 * state at row a, advanced to row b. The same operations in the same order as samples and
 * equivalent_surface. */
int pc_samples(const double *plant, const double *controller, const double *phi, const double *t, const double *r,
               size_t base, size_t a, size_t b, const long *dest, size_t stride, double *ym_io, double *vm_io,
               double *out)
{
    pc_cylinder_params p = {plant[0], plant[1], plant[2], plant[3], plant[4], plant[5], plant[6]};
    const double *x = controller;
    pc_controller_params c = {x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], (int) x[11],
                              x[12], x[13], x[14], x[15], x[16]};
    double ym = *ym_io, vm = *vm_io, q2ff = c.q2 * c.ff;
    py_error err = PY_OK;
    for (size_t k = a; k < b && err == PY_OK; k++) {
        double tk = t[k - base], rk = r[k - base];
        double w = pc_bound(ym, vm, rk, ym, vm, 0.0, &c);
        double M = pc_mass(ym, &p, &err);
        double bK = py_div(py_div(p.gain, M, &err) * w, c.q1, &err);
        double u_eq = py_div(M * (-c.am1 * ym - c.am2 * vm + c.bm * rk) + pc_friction(M, vm, &p, &err), p.gain, &err)
                      - pc_disturbance(tk, ym, &p, &err);
        double sigma = py_div(-c.q1 * u_eq, w, &err);
        double row[9] = {tk, ym, vm, rk, bK, c.c1, sigma, w, q2ff};
        for (int j = 0; j < 9; j++)
            if (dest[j] >= 0)
                out[(size_t) dest[j] * stride + k] = row[j];
        pc_reference_step(&ym, &vm, rk, phi, c.am1, c.bm, &err);
    }
    *ym_io = ym, *vm_io = vm;
    return (int) err;
}

/* The reference model's orbit over n steps with r[k] held over step k: (ym, vm) before step k to
 * ym_out[k], vm_out[k]; *ym_io, *vm_io the state before the first step, advanced past the last. The same
 * operations as rig.worst_instant's loop (smc.reference_step). */
int pc_reference_orbit(const double *phi, double am1, double bm, const double *r, size_t n, double *ym_io,
                       double *vm_io, double *ym_out, double *vm_out)
{
    double ym = *ym_io, vm = *vm_io;
    py_error err = PY_OK;
    for (size_t k = 0; k < n && err == PY_OK; k++) {
        ym_out[k] = ym, vm_out[k] = vm;
        pc_reference_step(&ym, &vm, r[k], phi, am1, bm, &err);
    }
    *ym_io = ym, *vm_io = vm;
    return (int) err;
}

/* rig.friction_damping's force at each velocity: out[i] = LuGre's friction at v[i] with the bristles at
 * their steady state z = copysign(g(v), v)/sigma0, less its viscous sigma2 * v. plant: the n_plant
 * RigParams, refused (-1) unless they are pc_rig_params' fields. */
int pc_steady_friction_block(const double *plant, size_t n_plant, const double *v, size_t n, double *out)
{
    pc_rig_params p;
    if (n_plant * sizeof(double) != sizeof p)
        return -1;
    memcpy(&p, plant, sizeof p);
    py_error err = PY_OK;
    for (size_t i = 0; i < n && err == PY_OK; i++) {
        double g = p.F_c + (p.F_s - p.F_c) * pc_rig_stribeck(v[i], &p, &err), dz;
        out[i] = pc_rig_lugre(v[i], py_div(copysign(g, v[i]), p.sigma0, &err), &p, &dz, &err) - p.sigma2 * v[i];
    }
    return (int) err;
}
