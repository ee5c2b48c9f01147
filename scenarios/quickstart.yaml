# yaml-language-server: $schema=../schemas/scenario.schema.json
name: quickstart
description: >
  The paper's simulation (Sec. 4) with the boundary-layer law (Theorem 3.2), sampled at h = 1 ms.
  delta = 25 is well above the sampling limit at this h (delta_min ≈ 6: 6.1 from the time-varying
  model, `pneucosim design scenarios/quickstart.yaml --steps 1e-3 --algorithm gauss-seidel`; the
  frozen-coefficient bound is 6.9, docs/theory.md), so S stays in the layer, u is smooth and y
  tracks ym closely. Runs in a few seconds.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 15}
fmus:
  controller: {fmu: SlidingModeController, parameters: {delta: 25, law: sat}}
  plant: {fmu: PneumaticCylinder, parameters: {friction_stribeck: -250}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-2, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 4.0}
