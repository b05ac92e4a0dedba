extends: base.yaml
name: run1061
description: Compliant engulfment with T + Fext = 0 in both stages (figure 8c)
thrust:
  opening_N: 0
  closing_N: 0
paper:
  run: "1061"
  figure: "8c"
  reports:
    - {quantity: termination, paper: "synchronising filling with closure by reducing thrust was unsuccessful", value: full}
    - {quantity: t_end_s, paper: "still fills early, well before closure (t_close = 5.87 s)", range: [0.0, 5.0]}
