extends: base.yaml
name: overdrain_kdp2.1
description: Dynamic-pressure wall force above the eq. 4.2 bound, k_DP = 2.1 (section 5.4)
wall_force:
  law: dynamic_pressure
  opening_gain: 2.1
  closing_gain: 2.1
paper:
  run: "k_DP > 2"
  reports:
    - {quantity: termination, paper: "simulations showed over-draining to occur whenever k_DP > 2", value: overdrained}
