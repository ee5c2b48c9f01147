"""The co-simulation of one scenario: the master loop and its observers (signals, events, recorder,
metrics), the time grid, the runner and the results folder."""
