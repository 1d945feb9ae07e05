# 3D analogue of the paper's Fig. 5: elastic vesicle particles (area 4 pi a^2, reduced volume v,
# bending rigidity kappa1 = k kappa2) wrapped from the lower pole of their free shapes
# (geometry: axisymmetric, nlp/elastic3d.py, docs/axisymmetric.md). family: lowest follows every
# free-shape family convex at its pole (prolate and oblate at v = 0.95; the oblate one is
# biconcave at 0.8 and 0.65) on one energy reference and keeps the lowest state at each f
# (nlp/families3d.py; branches are named family:branch). k = rigid is the frozen free shape of
# least bending among them (nlp/axisym.py). Energies in pi kappa2; onset of wrapping
# 4 (a c)^2 k / (k + 1), c the free shape's curvature at its pole.
name: vesicle3d
geometry: axisymmetric
particle:
  reduced_volume: [0.95, 0.8, 0.65]
  stiffness_ratio: [0.1, 1, 5, rigid]
  family: lowest
membrane:
  tension: [0.5, 1, 2]
adhesion: [4, 8, 12]
wrapping:
  f_step: 0.04                  # 0.02 doubles the run time
  shapes_at: [0.3, 0.7]
numerics:
  modes: 40
phases:
  gamma: {start: 0, stop: 30, num: 61}
execution:
  workers: 2
