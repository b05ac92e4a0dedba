# The headline problem with the wall force itself as the control: F_BC(t) ∈ [0, 200 kN].
# With a free force the optimiser may push the first, tiny slugs at the whale's speed
# and seal the mouth (the "plug"), see results/ocp/REPORT.md.
extends: min_energy_shove.yaml
name: min_energy_force
description: Minimum-energy engulfment with a free wall force F_BC(t) and free thrust
wall_force:
  law: constant
ocp:
  description: >-
    min ∫(T+Fext)·Vc dt + ∫F_BC·Vc dt over F_BC(t) ∈ [0, 200 kN] and T+Fext ∈ [0, 20 kN],
    subject to Vw ≤ Vc, L ≤ 8 m, L(t_close) = 8 m.
  controls:
    wall:
      parametrisation: force
      bounds: {opening: [0, 200000], closing: [0, 200000]}     # N
