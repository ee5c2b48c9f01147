# yaml-language-server: $schema=../schemas/scenario.schema.json
name: rig_step_baseline
description: >
  The study scenario of the rig (pneucosim valves, pneucosim boundary), baseline valve class: f_v = 30.0 Hz,
  C = 1.0e-8 m3/(s.Pa), dp_band = 20000.0 Pa. The experiment of Figs. 6 and 7 on the PneumaticRig: the
  paper's controller and constants unchanged (Sec. 4: q1 = 0.005, q2 = 0.1, ff = 4, fp = 0.5,
  fs = 1000, p = 500, c1 = 2; am1 = 64, am2 = 16, bm = 64), a 50 mm step forward at t = 0 and back at
  t = 3 s, 30 kg forward and 100 kg back (an event at 3 s). Ideal sensors and no D/A converter, so
  that the valve and the sampling are the only limits (rig_fig6.yaml has the rig's converters).
  The study varies delta and h; delta and h here are only starting values. No shipped run reaches
  the travel ends (the piston stays within 75..175 mm of the 300 mm stroke).
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 6}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 7000, p: 500, c1: 2, am1: 64, am2: 16, bm: 64}}
  plant: {fmu: PneumaticRig, parameters: {M0: 30, f_v: 30.0, C_valve: 1.0e-8, dp_band: 20000.0}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: pulse, low: 0, high: 50, width: 3, period: 6}}
events: [{time: 3.0, set: {plant.M0: 100}}]
output: {interval: 1.0e-3, variables: [plant.y, plant.v, plant.p1, plant.p2, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 0.5}
