extends: base.yaml
name: constant_low
description: Constant wall force F_BC = 100 N, below the eq. 4.1 threshold (~184 N) (section 5.3)
wall_force:
  law: constant
  opening_gain: 100
  closing_gain: 100
paper:
  run: "constant, low"
  reports:
    - {quantity: termination, paper: "a low value of F_BC shows again premature buccal cavity inflation", value: full}
