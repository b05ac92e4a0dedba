extends: base.yaml
name: constant_high
description: Constant wall force F_BC = 500 N, above the eq. 4.1 threshold (~184 N) (section 5.3)
wall_force:
  law: constant
  opening_gain: 500
  closing_gain: 500
paper:
  run: "constant, high"
  reports:
    - {quantity: termination, paper: "beyond ~184 N over-draining always occurs", value: overdrained}
