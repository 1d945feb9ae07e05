# The design question in 3D: from which reduced volume v on is a soft vesicle particle
# (k = kappa1/kappa2 = 1, geometry: axisymmetric; family: lowest, the lowest state over its
# prolate and, where it is convex at the pole (v >~ 0.88), oblate free shapes) fully wrapped by
# a membrane of sigma-bar = 1 at adhesion gamma-bar = 15? At v = 1 the particle is the sphere
# (full wrapping stable above gamma-bar = 5.1, docs/axisymmetric.md); at v = 0.8 full wrapping
# becomes as stable as partial only at gamma-bar = 22.4 (results/vesicle3d, 40 modes). `nlp design
# cases/design3d.yaml` bisects between them (docs/design.md).
name: design3d
description: Smallest reduced volume at which a soft (k = 1) vesicle particle is fully wrapped.
geometry: axisymmetric
particle:
  family: lowest
  stiffness_ratio: 1          # no reduced_volume: v is searched over design.reduced_volume
membrane:
  tension: 1
adhesion: 15
design:
  reduced_volume: {start: 0.8, stop: 1.0}
  tolerance: 0.005
  grid: 5                     # coarse v: 0.8, 0.85, 0.9, 0.95, 1.0
wrapping:
  f_step: 0.04
numerics:
  modes: 24
execution:
  workers: 2
