# Fig. 2(a-b): elastic energy profiles at sigma-bar = 1 for v = 0.6 and 0.8, k = 0.1 and 1
# (and rigid for comparison); asymmetric segments bold, full wrapping marked.
name: fig2ab
particle:
  reduced_area: [0.6, 0.8]
  stiffness_ratio: [0.1, 1, rigid]
membrane:
  tension: [1.0]
wrapping:
  f_step: 0.01
  shapes_at: [0.2, 0.5, 0.6, 0.8]
numerics:
  modes: 40
