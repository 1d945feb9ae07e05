"""The onset of wrapping: gamma_eq at f -> 0+, exact and independent of any f grid.

Energies in kappa2/a, lengths in a, adhesion gamma-bar in kappa2/a^2 (as gamma_eq). The state
whose contact (length l = 2 pi f) is centred at arclength ``center`` of the free contour:

* Rigid particle. The membrane in contact follows the particle's curvature kappa = kappa(s_c),
  so it bends by (1/2) kappa^2 l = pi kappa^2 f. Everything else is of higher order: the
  tension term sigma/2 (l - x_r) is O(kappa^2 l^3); the contact edges' angles differ from the
  far field by O(kappa l), and a free membrane bent by a small angle a costs
  4 sqrt(2 sigma) sin^2(a/4) + ... = O(a^2) = O(f^2) (the same for the Fourier segment next to
  it). So dE_el/df -> pi kappa^2 and the onset is gamma(0+) = kappa(s_c)^2 at every sigma-bar
  (the circle: 1; check: the circle's closed form dE_el = 8 sqrt(2 sigma) sin^2(pi f / 4) +
  pi f + sigma (pi f - sin pi f) has slope pi at f = 0).
* Elastic particle (v < 1, or no area constraint). The contact region may bend to a curvature
  c other than the free shape's: its energy is (k + 1)/2 c^2 l, the particle's own bending
  there was k/2 kappa^2 l, and the turning kappa l - c l it gives up is taken by the rest of
  the contour at the first-order cost k kappa (kappa - c) l (the free shape is stationary, so
  the rest's response costs what the linearised change of the segment's own bending saves).
  Minimising (k + 1)/2 c^2 - k/2 kappa^2 + k kappa (kappa - c) over c gives c = k kappa / (k + 1)
  (the bending moment k kappa = (k + 1) c is continuous across the contact edge) and
  dE_el = pi f kappa^2 k / (k + 1) + O(f^2): the onset is kappa^2 k / (k + 1), tending to the
  rigid kappa^2 as k -> inf; the membrane's tension again enters at higher order. v = 1 cannot
  deform (the area constraint admits only the circle): 1, as rigid.

The first contact point: a flat membrane first touches the contour where the contour lies
entirely on one side of its tangent (a supporting point). The middle of a concave flat side
(v = 0.8 and below) is not one: the flat membrane touches the two lobes beside it, the state
centred at s = pi/2 spans the dip with a finite dE_el at f -> 0, and it is no onset.
:func:`onset_gamma` gives NaN for such a ``center``; ``center=None`` takes the supporting point of
the smallest onset (the flat side's middle for a convex shape, the lobe for a concave one).

:func:`onset_gamma_numeric` checks all this by solving the state at a few tiny f, warm-started,
and Richardson-extrapolating gamma_eq to f = 0 (tests/test_onset.py).
"""

from __future__ import annotations

import math

import numpy as np

from .free_shape import FreeShape, contour_from_tangent
from .numerics import Numerics
from .particle import Particle
from .state import shape_of, solve_state
from .validation import check_tension

__all__ = ["first_contact", "onset_gamma", "onset_gamma_numeric", "supporting"]

#: Contour samples of the support test, and the tolerance (a) of a point lying on the tangent
#: (a lobe's double tangent touches the other lobe; the dip of v = 0.8 is 2e-3 deep).
SUPPORT_SAMPLES = 4001
SUPPORT_TOL = 1e-6
#: Wrapping degrees of the numerical check (halving: Richardson to O(f^3)).
CHECK_F = (4e-4, 2e-4, 1e-4)


def _round(particle: Particle) -> bool:
    return particle.circular or (particle.reduced_area is None and particle.aspect_ratio is None)


def _factor(particle: Particle) -> float:
    """k / (k + 1) for a deformable particle, 1 for a rigid one or the v = 1 circle."""
    if particle.rigid or particle.circular:
        return 1.0
    k = particle.stiffness_ratio
    return k / (k + 1.0)


def first_contact(particle: Particle) -> float:
    """Arclength in [0, pi/2] of the supporting point of smallest curvature squared (the free
    contour is 2-fold symmetric): where the onset is lowest."""
    shape = shape_of(particle)
    if len(shape.coeffs) == 0:
        return math.pi / 2.0
    s = np.linspace(0.0, math.pi / 2.0, 1025)
    ok = supporting(shape, s)
    k2 = np.where(ok, shape.curvature(s) ** 2, np.inf)
    i = int(np.argmin(k2))
    if i + 1 < len(s) and not ok[i + 1]:
        return _lobe(shape, s[i], s[i + 1])      # at the end of the supporting set: the lobe
    lo, hi = s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)]
    best = _golden(lambda x: float(shape.curvature(np.array([x]))[0] ** 2), lo, hi)
    for point in (0.0, math.pi / 2.0):          # the symmetric points, exactly
        if abs(best - point) < 1e-6:
            return point
    return best


def supporting(shape: FreeShape, s: np.ndarray) -> np.ndarray:
    """True where the contour lies on one side of its tangent at arclength s (a flat membrane
    can touch it there first)."""
    s = np.mod(np.atleast_1d(np.asarray(s, dtype=float)), 2.0 * math.pi)
    xy = contour_from_tangent(shape.tangent, SUPPORT_SAMPLES)[:-1]
    t = np.linspace(0.0, 2.0 * math.pi, SUPPORT_SAMPLES)[:-1]
    psi = shape.tangent(s)
    idx = np.argmin(np.abs((t[None, :] - s[:, None] + math.pi) % (2.0 * math.pi) - math.pi),
                    axis=1)
    tangent = np.column_stack([np.cos(psi), np.sin(psi)])
    gap = (s - t[idx] + math.pi) % (2.0 * math.pi) - math.pi
    base = xy[idx] + gap[:, None] * tangent
    normal = np.column_stack([np.sin(psi), -np.cos(psi)])
    reach = np.einsum("ij,ij->i", normal, base)
    return (xy @ normal.T - reach[None, :]).max(axis=0) <= SUPPORT_TOL


def _lobe(shape: FreeShape, lo: float, hi: float) -> float:
    """The end of the supporting set between lo (supporting) and hi (not), by bisection: where
    the tangent becomes the double tangent (Psi = pi/2 by symmetry)."""
    f = lambda x: float(shape.tangent(np.array([x]))[0]) - math.pi / 2.0  # noqa: E731
    a, b = lo, hi
    if f(a) * f(b) > 0:                 # not the double tangent: the support test's own edge
        for _ in range(60):
            m = 0.5 * (a + b)
            a, b = (m, b) if supporting(shape, np.array([m]))[0] else (a, m)
        return a
    for _ in range(80):
        m = 0.5 * (a + b)
        a, b = (a, m) if f(a) * f(m) <= 0 else (m, b)
    return 0.5 * (a + b)


def _golden(fun, lo: float, hi: float, tol: float = 1e-12) -> float:
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    while b - a > tol:
        if fun(c) < fun(d):
            b, d = d, c
            c = b - g * (b - a)
        else:
            a, c = c, d
            d = a + g * (b - a)
    return 0.5 * (a + b)


def onset_gamma(particle: Particle, sigma: float, *, center: float | None = None,
                numerics: Numerics | None = None, symmetric: bool = True) -> float:
    """gamma_eq at f -> 0+ (kappa2/a^2) of the state whose contact is centred at arclength
    ``center`` of the free contour (pi/2: flat side, 0: tip, a lobe; None: the supporting point
    of the lowest onset, :func:`first_contact`): kappa(center)^2 for a rigid particle (1 for
    the circle), kappa(center)^2 k/(k + 1) for a deformable one (module docstring).

    Independent of ``sigma`` (checked, > 0), ``numerics`` and ``symmetric`` (the arguments of
    :func:`onset_gamma_numeric`). NaN for a ``center`` where a flat membrane does not touch the
    contour first (the middle of a concave flat side): that state spans the dip, with a finite
    dE_el at f -> 0, and never leaves the unwrapped state.
    """
    check_tension(sigma)
    if _round(particle):
        return _factor(particle) if particle.reduced_area is None else 1.0
    shape = shape_of(particle)
    if center is None:
        center = first_contact(particle)
    if isinstance(center, bool) or not isinstance(center, (int, float)) or \
            not math.isfinite(center):
        raise ValueError(f"center must be a finite arclength on the contour (0 ... 2 pi), "
                         f"got {center!r}")
    if not supporting(shape, np.array([float(center)]))[0]:
        return math.nan
    kappa = float(shape.curvature(np.array([float(center)]))[0])
    return kappa * kappa * _factor(particle)


def onset_gamma_numeric(particle: Particle, sigma: float, *, center: float | None = None,
                        numerics: Numerics | None = None, symmetric: bool | None = None,
                        f: tuple[float, float, float] = CHECK_F) -> float:
    """The same limit from solves: gamma_eq of the state at three tiny f (halving), warm-started
    from the largest, Richardson-extrapolated to f = 0 (error O(f^3)). ``symmetric`` None:
    mirror-symmetric states for a symmetric point (flat side, tip), else the full NLP."""
    sigma = check_tension(sigma)
    numerics = numerics or Numerics(modes=40)
    if center is None:
        center = math.pi / 2.0 if _round(particle) else first_contact(particle)
    if symmetric is None:
        symmetric = any(abs(center - c) < 1e-9 for c in (0.0, math.pi / 2.0, math.pi))
    st, g = None, []
    for fk in f:
        st = solve_state(particle, sigma, fk, guess=st, symmetric=symmetric,
                         contact_center=center, numerics=numerics)
        if not st.converged:
            raise RuntimeError(f"no converged state at f = {fk} ({st.status})")
        g.append(st.gamma_eq)
    # gamma = g0 + g1 f + g2 f^2 on f, f/2, f/4
    g1 = 2.0 * g[1] - g[0]
    g2 = 2.0 * g[2] - g[1]
    return (4.0 * g2 - g1) / 3.0
