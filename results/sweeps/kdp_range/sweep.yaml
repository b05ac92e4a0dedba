# Dynamic-pressure wall force, k_DP from 0.5 to 2.5 (same gain opening and closing):
# Potvin et al. (2009) §5.4 — premature filling below about 1, incomplete filling
# between 1 and 2, over-draining above 2 — as one picture.
name: kdp_range
description: k_DP from 0.5 to 2.5 around run 1062 (dynamic pressure)
sweep:
  base: ../potvin2009/run1062.yaml
  design: grid
  inputs:
    - path: wall_force.opening_gain
      also: [wall_force.closing_gain]
      label: k_DP
      range: [0.5, 2.5]
      n: 201
  outputs: [termination, L_end_m, Mw_end_kg, t_end_s, work_engulfment_drag_J, work_total_J]
  chunk_size: 100
  plot: {title: "Dynamic-pressure wall force: k_DP from 0.5 to 2.5 (Potvin et al. 2009, §5.4)"}
