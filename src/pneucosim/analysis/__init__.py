"""Studies over runs: the δ_min(h) theory, the observed boundary and its study, the continuous-time
reference and the convergence order."""
