# Fig. 3: the narrow gap beside the contact region of a concave particle (v = 0.6) at first
# contact; it closes by f ~ 0.1 (see shapes.csv of the `symmetric` branch).
name: fig3
particle:
  reduced_area: [0.6]
  stiffness_ratio: [1, rigid]
membrane:
  tension: [1.0]
wrapping:
  f_step: 0.01
  f_start: 0.02
  shapes_at: [0.02, 0.05, 0.08, 0.12]
  branches: symmetric
numerics:
  modes: 40
