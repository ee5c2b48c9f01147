# yaml-language-server: $schema=../schemas/scenario.schema.json
name: laws_equivalent
description: >
  The equivalent law (docs/theory.md §13) on the laws' study scenario (laws_study.yaml: the paper's plant, reference
  model am1 = am2 = bm = 4, r = sin(0.5*pi*t), 8 s, metrics after 4 s), h = 1 ms, Gauss-Seidel, b_hat from the
  lightest load (M_nominal = 30); loop_delay is filled in from the coupling (0 here). Measured (pneucosim laws
  scenarios/laws_study.yaml --steps 1e-4,1e-3, native FMUs): max |e| after the transient 9.09e-5 mm, 0.025x the boundary layer at its measured delta_min(1 ms) = 4.45 (3.62e-3 mm), order 2.00 in h (1.0e-6 mm at 0.1 ms); no chattering, TV(u) 31.7/s (1.01x the layer at 1.2 delta_min), max |S| 1.06e-3 (0.11x). With the rig's 10 um position sensor (plant.y_quantum=0.01) the error is 5.5e-3 mm: the sensor, not the sampling, then limits it.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 8}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: equivalent, M_nominal: 30, gain_nominal: 13.59, estimator_gain: 0.1, am1: 4, am2: 4, bm: 4}}
  plant: {fmu: PneumaticCylinder, parameters: {}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-2, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 4.0}
