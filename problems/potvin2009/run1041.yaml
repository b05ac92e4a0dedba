extends: base.yaml
name: run1041
description: Compliant engulfment (F_BC = 0), T + Fext = 2000 N opening, 0 N closing (figure 8a)
wall_force:
  law: compliant
paper:
  run: "1041"
  figure: "8a"
  reports:
    - {quantity: termination, paper: "terminates because maximum extension of the VGB occurs", value: full}
    - {quantity: t_end_s, paper: "terminates at t ~ 13-14 s (3-4 s after opening)", value: 3.0, abs_tol: 0.3}
    - {quantity: Mw_end_kg, paper: "all 40 000 kg of engulfed mass", value: 40000, abs_tol: 2000}
