# yaml-language-server: $schema=../schemas/sweep.schema.json
description: >
  The paper's Sec. 5 remark as a map: the quickstart's loop over the communication step h from 10 us
  to 10 ms and the boundary layer delta from 0.01 to 1000, with both couplings (gauss-seidel, no
  delay; jacobi, one step of delay), on a 3 s horizon whose window after the 1 s transient holds one
  zero crossing of y (near t = 2.2 s). The chattering region (S changes sign in bursts) lies below a
  line delta_min proportional to h, higher for jacobi; the heatmaps draw the theoretical delta_min(h)
  (theory.py) over the observed map. 10 x 11 x 2 = 220 runs, about 7 minutes on 2 cores.
base: quickstart.yaml
set: {master.stop_time: 3, metrics.transient: 1}
grid:
  master.step: {logspace: [-5, -2, 10]}
  controller.delta: {logspace: [-2, 3, 11]}
  master.algorithm: [gauss-seidel, jacobi]
metric: s_burst_sign_changes
heatmap: {x: master.step, y: controller.delta}
