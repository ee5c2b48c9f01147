# yaml-language-server: $schema=../schemas/scenario.schema.json
name: boundary_paper
description: >
  The window of the delta_min(h) study (pneucosim boundary): the paper's loop (Sec. 4 parameters,
  r = sin(0.5*pi*t), boundary-layer law) from t = 2.0 s to 2.6 s. It starts on the reference model's
  periodic orbit, ym0 = Im(H*exp(i*w*t0)) and vm0 = Im(i*w*H*exp(i*w*t0)) with
  H = bm/(am1 - w^2 + i*am2*w), w = pi/2, t0 = 2 (tests/test_scenario.py checks these numbers), and
  the plant on it too (y0 = ym0, v0 = vm0), so there is no start-up transient. The window holds the
  descending y = 0 crossing at t = 2.247 s, where M = M0 = 30 is smallest and b*K peaks: the instant
  that sets delta_min (docs/theory.md). Six times cheaper than the quickstart's [0, 3] s window and
  the same boundary. delta here is only the starting value; the study varies it.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-4, start_time: 2.0, stop_time: 2.6}
fmus:
  controller:
    fmu: SlidingModeController
    parameters: {law: sat, delta: 1.0, ym0: 0.36408470731519615, vm0: -1.4001923912969187}
  plant:
    fmu: PneumaticCylinder
    parameters: {y0: 0.36408470731519615, v0: -1.4001923912969187}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-3, variables: [plant.y, controller.ym, controller.e, controller.u, controller.S], envelope: [controller.S]}
metrics: {transient: 0.1}
