# yaml-language-server: $schema=../schemas/scenario.schema.json
name: paper_fig4_boundary
description: >
  Fig. 4 of the paper: the boundary-layer law of Theorem 3.2 with delta = 0.005, which the paper
  reports as chatter-free. Sampled with zero-order hold and no delay, a layer this thin stays
  chatter-free only while the gain inside it, g = b*K/delta (b = 13.59/M, K = w/q1), satisfies
  g*h < 2; along this trajectory b*K peaks near 1.37e4 (at the y = 0 crossings, M = 30), so
  delta = 0.005 needs h < 2*0.005/1.37e4 = 7.3e-7 s. This scenario uses h = 5e-7 s and a 2.5 s
  horizon that contains one y = 0 crossing after the transient (5e6 steps, a few minutes).
  At h = 1e-6 the same delta chatters (try --set master.step=1e-6).
master: {algorithm: gauss-seidel, order: [controller, plant], step: 5.0e-7, start_time: 0, stop_time: 2.5}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 0.005}}
  plant: {fmu: PneumaticCylinder}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-3, variables: [plant.y, controller.ym, controller.e, controller.u, controller.S], envelope: [controller.u, controller.S]}
metrics: {transient: 1.0}
