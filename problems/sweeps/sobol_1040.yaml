# Sobol indices of L at the end and of the total work (thrust + shape drag + engulfment
# drag) around run 1040, each input +-20 % of its value in run 1040.
# Saltelli/Sobol sample of N = 1024: N (D + 2) = 9216 lunges.
name: sobol_1040
description: Sobol indices around run 1040 (shove, half-circle), inputs +-20 %
sweep:
  base: ../potvin2009/run1040.yaml
  design: sobol
  samples: 1024
  seed: 1040
  inputs:
    - {path: drag.CD2, relative: 0.2}
    - {path: drag.CD34, relative: 0.2}
    - {path: thrust.opening_N, label: "T+Fext opening", relative: 0.2}
    - {path: initial.speed_m_s, label: "Vc(0)", relative: 0.2}
    - {path: wall_force.opening_gain, label: "k_S1 opening", relative: 0.2}
    - {path: wall_force.closing_gain, label: "k_S1 closing", relative: 0.2}
    - {path: whale.mass_kg, label: Mc, relative: 0.2}
  outputs: [termination, L_end_m, work_total_J]
  chunk_size: 5000
  sobol: {bootstrap: 1000, confidence: 0.95}
