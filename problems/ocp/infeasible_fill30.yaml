# An infeasible problem on purpose (the test of exit status 3): the cavity cannot be filled
# to 30 m by mouth closure.  `lunge-ocp solve` exits with 3 and names the violated constraint.
extends: min_energy_shove.yaml
name: infeasible_fill30
description: min_energy_shove with L_fill = 30 m (infeasible)
whale:
  fill_length_m: 30
ocp:
  solver: {mesh_check: false, max_iter: 300}
  transcription: {intervals: 60}
