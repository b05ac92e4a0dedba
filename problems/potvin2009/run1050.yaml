extends: base.yaml
name: run1050
description: Shove wall force, half-ellipsoid, k_S2/tau^2 = 0.18 s^-2 opening, 0.036 s^-2 closing (figure 10c)
wall_force:
  law: shove_half_ellipsoid
  opening_gain: 0.18
  closing_gain: 0.036
paper:
  run: "1050"
  figure: "10c"
  reports:
    - {quantity: termination, paper: "similar results (to 1040)", value: closed}
    - {quantity: L_end_m, paper: "complete filling, like 1040", range: [7.5, 8.0]}
    - {quantity: Vw_end_m_s, paper: "reflux ~1.1 m/s at closure, like 1040", value: 1.1, abs_tol: 0.2}
