# yaml-language-server: $schema=../schemas/scenario.schema.json
name: laws_unknown_load
description: >
  The laws' study scenario (laws_study.yaml) with the experiment's unknown load (paper Sec. 5): the whole
  mass is the load (M1 = 0), 30 kg until t = 3 s, then 100 kg; the controllers are not told (b_hat stays
  from 30 kg: M_nominal = 30, rho = b/b_hat drops from 1 to 0.3 at the switch). Metrics after 4 s. Measured
  (pneucosim laws scenarios/laws_unknown_load.yaml --steps 1e-4,1e-3; docs/theory.md §13): the equivalent law does
  not chatter, max |e| 0.0045-0.013x the boundary layer at delta_min at 1 ms, order 1.98-1.99, but max |S| is
  0.55-0.89x: the friction kick at the velocity reversals (h*150/100 per step) dominates S, and even with b_hat
  told the load and lambda = 1 it stays 0.21-0.29x.
master: {algorithm: gauss-seidel, order: [controller, plant], step: 1.0e-3, start_time: 0, stop_time: 8}
fmus:
  controller: {fmu: SlidingModeController, parameters: {law: sat, delta: 25, am1: 4, am2: 4, bm: 4}}
  plant: {fmu: PneumaticCylinder, parameters: {M0: 30, M1: 0}}
connections: [[plant.y, controller.y], [plant.v, controller.v], [controller.u, plant.u]]
signals: {controller.r: {type: sine, amplitude: 1, frequency: 0.25}}
events: [{time: 3.0, set: {plant.M0: 100}}]
output: {interval: 1.0e-2, variables: [plant.y, plant.v, controller.ym, controller.e, controller.u, controller.S]}
metrics: {transient: 4.0}
