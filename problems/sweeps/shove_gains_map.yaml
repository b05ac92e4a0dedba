# Shove wall force (half-circle profile): opening gain x closing gain on a 40 x 40 grid,
# coloured by termination, contours of L at the end of the run.  Runs 1040 and 1064 are
# marked; run 1050 (half-ellipsoid law, a different gain unit) at its own gain values.
name: shove_gains_map
description: k_S1/tau^2 opening x closing, around run 1040
sweep:
  base: ../potvin2009/run1040.yaml
  design: grid
  inputs:
    - {path: wall_force.opening_gain, label: "k_S1/tau^2 opening (s^-2)", range: [0.0, 0.6], n: 40}
    - {path: wall_force.closing_gain, label: "k_S1/tau^2 closing (s^-2)", range: [0.0, 0.4], n: 40}
  outputs: [termination, L_end_m, Mw_end_kg, t_end_s, work_total_J]
  chunk_size: 400
  plot:
    kind: map
    output: L_end_m
    marks:
      - {label: "1040", values: {wall_force.opening_gain: 0.34, wall_force.closing_gain: 0.085}}
      - {label: "1064", values: {wall_force.opening_gain: 0.34, wall_force.closing_gain: 0.34}}
      - {label: "1050 (half-ellipsoid gains)", values: {wall_force.opening_gain: 0.18, wall_force.closing_gain: 0.036}}
