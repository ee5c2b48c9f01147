# yaml-language-server: $schema=../schemas/scenario.schema.json
name: laws_implicit
description: >
  The implicit law (docs/theory.md §13) on the laws' study scenario (laws_study.yaml: the paper's plant, reference
  model am1 = am2 = bm = 4, r = sin(0.5*pi*t), 8 s, metrics after 4 s), h = 1 ms, Gauss-Seidel, b_hat from the
  lightest load (M_nominal = 30); loop_delay is filled in from the coupling (0 here). Measured (pneucosim laws
  scenarios/laws_study.yaml --steps 1e-4,1e-3, native FMUs): max |e| after the transient 7.98e-3 mm, 2.20x the boundary layer at its measured delta_min(1 ms) = 4.45 (3.62e-3 mm): the implicit law is that boundary layer with delta = h*b_hat*K, about 2x delta_min, so it gains no accuracy; what it removes is the tuning (no delta). No chattering, TV(u) 31.2/s (1.00x the layer at 1.2 delta_min), max |S| 0.0206.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 8}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: implicit, M_nominal: 30, gain_nominal: 13.59, estimator_gain: 0.1, am1: 4, am2: 4, bm: 4}}
  plant: {fmu: PneumaticCylinder, parameters: {}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-2, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 4.0}
