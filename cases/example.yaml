# Example case: every key of the schema (nlp/case.py), with its meaning and allowed values.
# List-valued entries take a scalar, a list, or a range {start, stop, num} (linspace)
# or {start, stop, num, spacing: log} (geomspace). Reduced units: docs/model.md §1.
name: example                     # required; [A-Za-z0-9_.-]+ ; output goes to results/<name>/
description: Elastic and rigid particles of v = 0.8 at sigma-bar = 1 (cf. Fig. 2).
geometry: planar                  # planar (default: the 2D model of Yi & Gao) | axisymmetric
                                  # (3D particles of revolution wrapped from the lower pole,
                                  # docs/axisymmetric.md; particle blocks below)

particle:
  reduced_area: [0.8]             # v in (0, 1]; null = no area constraint (free shape = circle)
  stiffness_ratio: [1, rigid]     # k = kappa1/kappa2 > 0, or rigid (= inf / .inf)
  shape: free                     # free (default) | ellipse (rigid only; then aspect_ratio: q >= 1
                                  # replaces reduced_area)

# With geometry: axisymmetric the particle blocks are (a list of blocks is joined):
#   particle: {shape: sphere}
#   particle: {shape: spheroid, aspect_ratio: [0.5, 2], stiffness_ratio: rigid}
#                                 # q = polar / equatorial semi-axis in [0.1, 10]: q > 1 prolate,
#                                 # enters tip first; q < 1 oblate, enters face first (rigid only)
#   particle: {shape: vesicle, reduced_volume: [0.95, 0.9], family: lowest,
#              stiffness_ratio: [1, rigid]}
#                                 # a vesicle particle of reduced volume v = V / (4 pi a^3 / 3)
#                                 # in (0, 1], elastic (k = kappa1 / kappa2 <= 1e6) or rigid (its
#                                 # free shape frozen); family prolate | oblate (wrapped from that
#                                 # free shape) or lowest (the default: every family convex at
#                                 # its pole, one energy reference, the lowest state over them
#                                 # at each f, a family biconcave at v (the oblate, v <~ 0.88)
#                                 # seeded by continuation in v from 0.95). A rigid biconcave
#                                 # shape (family: oblate, rigid) is wrapped from a ring; an
#                                 # elastic one only with family: lowest
# Every particle has area 4 pi a^2 (a = sqrt(A / 4 pi), also units.radius_nm); energies are in
# pi kappa2. Not implemented (refused with one line): sigma-bar = 0, elastic spheroids,
# numerics.outer, numerics.ipopt, wrapping.branches. Default
# numerics.modes 40. Tables carry geometry, shape, family, aspect_ratio; v is the reduced volume.

membrane:
  tension: [1.0]                  # sigma-bar = 2 sigma a^2 / kappa2 > 0 (or units.tension_mN_per_m)

adhesion: {start: 0, stop: 10, num: 11}   # gamma-bar >= 0 for energy curves (optional, default [])

wrapping:
  f_step: 0.01                    # initial continuation step in f, (0, 0.2]
  f_start: 0.01                   # first f, (0, 0.5) (optional, default f_step)
  shapes_at: [0.2, 0.5, 0.8]      # f values in (0, 1) whose shapes are written (optional)
  branches: auto                  # auto (track symmetric and asymmetric) | symmetric (optional)

numerics:
  modes: 80                       # Fourier modes per region, integer >= 2 (the paper: 80)
  outer: tail                     # outer membrane representation: tail | paper
  # ipopt:                        # optional (planar): Ipopt options replacing the defaults
  #   tol: 1.0e-10                  # [1e-14, 1e-4] (default 1e-10); also constr_viol_tol
  #   max_iter: 150                 # [1, 100000] (default 150); also acceptable_tol, _iter

phases:                           # optional: gamma-bar grid of the (sigma, gamma) phase map
  gamma: {start: 0, stop: 20, num: 81}

# units:                          # optional: physical inputs instead of membrane.tension /
#   radius_nm: 40                 # adhesion (docs/model.md §10); a = L/(2 pi) in nm
#                                 # (axisymmetric: a = sqrt(A / 4 pi), the sphere of equal area)
#   kappa_kBT: 20                 # membrane bending rigidity kappa2 in k_BT
#   temperature_K: 298.15         # default 298.15 (the paper's sigma-bar 1.165; 310 K gives 1.121)
#   tension_mN_per_m: [0.03]      # sigma in mN/m (then leave out membrane.tension)
#   ligand_density_per_um2: 5000  # xi_L in um^-2, with bond_energy_kBT: gamma = xi_L e_RL;
#   bond_energy_kBT: 15           # or adhesion_kBT_per_nm2: [0.075] (then leave out adhesion)

execution:
  workers: 2                      # worker processes, integer >= 1 (optional; default: all cores;
                                  # nlp run --workers N overrides it)
# execution:
#   scheduler: tcp://scheduler-host:8786   # a Dask cluster (nlp[dask]); used only with
#                                          # nlp run --scheduler case (docs/cluster.md)
#                                          # tcp:// or tls:// only (Dask exchanges pickles)

# Limits, checked before any work, each refused with one line naming the key and the limit
# (sized for a 2-core / 24 GB machine; nlp/case.py MAX_*):
#   numerics.modes <= 640            (a worker needs ~120 MB + 0.45 kB * modes^2: 0.13 GB at 80,
#                                     0.31 GB at 640; one solve ~0.1 s at 80, ~7 s at 640 modes)
#   (1 - f_start) / f_step <= 5000   continuation steps per branch (f_step >= 2e-4)
#   wrapping.shapes_at: <= 5000 values
#   profiles in the sweep (reduced_area x stiffness_ratio x tension, all particle blocks) <= 5000
#   adhesion, phases.gamma: <= 20000 values each (also ligand_density x bond_energy pairs)
#   any list or range {num: ...}: <= 100000 values (sweep axes: <= 5000)
#   sigma-bar in [1e-6, 1e6], gamma-bar in [0, 1e6] (also when given through units:)
#   particle.aspect_ratio in [1, 100] (axisymmetric spheroids: [0.1, 10]);
#   execution.workers <= 256; design.grid <= 1000
#   worker processes x (120 MB + 0.45 kB * modes^2) <= 80% of the machine's memory
#   the case file: a regular file of <= 1 MB, nesting <= 32 levels, <= 1e6 values with YAML
#   aliases expanded; values echoed in messages are cut to 80 characters
# Repeated values (e.g. stiffness_ratio: [rigid, inf]) are computed and written once.
# YAML 1.2 booleans: only true/false are booleans; yes/no/on/off are words.
