"""The theory: what the sampled loop does, derived without running it (no FMU, no fmpy, no
scipy.integrate, no matplotlib): the boundary-layer limit, dead time, the sampling-aware laws, numerics."""
