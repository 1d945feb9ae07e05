# Fig. 2(c): no area constraint (the paper's ref. [21]); profiles stay symmetric.
name: fig2c
particle:
  reduced_area: [null]
  stiffness_ratio: [0.1, 1, 10]
membrane:
  tension: [1.0]
wrapping:
  f_step: 0.01
  shapes_at: [0.2, 0.5, 0.8]
numerics:
  modes: 40
