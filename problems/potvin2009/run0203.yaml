extends: base.yaml
name: run0203
description: Pre-engulfment acceleration, 10 s from 1.2 m/s with the mouth shut (figure 7)
phases: [pre_engulfment]
initial:
  speed_m_s: 1.2
pre_engulfment:
  duration_s: 10
thrust:
  pre_engulfment:
    start_s: [0.0, 3.33]
    force_N: [1350, 13500]
paper:
  run: "0203"
  figure: "7"
  reports:
    - {quantity: work_J.thrust, paper: "input of 196 830 J contributed (mainly) by thrust", value: 196830, rel_tol: 0.01}
    - {quantity: work_J.shape_drag, paper: "14 424 J of drag loss", value: 14424, rel_tol: 0.01}
    - {quantity: ke_gain_J, paper: "a 181 562 J gain of (whale) kinetic energy", value: 181562, rel_tol: 0.01}
    - {quantity: Vc_end_m_s, paper: "speed at mouth opening (t = 10 s, figure 7)", value: 2.95, abs_tol: 0.02}
