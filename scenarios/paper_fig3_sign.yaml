# yaml-language-server: $schema=../schemas/scenario.schema.json
name: paper_fig3_sign
description: >
  Fig. 3 of the paper: the discontinuous law u = -(1/q1)*sign(S)*w of Theorem 3.1, sampled at
  h = 0.1 ms. The paper reports good tracking with a discontinuous input. Sampled, sign(S) switches
  between about +-4e4 (w/q1) on nearly every step (chattering: true, s_sign_change_rate ~ 1). y
  follows ym, but the error is set by the sampling: max |e| after the transient is about 0.15 at
  h = 1e-4 s and 0.012 at h = 1e-5 s (measured), i.e. roughly proportional to h.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-4, start_time: 0, stop_time: 15}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sign, delta: 1.0}}
  plant: {fmu: PneumaticCylinder}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
output: {interval: 1.0e-3, variables: [plant.y, controller.ym, controller.e, controller.u, controller.S], envelope: [controller.u, controller.S]}
metrics: {transient: 4.0}
