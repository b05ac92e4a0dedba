extends: base.yaml
name: run1040
description: Shove wall force, half-circle, k_S1/tau^2 = 0.34 s^-2 opening, 0.085 s^-2 closing (figures 10b, 11, 12)
wall_force:
  law: shove_half_circle
  opening_gain: 0.34
  closing_gain: 0.085
paper:
  run: "1040"
  figure: "10b, 11, 12"
  reports:
    - {quantity: termination, paper: "complete filling occurs (at closure)", value: closed}
    - {quantity: L_end_m, paper: "complete filling (L_fill = 8 m)", range: [7.5, 8.0]}
    - {quantity: Vw_before_close_0.5s_m_s, paper: "reflux ~1 m/s at the end", value: 1.0, abs_tol: 0.2}
    - {quantity: stage42_duration_s, paper: "partial-ejection 'hook' near closure", range: [0.01, 0.5]}
    - {quantity: Vw_rise_in_stage42_m_s, paper: "Vw rises during partial ejection (the hook)", range: [0.0, 5.0]}
    - {quantity: work_drag_total_J, paper: "shape + engulfment drag work 211 500 J", value: 211500, rel_tol: 0.03}
    - {quantity: work_J.thrust, paper: "thrust work 15 750 J", value: 15750, rel_tol: 0.03}
    - {quantity: ke_whale_opening_J, paper: "kinetic energy before engulfment 225 000 J", value: 225000, rel_tol: 0.001}
    - {quantity: C_total_max, paper: "total drag coefficient peaks ~2.0 at 13 s (figure 12)", value: 2.0, abs_tol: 0.5}
    - {quantity: C_total_mean, paper: "mean total drag coefficient ~1.0", value: 1.0, abs_tol: 0.3}
    - {quantity: dPdX_mean_Pa_m, paper: "internal pressure gradient ~250 Pa/m", value: 250, rel_tol: 0.5}
    - {quantity: thresholds_paper_rounding.F_BC_N, paper: "eq. 4.1 with Ac(t2) = 0.02 m^2: ~184 N", value: 184, abs_tol: 1}
    - {quantity: thresholds_paper_rounding.k_S1_s2, paper: "eq. 4.4: 2659 s^-2", value: 2659, abs_tol: 1}
    - {quantity: thresholds_paper_rounding.k_S2_s2, paper: "eq. 4.5: 25 918 s^-2", value: 25918, abs_tol: 1}
