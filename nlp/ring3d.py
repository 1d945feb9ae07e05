"""Ring-contact wrapping of a rigid particle of revolution that is concave at its lower pole.

A flat membrane coming from below first touches a biconcave particle (e.g.
``Particle3D.rigid_vesicle(0.8, "oblate")``) along a ring at the lowest point of its meridian,
not at the pole. In the ring state the membrane adheres on an annulus of the particle's
meridian, arclength s_in < s < s_out from the lower pole. Units as in :mod:`nlp.axisym`:
lengths in a, energies in pi kappa2, adhesion term -2 gamma-bar f, so that
``gamma_eq = (1/2) d dE_el / df`` (from Ipopt's multiplier of the parameter f). Terms of dE_el:

* the inner disc: a free membrane from the axis (r = 0, psi = 0, its height there free) to the
  inner contact edge, where it meets the particle's point at s_in with the particle's tangent
  angle; int [(c1 + c2)^2 + sigma-bar (1 - cos psi)] r ds. Its angle is
  psi = alpha_in tau + c (tau^3 - tau) + sum a_m sin(pi m tau), s = L_in tau: odd about the
  axis (regular there), the cubic frees psi'' at the edge;
* the contact annulus: bending int_{s_in}^{s_out} (c1 + c2)^2 r ds with the particle's
  curvatures, tension sigma-bar (A / 2 pi - (r_out^2 - r_in^2) / 2) (area minus projected area);
* the outer membrane from s_out to R_out and its K0 far field exactly as in :mod:`nlp.axisym`
  (:func:`nlp.axisym.outer_membrane`, R_out = b + far lambda).

The wrapping degree is f = (annulus area) / (4 pi a^2). The membrane is a disc with a continuous
tangent at both edges, so its Gaussian-curvature term is constant and left out (as in
nlp.axisym). When s_in reaches the pole the inner disc vanishes and the state is the cap state of
:func:`nlp.axisym.solve_state3d`. Non-penetration is checked after the solve (ray casting on the
particle's section, as for nlp.axisym's general meridians, with a depth tolerance): a state
whose inner disc or outer membrane enters the particle is reported as not converged.

Decision variables: the edges as fractions t_in, t_out of the particle's meridian, the inner
disc's cubic coefficient, amplitudes and length, the outer membrane's amplitudes, end angle and
length, r at the nodes of both. Constraints: annulus area 2 f (int r ds), the inner disc ends at
r_in, the outer at R_out, the node radii equal to the integrated angles. One solver per
:class:`nlp.axisym.Numerics3D` (cached); f, sigma-bar, R_out, the tail coefficient, the lower
pole's height and the meridian are parameters.

Public: :func:`solve_ring3d` (:class:`RingState3D`), :func:`ring_point`,
:func:`onset_ring3d`, :func:`pole_curvature`, :func:`membrane_enters`,
:func:`particle_section`, :func:`ring_section`, ``RING_PARTS``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .axisym import (
    NECK_NODES,
    R_MIN,
    SHAPE_MODES3D,
    Numerics3D,
    Particle3D,
    State3D,
    check_sigma,
    decay_length,
    node_grading,
    outer_membrane,
    particle_meridian,
    tail_coefficient,
)
from .axisym import (
    pole_curvature as axisym_pole_curvature,
)
from .fourier import SineRegion, gauss_legendre, integration_matrix
from .geometry import depth_inside
from .validation import check_modes, check_wrapping_degree

#: Parameter layout of the ring NLP (then the meridian block, SHAPE_MODES3D + 1).
PARAMS = ("f", "sigma", "r_out", "tail", "z_pole")
#: The terms of dE_el in RingState3D.parts (units pi kappa2; they sum to dE_el).
RING_PARTS = ("disc_bending", "disc_tension", "annulus_bending", "annulus_tension",
              "outer_bending", "outer_tension", "far_field")
#: Smallest fraction of the meridian at the inner edge (its lower bound).
T_MIN = 1e-4
#: The ring has closed at the pole when the inner edge is below this fraction of the meridian
#: (the interior point method leaves t_in within ~1e-4 of its bound where the pull is weak;
#: on the v = 0.8 oblate branch an open state has t_in < 1e-3 only within ~1e-6 of the closure).
CLOSED_FRACTION = 1e-3
#: A membrane node deeper than this (a) inside the particle's section enters it: 10 times the
#: section polygon's chord error (<= 1.3e-6 at SECTION_POINTS), since a vanishing inner disc
#: lies within 1e-9 of the particle.
PENETRATION_DEPTH = 1e-5
#: Points of the particle's section in the penetration test.
SECTION_POINTS = 1441


def _layout(n: int, nq_disc: int, nq_out: int) -> dict[str, slice]:
    sizes = [("t_in", 1), ("t_out", 1), ("a_d", n + 1), ("l_d", 1), ("a_o", n), ("beta", 1),
             ("l_o", 1), ("r_d", nq_disc), ("r_o", nq_out)]
    out, at = {}, 0
    for name, size in sizes:
        out[name] = slice(at, at + size)
        at += size
    return out


def _angle(amps, t):
    """The particle's tangent angle pi t + sum b_m sin(pi m t) at a column t (CasADi)."""
    mpi = np.pi * np.arange(1, SHAPE_MODES3D + 1)
    return math.pi * t + ca.mtimes(ca.sin(ca.mtimes(t, mpi[None, :])), amps)


def _meridian_point(shape, z_pole, t, nodes: int):
    """r, z and psi of the particle's meridian at the fraction t (Gauss rule on [0, t])."""
    tg, wg = gauss_legendre(nodes)
    psi = _angle(shape[1:], t * tg)
    return (shape[0] * t * ca.dot(wg, ca.cos(psi)),
            z_pole + shape[0] * t * ca.dot(wg, ca.sin(psi)), _angle(shape[1:], t))


def _annulus(shape, z_pole, t_in, t_out, sigma, nodes: int) -> dict:
    """The contact annulus t_in < t < t_out (fractions of the meridian): its edges (r, z, psi),
    area / 2 pi, bending and tension (units pi kappa2)."""
    length, amps = shape[0], shape[1:]
    r_in, z_in, psi_in = _meridian_point(shape, z_pole, t_in, nodes)
    tg, wg = gauss_legendre(nodes)
    span = t_out - t_in
    t = t_in + span * tg
    psi = _angle(amps, t)
    mpi = np.pi * np.arange(1, SHAPE_MODES3D + 1)
    c1 = (math.pi + ca.mtimes(ca.cos(ca.mtimes(t, mpi[None, :])), mpi * amps)) / length
    r = r_in + length * span * ca.mtimes(integration_matrix(nodes), ca.cos(psi))
    mean = c1 + ca.sin(psi) / r
    r_out = r_in + length * span * ca.dot(wg, ca.cos(psi))
    z_out = z_in + length * span * ca.dot(wg, ca.sin(psi))
    area = length * span * ca.dot(wg, r)
    return {"inner": (r_in, z_in, psi_in), "outer": (r_out, z_out, _angle(amps, t_out)),
            "area": area, "bending": length * span * ca.dot(wg, mean * mean * r),
            "tension": sigma * (area - (r_out * r_out - r_in * r_in) / 2.0)}


def disc_nodes(modes: int) -> int:
    """Gauss nodes of the inner disc: 2 N + 24 (with N + 24 the disc is aliased at N = 80:
    dE_el moved by 4e-7 at f = 0.03 on the v = 0.8 oblate; with 2 N + 24, N = 40 and 80 agree
    to 3e-10)."""
    return 2 * modes + 24


def disc_cubic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """tau^3 - tau and its d/dtau: zero at the axis and the edge, odd about the axis, its second
    derivative nonzero at the edge, where the sine series' vanishes."""
    return tau ** 3 - tau, 3.0 * tau ** 2 - 1.0


def _inner_disc(reg: SineRegion, alpha, amps, length, r, sigma) -> dict:
    """The inner disc from the axis (tau = 0, psi = 0) to the inner edge (tau = 1, psi =
    alpha); ``amps`` = (cubic coefficient, sine amplitudes), ``r`` the node radii."""
    jpi = np.pi * np.arange(1, reg.modes + 1)
    dbasis = np.cos(np.outer(reg.tau, jpi)) * jpi[None, :]
    cub, dcub = disc_cubic(reg.tau)
    psi = reg.angles(0.0, alpha, amps[1:]) + cub * amps[0]
    dpsi = alpha + ca.mtimes(dbasis, amps[1:]) + dcub * amps[0]
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    mean = dpsi / length + spsi / r
    return {"psi": psi, "r_int": length * reg.cumulate(cpsi),
            "dz": length * reg.cumulate(spsi), "r_end": length * ca.dot(reg.weights, cpsi),
            "z_rise": length * ca.dot(reg.weights, spsi),
            "bending": length * ca.dot(reg.weights, mean * mean * r),
            "tension": sigma * length * ca.dot(reg.weights, (1.0 - cpsi) * r)}


@dataclass(frozen=True)
class RingProblem3D:
    """A built ring-contact NLP: the Ipopt solver and what decodes its results."""

    numerics: Numerics3D
    solver: ca.Function
    constraints: ca.Function       # (w, p) -> g (all equalities)
    shape: ca.Function             # (w, p) -> disc r, z; outer r, z, psi; edges, z_axis
    radii: ca.Function             # (w, p) -> r at the disc's and the outer nodes (integrated)
    parts: ca.Function             # (w, p) -> RING_PARTS
    disc: SineRegion = field(repr=False)
    region: SineRegion = field(repr=False)
    edge_spacing: float = 0.0      # outer node spacing at the edge per unit outer length
    n_w: int = 0
    n_g: int = 0


def problem_ring3d(numerics: Numerics3D) -> RingProblem3D:
    """Build (once per ``numerics``, cached) the NLP of a ring-contact state."""
    return _build(numerics)


@lru_cache(maxsize=8)
def _build(numerics: Numerics3D) -> RingProblem3D:
    n = numerics.modes
    disc, reg = SineRegion(n, disc_nodes(n)), SineRegion(n, numerics.nodes)
    lay = _layout(n, len(disc.tau), len(reg.tau))
    w = ca.SX.sym("w", lay["r_o"].stop)
    p = ca.SX.sym("p", len(PARAMS) + SHAPE_MODES3D + 1)
    par = {name: p[i] for i, name in enumerate(PARAMS)}
    shape = p[len(PARAMS):]
    v_ = {name: w[s] for name, s in lay.items()}
    sigma = par["sigma"]
    ann = _annulus(shape, par["z_pole"], v_["t_in"], v_["t_out"], sigma, numerics.cap_nodes)
    (r_in, z_in, psi_in), edge_out = ann["inner"], ann["outer"]
    dsc = _inner_disc(disc, psi_in, v_["a_d"], v_["l_d"], v_["r_d"], sigma)
    out = outer_membrane(numerics, reg, edge_out, (v_["a_o"], v_["beta"], v_["l_o"]),
                         v_["r_o"], sigma, par["tail"])
    parts = ca.vertcat(dsc["bending"], dsc["tension"], ann["bending"], ann["tension"],
                       out["bending"], out["tension"], out["far_field"])
    g = ca.vertcat(ann["area"] - 2.0 * par["f"], dsc["r_end"] - r_in,
                   out["r_end"] - par["r_out"], v_["r_d"] - dsc["r_int"],
                   v_["r_o"] - out["r_int"])
    opts = {"print_time": False, "calc_lam_p": True,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "constr_viol_tol": 1e-11,
                      "max_iter": 300, "mu_strategy": "adaptive"}}
    solver = ca.nlpsol(f"ring3d_{n}", "ipopt", {"x": w, "p": p, "f": ca.sum1(parts), "g": g},
                       opts)
    z_axis = z_in - dsc["z_rise"]
    shape_fn = ca.Function("shape", [w, p], [
        v_["r_d"], z_axis + dsc["dz"], v_["r_o"], out["z_int"], out["psi"],
        ca.vertcat(r_in, z_in, psi_in, *edge_out, z_axis)])
    g_tau, _ = node_grading(reg.tau, numerics.grading)
    radii = ca.Function("radii", [w, p], [ca.vertcat(dsc["r_int"], out["r_int"])])
    return RingProblem3D(numerics, solver, ca.Function("g", [w, p], [g]), shape_fn, radii,
                         ca.Function("parts", [w, p], [parts]), disc, reg,
                         float(np.diff(g_tau)[0]), int(w.numel()), int(g.numel()))


# ----------------------------------------------------------------------------- the particle

@dataclass(frozen=True)
class RingPoint:
    """The lowest point of a particle's meridian, where a flat membrane first touches it:
    fraction t of the meridian (pole to pole), r, z (lower pole at z = 0; lengths in a) and
    the principal curvatures c1 = dpsi/ds, c2 = sin psi / r there (1/a; psi = 0)."""

    t: float
    r: float
    z: float
    c1: float
    c2: float


def _check_general(particle: object) -> Particle3D:
    if not (isinstance(particle, Particle3D) and particle.general):
        raise ValueError("particle must be a Particle3D given by its meridian "
                         "(Particle3D.rigid_vesicle or meridian=...)")
    return particle


def pole_curvature(particle: Particle3D) -> float:
    """dpsi/ds at the lower pole (1/a) of a particle given by its meridian
    (:func:`nlp.axisym.pole_curvature`): < 0 where the particle is concave there."""
    return axisym_pole_curvature(_check_general(particle))


@lru_cache(maxsize=32)
def ring_point(particle: Particle3D) -> RingPoint:
    """Where the meridian of a particle concave at its lower pole is lowest: the first zero of
    its tangent angle psi after the pole (bisection). ValueError for a particle convex there
    (it is first touched at the pole: nlp.axisym.solve_state3d)."""
    c_pole = pole_curvature(particle)
    if not c_pole < 0:
        raise ValueError(f"particle: convex at its lower pole (dpsi/ds = {c_pole:.3g} >= 0), "
                         "first touched at the pole; ring contact needs dpsi/ds < 0 there")
    tau = np.linspace(0.0, 0.5, 2001)[1:]
    psi = particle_meridian(particle, tau)[2]
    up = int(np.flatnonzero(psi >= 0.0)[0])
    lo, hi = float(tau[up - 1]), float(tau[up])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if particle_meridian(particle, np.array([mid]))[2][0] < 0 else (
            lo, mid)
    r, z, _psi, c1, c2 = (float(a[0]) for a in particle_meridian(particle,
                                                                 np.array([0.5 * (lo + hi)])))
    return RingPoint(0.5 * (lo + hi), r, z, c1, c2)


def onset_ring3d(particle: Particle3D) -> float:
    """gamma_eq at f -> 0+ of the ring state: (a (c1 + c2))^2 at the ring point. The annulus of
    width w = 2 f / r_ring bends (c1 + c2)^2 r w = 2 (c1 + c2)^2 f, while the free membranes
    meet it at angles of order w and cost O(f^2); so dE_el = 2 (c1 + c2)^2 f + O(f^2) (the
    contact-curvature condition (c_particle - c_membrane)^2 = gamma-bar with a flat membrane)."""
    point = ring_point(particle)
    return (point.c1 + point.c2) ** 2


def _z_pole(particle: Particle3D) -> float:
    """The lower pole's height in the state's frame (nlp.axisym's: the poles at -+ z(1)/2)."""
    return -0.5 * float(particle_meridian(particle, np.array([1.0]))[1][0])


@lru_cache(maxsize=32)
def _equator(particle: Particle3D) -> float:
    return particle.b


def _params(particle: Particle3D, sigma: float, f: float, numerics: Numerics3D) -> np.ndarray:
    lam = decay_length(sigma)
    r_out = _equator(particle) + numerics.far * lam
    return np.r_[f, sigma, r_out, tail_coefficient(r_out / lam), _z_pole(particle),
                 particle.meridian]


def _area_table(particle: Particle3D, points: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    """Fractions t of the meridian and the area / 4 pi from the pole to each (trapezoid)."""
    t = np.linspace(0.0, 1.0, points)
    r = particle_meridian(particle, t)[0]
    step = particle.meridian[0] * (t[1] - t[0])
    return t, np.r_[0.0, np.cumsum(0.5 * (r[1:] + r[:-1]) * step)] / 2.0


def _edges_guess(particle: Particle3D, f: float, inner: float | None) -> tuple[float, float]:
    """t_in, t_out of an annulus of area 4 pi f: from ``inner`` if given, else centred on the
    ring point (or from T_MIN once that reaches the pole)."""
    t, area = _area_table(particle)
    if inner is None:
        a_ring = float(np.interp(ring_point(particle).t, t, area))
        a_in = max(float(np.interp(T_MIN, t, area)), a_ring - 0.5 * f)
    else:
        a_in = float(np.interp(inner, t, area))
    t_in = float(np.interp(a_in, area, t)) if inner is None else inner
    return t_in, float(np.interp(min(a_in + f, 1.0 - 1e-9), area, t))


# ----------------------------------------------------------------------------- the state

@dataclass
class RingState3D(State3D):
    """A solved ring-contact state: the fields of :class:`nlp.axisym.State3D` (``edge``,
    ``psi_edge``, ``r``, ``z``, ``neck``: the outer membrane and its contact edge; ``parts`` by
    ``RING_PARTS``) plus the annulus s_in < s < s_out (arclength from the lower pole, a), the
    inner edge (r, z) and its tangent angle, and the inner disc at its nodes (``disc_r``,
    ``disc_z``, axis to edge) with its height on the axis. ``closed``: the inner edge is at
    the pole (t_in < CLOSED_FRACTION), i.e. the inner disc has vanished and the state is a cap
    state."""

    s_in: float = 0.0
    s_out: float = 0.0
    inner_edge: tuple[float, float] = (0.0, 0.0)
    psi_inner: float = 0.0
    disc_r: np.ndarray = field(default=None, repr=False)
    disc_z: np.ndarray = field(default=None, repr=False)
    z_axis: float = 0.0
    closed: bool = False
    pinned: bool = False

    def outer_sines(self) -> tuple[np.ndarray, float]:
        """The outer membrane's sine amplitudes of its tangent angle and its end angle beta."""
        lay = _layout(self.numerics.modes, 0, 0)
        return self.x[lay["a_o"]], float(self.x[lay["beta"]][0])


def _cold_guess(prob: RingProblem3D, particle: Particle3D, sigma: float, f: float,
                inner: float | None, p: np.ndarray) -> np.ndarray:
    """A flat-ish inner disc at the particle's inner-edge angle and an outer membrane that
    leaves the outer edge at its angle and relaxes like exp(-s / lambda)."""
    n = prob.numerics.modes
    t_in, t_out = _edges_guess(particle, f, inner)
    r_in, _z, psi_in = (float(a[0]) for a in particle_meridian(particle, np.array([t_in]))[:3])
    r0, _z, alpha = (float(a[0]) for a in particle_meridian(particle, np.array([t_out]))[:3])
    lam = decay_length(sigma)
    length = p[PARAMS.index("r_out")] - r0 + lam * abs(alpha) * 0.5
    reg = prob.region
    g_tau, _ = node_grading(reg.tau, prob.numerics.grading)
    beta = float(alpha * math.exp(-length / lam))
    lin = alpha + (beta - alpha) * reg.tau
    amps = np.linalg.lstsq(reg.basis, alpha * np.exp(-length * g_tau / lam) - lin,
                           rcond=None)[0]
    l_disc = max(r_in, 1e-4) * (1.0 + psi_in ** 2 / 6.0)
    head = np.concatenate([[t_in, t_out], np.zeros(n + 1), [l_disc], amps, [beta, length]])
    return _with_radii(prob, head, p)


def _with_radii(prob: RingProblem3D, head: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The start vector with the node radii integrated from the angles (exact for a solution)."""
    x = np.concatenate([head, np.zeros(prob.n_w - len(head))])
    radii = np.array(prob.radii(x, p)).ravel()
    return np.concatenate([head, np.maximum(radii, 1e-9)])


def _bounds(prob: RingProblem3D, inner: float | None) -> tuple[np.ndarray, np.ndarray]:
    lay = _layout(prob.numerics.modes, len(prob.disc.tau), len(prob.region.tau))
    lbx, ubx = np.full(prob.n_w, -np.inf), np.full(prob.n_w, np.inf)
    lbx[lay["t_in"]], ubx[lay["t_in"]] = (T_MIN, 1.0) if inner is None else (inner, inner)
    lbx[lay["t_out"]], ubx[lay["t_out"]] = T_MIN, 1.0
    lbx[lay["l_d"]] = 1e-6
    lbx[lay["l_o"]] = 1e-3
    lbx[lay["r_d"]] = 1e-9
    lbx[lay["r_o"]] = R_MIN
    return lbx, ubx


def solve_ring3d(particle: Particle3D, sigma: float, f: float, *, modes: int = 40,
                 numerics: Numerics3D | None = None, guess: RingState3D | None = None,
                 inner: float | None = None) -> RingState3D:
    """Minimise dE_el (units pi kappa2) of the ring-contact state at wrapping degree f.

    Args:
        particle: a rigid particle given by its meridian, concave at its lower pole
            (:func:`ring_point`); a convex one only with ``inner``.
        sigma: tension sigma-bar > 0.
        f: wrapping degree in (0, 1): the annulus' area / 4 pi.
        modes / numerics: the discretisation (N modes in the inner disc and the outer membrane).
        guess: an earlier ring state to warm-start from (same numerics); else a cold start on
            an annulus centred on the ring point.
        inner: pin the inner edge at this fraction of the meridian (in [T_MIN, 1)); None: free.
    """
    _check_general(particle)
    sigma = check_sigma(sigma)
    f = check_wrapping_degree(f)
    if inner is not None and not (isinstance(inner, (int, float)) and T_MIN <= inner < 1.0):
        raise ValueError(f"inner must be a fraction of the meridian in [{T_MIN:g}, 1), got "
                         f"{inner!r}")
    if inner is None:
        ring_point(particle)                       # ValueError if convex at the pole
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    prob = problem_ring3d(numerics)
    p = _params(particle, sigma, f, numerics)
    t0 = time.perf_counter()
    if guess is not None and guess.numerics == numerics and len(guess.x) == prob.n_w:
        x0, lam_g = np.array(guess.x, dtype=float), guess.lam_g
        if inner is not None:
            x0[0] = inner
    else:
        x0, lam_g = _cold_guess(prob, particle, sigma, f, inner, p), None
    st = _solve(prob, particle, sigma, f, x0, lam_g, inner)
    if membrane_enters(st):
        st.converged, st.status = False, "membrane enters the particle"
    st.solve_s = time.perf_counter() - t0
    return st


def _solve(prob: RingProblem3D, particle: Particle3D, sigma: float, f: float, x0: np.ndarray,
           lam_g: np.ndarray | None, inner: float | None) -> RingState3D:
    numerics = prob.numerics
    p = _params(particle, sigma, f, numerics)
    lbx, ubx = _bounds(prob, inner)
    args = dict(x0=np.clip(x0, lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=np.zeros(prob.n_g),
                ubg=np.zeros(prob.n_g))
    if lam_g is not None and len(lam_g) == prob.n_g:
        args["lam_g0"] = lam_g
    sol = prob.solver(**args)
    stats = prob.solver.stats()
    x = np.array(sol["x"]).ravel()
    residual = float(np.abs(np.array(prob.constraints(x, p)).ravel()).max())
    disc_r, disc_z, r, z, _psi, edges = (np.array(a).ravel() for a in prob.shape(x, p))
    parts = dict(zip(RING_PARTS, np.array(prob.parts(x, p)).ravel().tolist(), strict=True))
    lay = _layout(numerics.modes, len(prob.disc.tau), len(prob.region.tau))
    t_in, t_out = float(x[lay["t_in"]][0]), float(x[lay["t_out"]][0])
    neck = float(min(r.min(), edges[3]))
    length = particle.meridian[0]
    return RingState3D(
        particle=particle, f=f, sigma=sigma, dE_el=float(sum(parts.values())),
        gamma_eq=-0.5 * float(np.array(sol["lam_p"])[0, 0]), psi_edge=float(edges[5]),
        neck=neck, residual=residual, converged=bool(stats["success"]) and residual < 1e-8,
        status=str(stats["return_status"]), iterations=int(stats.get("iter_count", 0)),
        solve_s=0.0, x=x, lam_g=np.array(sol["lam_g"]).ravel(), numerics=numerics, r=r, z=z,
        edge=(float(edges[3]), float(edges[4])),
        resolved=neck >= NECK_NODES * prob.edge_spacing * float(x[lay["l_o"]][0]),
        parts=parts, f_contact=f, s_in=t_in * length, s_out=t_out * length,
        inner_edge=(float(edges[0]), float(edges[1])), psi_inner=float(edges[2]),
        disc_r=disc_r, disc_z=disc_z, z_axis=float(edges[6]),
        closed=inner is None and t_in < CLOSED_FRACTION, pinned=inner is not None)


def particle_section(particle: Particle3D, points: int = SECTION_POINTS) -> np.ndarray:
    """The particle's closed meridian section in the states' frame (points x 2: r, z; the
    meridian pole to pole, then its mirror image r -> -r back)."""
    r, z = particle_meridian(particle, np.linspace(0.0, 1.0, points))[:2]
    z = z + _z_pole(particle)
    return np.c_[np.r_[r, -r[::-1]], np.r_[z, z[::-1]]]


def membrane_enters(st: RingState3D) -> bool:
    """True if a node of the inner disc or of the outer membrane lies inside the particle's
    section (ray casting) by more than PENETRATION_DEPTH."""
    nodes = np.r_[np.c_[st.disc_r, st.disc_z], np.c_[st.r, st.z]]
    return bool((depth_inside(nodes, particle_section(st.particle)) > PENETRATION_DEPTH).any())


def ring_section(state: RingState3D) -> dict[str, np.ndarray]:
    """The meridian section of a ring state (lengths in a, r >= 0): ``particle`` (pole to pole),
    ``contact`` (the annulus), ``disc`` (axis to the inner edge) and ``membrane`` (outer edge to
    R_out), as :func:`nlp.axisym.meridian`. Mirror r -> -r for a full section."""
    particle = state.particle
    length = particle.meridian[0]
    t = np.linspace(state.s_in / length, state.s_out / length, 121)
    r, z = particle_meridian(particle, t)[:2]
    half = len(particle_section(particle, 181)) // 2
    return {"particle": particle_section(particle, 181)[:half],
            "contact": np.c_[r, z + _z_pole(particle)],
            "disc": np.r_[np.c_[state.disc_r, state.disc_z], [state.inner_edge]],
            "membrane": np.r_[[state.edge], np.c_[state.r, state.z]]}
