extends: base.yaml
name: run1062
description: Dynamic-pressure wall force, k_DP = 1.5 (figure 9a)
wall_force:
  law: dynamic_pressure
  opening_gain: 1.5
  closing_gain: 1.5
paper:
  run: "1062"
  figure: "9a"
  reports:
    - {quantity: termination, paper: "incomplete filling by the time of mouth closure", value: closed}
    - {quantity: L_end_m, paper: "Xc - Xw ~ 6 m (rather than 8 m) by the time of mouth closure", value: 6.0, abs_tol: 0.5}
    - {quantity: Vw_first_step_m_s, paper: "a spike in engulfed water speed at t ~ 0 (eq. 4.3: Vc k_DP / 2 = 2.25 m/s)", value: 2.25, rel_tol: 0.001}
    - {quantity: Vw_at_0.1s_m_s, paper: "Vw from zero to approximately 1.3 m/s over an infinitesimal amount of time", value: 1.3, abs_tol: 0.1}
