extends: base.yaml
name: run1064
description: Shove wall force, half-circle profile, k_S1/tau^2 = 0.34 s^-2 throughout (figure 10a)
wall_force:
  law: shove_half_circle
  opening_gain: 0.34
  closing_gain: 0.34
paper:
  run: "1064"
  figure: "10a"
  reports:
    - {quantity: termination, paper: "engulfment runs to closure", value: closed}
    - {quantity: Mw_drop_kg, paper: "ejects ~7000 kg in stage 3", value: 7000, range: [5000, 20000]}
