# yaml-language-server: $schema=../schemas/sweep.schema.json
description: >
  A small (h, delta) sweep of the quickstart over both couplings on a 3 s horizon: 3 steps x 4
  boundary layers x 2 algorithms = 24 runs, well under a minute on 2 cores. Small delta chatters at
  large h, first with the one-step delay of Jacobi; the heatmaps draw the theoretical delta_min(h).
base: quickstart.yaml
set: {master.stop_time: 3, metrics.transient: 1}
grid:
  master.step: {logspace: [-4, -2, 3]}
  controller.delta: {logspace: [-1, 2, 4]}
  master.algorithm: [gauss-seidel, jacobi]
metric: max_abs_error_after_transient
heatmap: {x: master.step, y: controller.delta}
