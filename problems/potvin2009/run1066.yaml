extends: base.yaml
name: run1066
description: Dynamic-pressure wall force, k_DP = 2.0, on a 500 kg suction buffer (figure 9b)
wall_force:
  law: dynamic_pressure
  opening_gain: 2.0
  closing_gain: 2.0
initial:
  buffer_mass_kg: 500
paper:
  run: "1066"
  figure: "9b"
  reports:
    - {quantity: termination, paper: "incomplete filling still occurs", value: closed}
    - {quantity: L_end_m, paper: "incomplete filling (L < L_fill)", range: [0.0, 7.5]}
    - {quantity: Vw_first_step_m_s, paper: "the buffer removes the spike anomaly", range: [0.0, 0.5]}
