# The minimum-energy problem of the optimal-control issue (problems/ocp/min_energy_shove.yaml:
# free shove gain and thrust, cavity exactly full at closure) solved for Vc(0) from 1.5 to
# 4 m/s, each solve warm-started from its neighbour: optimal energy against the speed at
# mouth opening.
name: ocp_vs_speed
description: Minimum engulfment energy against the speed at mouth opening
sweep:
  base: ../ocp/min_energy_shove.yaml
  design: grid
  inputs:
    - {path: initial.speed_m_s, label: "Vc(0) at mouth opening (m/s)", range: [1.5, 4.0], n: 26}
  outputs: [status, objective_J, thrust_work_J, engulfment_work_J, iterations, solve_s]
  warm_start: true
  plot: {kind: line, title: "Minimum-energy engulfment (min_energy_shove) against the speed at mouth opening"}
