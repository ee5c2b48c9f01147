# yaml-language-server: $schema=../schemas/scenario.schema.json
name: paper_fig6_experiment
description: >
  Fig. 6 of the paper (the experiment of Sec. 5): delta = 2, p = 500, c1 = 2, reference model
  am1 = 64, am2 = 16, bm = 64, a 50 mm step forward at t = 0 and back at t = 3 s, load
  30 kg forward (0-3 s), 100 kg backward (3-6 s), switched by an event at t = 3 s. The load is the whole mass here
  (M0 = load, M1 = 0). The paper reports on its rig a dynamic error <= 2 mm and a static error of
  about 0.2 mm. In this model the 50 mm steps make w large (|bm*r| = 3200), b*K peaks near 6e5 and
  delta = 2 needs h < 6e-6 s to stay inside the sampled stability limit, so the scenario uses
  h = 5e-6 s (1.2e6 steps, about 40 s). The model gives max |e| = 0.004 mm (max_abs_error, measured),
  far below the rig's 2 mm: the hardware's error budget (valve dynamics, 10 um sensor resolution,
  a sampling interval far longer than 5 us) is not in the model.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 5.0e-6, start_time: 0, stop_time: 6}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 2.0, p: 500, c1: 2, am1: 64, am2: 16, bm: 64}}
  plant: {fmu: PneumaticCylinder, parameters: {M0: 30, M1: 0}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: pulse, low: 0, high: 50, width: 3, period: 6}}
events: [{time: 3.0, set: {plant.M0: 100}}]
output: {interval: 1.0e-3, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 0.5}
