# yaml-language-server: $schema=../schemas/scenario.schema.json
name: laws_study
description: >
  The scenario of the sampling-aware laws' study (pneucosim laws, docs/theory.md §13): the paper's
  plant and bounds (Sec. 4), a slower reference model am1 = am2 = bm = 4 (critically damped,
  omega_n = 2 rad/s), r = sin(0.5*pi*t), 8 s, metrics after the 4 s transient. The law and delta are
  set by the study; law sat with delta = 25 here.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 8}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 25, am1: 4, am2: 4, bm: 4}}
  plant: {fmu: PneumaticCylinder, parameters: {}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-2, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 4.0}
