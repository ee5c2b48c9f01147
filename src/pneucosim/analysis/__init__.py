"""What the runs mean, in two folders that import one way (studies -> theory, tests/test_layout.py):

    theory/   derived without running anything (no FMU, no fmpy, no scipy.integrate, no matplotlib):
              the δ_min(h) limit, dead time, the sampling-aware laws' bands and error constants, numerics
    studies/  over co-simulation runs and the continuous-time reference: the boundary study, the laws'
              study, design, convergence, their reports and figures
"""
