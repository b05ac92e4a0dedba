extends: base.yaml
name: run1060
description: Compliant engulfment with the shape-drag coefficients halved (figure 8b)
drag:
  CD2: 0.45
  CD34: 0.30
paper:
  run: "1060"
  figure: "8b"
  reports:
    - {quantity: termination, paper: "the buccal cavity fills", value: full}
    - {quantity: t_end_s, relative_to: run1041, paper: "fills even sooner (than run 1041)", range: [-3.0, -0.0001]}
