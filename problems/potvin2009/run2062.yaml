extends: base.yaml
name: run2062
description: Compliant engulfment with extreme shape drag, CD2 = CD34 = 2.5 (figure 8d)
drag:
  CD2: 2.5
  CD34: 2.5
paper:
  run: "2062"
  figure: "8d"
  reports:
    - {quantity: termination, paper: "premature filling", value: full}
    - {quantity: t_end_s, relative_to: run1041, paper: "premature filling has been delayed by approximately 1 s", value: 1.0, abs_tol: 0.4}
