"""Studies over co-simulation runs and the continuous-time reference: the boundary study, the laws' study,
design, convergence, their reports and figures."""
