"""FMI 2.0 over fmpy: model descriptions, instances, the system plan, building the built-in FMUs,
binaries for non-Python hosts and the SSP export."""
