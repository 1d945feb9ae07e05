# Fig. 2(d-f): wrapping configurations at sigma-bar = 2.
name: fig2def
particle:
  - {reduced_area: [0.6, 0.8], stiffness_ratio: [0.1, 1, rigid]}
  - {reduced_area: null, stiffness_ratio: [0.1, 1]}
membrane:
  tension: [2.0]
wrapping:
  f_step: 0.01
  shapes_at: [0.2, 0.4, 0.55, 0.6, 0.7, 0.8]
numerics:
  modes: 40
