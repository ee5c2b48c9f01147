# yaml-language-server: $schema=../schemas/scenario.schema.json
name: rig_fig7
description: >
  Fig. 7 of the paper on the rig (PneumaticRig, baseline valves: 30 Hz, 1 dm3/(s.bar), 20 kPa) at
  h = 1 ms, a rate an 80486 could run: the paper's controller and Sec. 4 constants unchanged, 50 mm
  steps, 100 kg forward (0-3 s), 30 kg back (3-6 s), with the rig's converters: two 12-bit D/A converters on the pressure commands, the
  10 um scale (y_quantum = 0.01 mm) and the velocity as the backward difference of the measured y.
  The rig needs delta above about 6000 mm/s here (pneucosim valves: the valve, not h, sets it), so
  delta = 6600 (1.2 x the measured delta_min at 1 ms). The friction then leaves a static error of
  several mm (delta*F_c/(kappa*K*c1)), far above the paper's 0.2 mm: docs/studies.md answers which
  changes reach the rig's reported errors.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 6}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 6600, p: 500, c1: 2, am1: 64, am2: 16, bm: 64}}
  plant: {fmu: PneumaticRig, parameters: {M0: 100, dac_bits: 12, y_quantum: 0.01, v_from_y: true}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: pulse, low: 0, high: 50, width: 3, period: 6}}
events: [{time: 3.0, set: {plant.M0: 30}}]
output: {interval: 1.0e-3, variables: [plant.y, plant.v, plant.p1, plant.p2, plant.opening1, plant.opening2, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 0.5}
