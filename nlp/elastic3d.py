"""Axisymmetric (3D) wrapping of an elastic vesicle particle: one state as a CasADi/Ipopt NLP.

Model (lengths in a = sqrt(A / 4 pi), energies in pi kappa2, k = kappa1 / kappa2, sigma-bar =
2 sigma a^2 / kappa2, adhesion term -2 gamma-bar f, so gamma_eq = (1/2) d dE_el / df). The
particle is a closed axisymmetric vesicle of area 4 pi (int r ds = 2 along its meridian),
volume (4 pi / 3) v and bending rigidity kappa1. Its meridian runs from the lower pole (psi = 0,
r = 0) to the upper pole (psi = pi, r = 0), with c1 = dpsi/ds and c2 = sin psi / r (regular at
the poles: the Gauss nodes never reach them, and sin psi / r -> dpsi/ds there). It is wrapped
from its lower pole:

* the contact region (arclength 0..L3, area 4 pi f: int_0^L3 r ds = 2 f) is bent together with
  the membrane, (1 + k) int (c1 + c2)^2 r ds, plus the cap's tension sigma-bar (2 f - r_e^2 / 2)
  (area minus projected area, as for rigid particles);
* the particle's free part (L3..L3 + L4): k int (c1 + c2)^2 r ds;
* the outer membrane from the contact edge to R_out and its K0 far field exactly as for rigid
  particles (:func:`nlp.axisym.outer_membrane`);
* minus k B_free(v), the free shape's bending (:func:`nlp.shapes3d.free_shape`; 8 for v = 1).

The tangent angle is continuous at the edge for all three surfaces (one variable alpha); the
jump of the curvature there is a natural boundary condition. Gaussian curvature: on a surface of
revolution int c1 c2 dA = 2 pi [cos psi(s1) - cos psi(s2)] wherever psi is continuous, so the
closed particle gives 4 pi and the membrane disc (flat far away) 0 whatever alpha is: with each
surface's own Gaussian modulus the terms are constant while the topology is fixed (no neck
fission), and they are left out.

Decision variables: alpha, L3, L4, the sine amplitudes of psi in the contact and free regions
(psi = linear part from the pole angle to alpha, and from alpha to pi, plus the cubic of
:func:`edge_cubic` and a sine series), r at the particle's nodes, the outer membrane's cubic
coefficient, amplitudes, end angle, length and r at its nodes.
Constraints: cap area 2 f, total area 2, volume 4 v / 3 (int r^2 sin psi ds), the upper pole on
the axis, the outer end at R_out, the node radii equal to the integrated angles. The
``contact`` variant, solved only when a plain solve lets the outer membrane into the particle's
free part (a soft vesicle flattened on the membrane presses its free part down just beyond the
edge), adds non-penetration rows: each outer node near the edge lies on the outer side of the
free part's tangent at the same arclength from the edge (:func:`clearance`; where the membrane
rests on the free part the two coincide, unadhered). One MX solver per
:class:`nlp.axisym.Numerics3D` and variant; f, sigma-bar, k, v, R_out and the tail coefficient
are parameters.

Public: :class:`ElasticVesicle3D`, :func:`solve_elastic3d` (:class:`ElasticState3D`),
:func:`clearance` (the non-penetration rows), :func:`solve_any3d` and
:func:`enveloped_energy` (rigid or elastic), :func:`section`,
:func:`onset_elastic3d`, ``ELASTIC_PARTS``.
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
    IpoptRun,
    Numerics3D,
    Particle3D,
    State3D,
    Variant3D,
    cap_energy,
    check_sigma,
    decay_length,
    meridian,
    node_grading,
    outer_membrane,
    particle_meridian,
    pole_curvature,
    run_ipopt,
    solve_state3d,
    tail_coefficient,
    timed_build,
)
from .fourier import SineRegion, gauss_legendre
from .geometry import points_in_polygon
from .shapes3d import FAMILIES, free_shape
from .validation import check_modes, check_wrapping_degree

#: Parameter layout of the elastic NLP.
PARAMS = ("f", "sigma", "k", "v", "r_out", "tail")
#: The terms of dE_el in ElasticState3D.parts (units pi kappa2; they sum to dE_el).
ELASTIC_PARTS = ("contact_bending", "particle_bending", "cap_tension", "outer_bending",
                 "outer_tension", "far_field", "free_shape")
#: Outer-membrane nodes within this fraction of its (graded) length from the contact edge carry
#: the contact variant's non-penetration rows (the membrane presses on the free part only there).
CLEARANCE_FRACTION = 0.1
#: Gauss nodes integrating the free part's angle to each such node's arclength.
CLEARANCE_QUADRATURE = 32
#: Largest finite stiffness ratio k.
MAX_K = 1e6


def particle_nodes(modes: int) -> int:
    """Gauss nodes of each particle region: 2 N + 24 (with N + 24 the free shape's bending at
    40 modes is aliased by ~1e-7; with 2 N + 24 it is converged to 1e-12 from N = 20)."""
    return 2 * modes + 24


@lru_cache(maxsize=32)
def _free(v: float, family: str, modes: int):
    shape = free_shape(v, family, modes=modes, nodes=particle_nodes(modes))
    if not shape.converged:
        raise RuntimeError(f"no converged {family} free shape at v = {v} ({modes} modes)")
    return shape


@dataclass(frozen=True)
class ElasticVesicle3D:
    """An elastic vesicle particle of area 4 pi a^2: reduced volume v = V / (4 pi a^3 / 3) in
    (0, 1], stiffness ratio k = kappa1 / kappa2 (finite, > 0), free-shape ``family`` prolate |
    oblate | stomatocyte (:data:`nlp.shapes3d.FAMILIES`; ignored at v = 1, the sphere, which has
    no stomatocyte). ``meridian`` is its free shape's, as
    :attr:`nlp.axisym.Particle3D.meridian` (so ``general`` is True)."""

    reduced_volume: float
    stiffness_ratio: float
    family: str = "prolate"

    def __post_init__(self) -> None:
        v, k = self.reduced_volume, self.stiffness_ratio
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 1.0:
            raise ValueError(f"reduced_volume must be in (0, 1], got {v!r}")
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not 0.0 < k <= MAX_K:
            raise ValueError(f"stiffness_ratio must be a finite number in (0, {MAX_K:g}] "
                             f"(rigid particles: nlp.axisym.Particle3D), got {k!r}")
        if self.family not in FAMILIES:
            raise ValueError(f"family must be {' | '.join(FAMILIES)}, got {self.family!r}")
        object.__setattr__(self, "reduced_volume", float(v))
        object.__setattr__(self, "stiffness_ratio", float(k))

    @property
    def rigid(self) -> Particle3D:
        """The rigid particle frozen in this particle's free shape (k -> inf)."""
        return _rigid(self.reduced_volume, self.family)

    @property
    def meridian(self) -> tuple[float, ...]:
        """The free shape's meridian (length, sine amplitudes): Particle3D.meridian."""
        return self.rigid.meridian

    @property
    def general(self) -> bool:
        """True: the particle's (free) shape is given by its meridian."""
        return True

    @property
    def aspect_ratio(self) -> float:
        """The free shape's height / width (a label)."""
        return self.rigid.aspect_ratio

    @property
    def b(self) -> float:
        """The free shape's equatorial radius (a)."""
        return _equator(self.reduced_volume, self.family)

    def free_bending(self, modes: int = 40) -> float:
        """B_free: the free shape's bending int (c1 + c2)^2 r ds (units pi kappa1; 8 at v = 1)."""
        return float(_free(self.reduced_volume, self.family, modes).bending)


@lru_cache(maxsize=32)
def _equator(v: float, family: str) -> float:
    return _rigid(v, family).b


@lru_cache(maxsize=32)
def _rigid(v: float, family: str) -> Particle3D:
    if v == 1.0:
        return Particle3D(1.0, (math.pi,) + (0.0,) * SHAPE_MODES3D, 1.0)
    return Particle3D.rigid_vesicle(v, family)


@dataclass
class ElasticState3D(State3D):
    """A solved elastic state (the fields of :class:`nlp.axisym.State3D`, ``parts`` by
    ``ELASTIC_PARTS``) plus the deformed particle's meridian at its nodes, lower pole to upper
    pole (``particle_r``, ``particle_z``; lower pole at z = 0), the first ``contact_nodes`` of
    them in contact, and the residuals of its constraints."""

    particle_r: np.ndarray = field(default=None, repr=False)
    particle_z: np.ndarray = field(default=None, repr=False)
    contact_nodes: int = 0
    lengths: tuple[float, float] = (0.0, 0.0)     # L3 (contact) and L4 (free part)
    height: float = 0.0                           # z of the upper pole (a)

    def outer_sines(self) -> tuple[np.ndarray, float]:
        """The outer membrane's sine amplitudes of its tangent angle (without the edge cubic)
        and its end angle beta."""
        n = self.numerics.modes
        lay = _layout(n, 0, 0)
        return self.x[lay["a_o"]][1:], float(self.x[lay["beta"]][0])


@dataclass(frozen=True)
class ProblemE3D:
    """A built elastic NLP: the solver and what decodes its results."""

    numerics: Numerics3D
    solver: ca.Function
    constraints: ca.Function
    shape: ca.Function             # (w, p) -> particle r, z; outer r, z; (r0, z0, alpha)
    parts: ca.Function
    region: SineRegion = field(repr=False)
    particle_region: SineRegion = field(repr=False)
    edge_spacing: float = 0.0
    n_w: int = 0
    n_g: int = 0
    n_eq: int = 0                  # equality rows; the rest (contact variant) are >= 0
    variant: Variant3D = Variant3D("elastic")


def _layout(n: int, nq: int, nqo: int) -> dict[str, slice]:
    sizes = [("alpha", 1), ("l_c", 1), ("l_p", 1), ("a_c", n + 1), ("a_p", n + 1), ("a_o", n + 1),
             ("beta", 1), ("l_o", 1), ("r_c", nq), ("r_p", nq), ("r_o", nqo)]
    out, at = {}, 0
    for name, size in sizes:
        out[name] = slice(at, at + size)
        at += size
    return out


def edge_cubic(tau: np.ndarray, edge_at_end: bool) -> tuple[np.ndarray, np.ndarray]:
    """The cubic u^3 - u (u = tau, or 1 - tau when the edge is at tau = 0) of a particle region
    and its d/dtau: zero at both ends, odd about the pole, its second derivative nonzero only
    at the contact edge, where the sine series' vanishes (without it the amplitudes decay like
    m^-3 and the bending error like N^-3, times k)."""
    if edge_at_end:
        return tau ** 3 - tau, 3.0 * tau ** 2 - 1.0
    u = 1.0 - tau
    return u ** 3 - u, 1.0 - 3.0 * u ** 2


def _region(reg: SineRegion, psi0, psi1, amps, length, r, r0, contact: bool) -> dict:
    """A particle region's angle, bending, area, volume / pi and integrated positions;
    ``amps`` = (cubic coefficient, sine amplitudes); ``contact``: the edge is at tau = 1."""
    jpi = np.pi * np.arange(1, reg.modes + 1)
    dbasis = np.cos(np.outer(reg.tau, jpi)) * jpi[None, :]
    cub, dcub = edge_cubic(reg.tau, contact)
    psi = reg.angles(psi0, psi1, amps[1:]) + cub * amps[0]
    dpsi = (psi1 - psi0) + ca.mtimes(dbasis, amps[1:]) + dcub * amps[0]
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    mean = dpsi / length + spsi / r
    return {"psi": psi, "bending": length * ca.dot(reg.weights, mean * mean * r),
            "area": length * ca.dot(reg.weights, r),
            "volume": length * ca.dot(reg.weights, r * r * spsi),
            "r_int": r0 + length * reg.cumulate(cpsi),
            "r_end": r0 + length * ca.dot(reg.weights, cpsi),
            "dz": length * reg.cumulate(spsi), "z_end": length * ca.dot(reg.weights, spsi)}


def _free_point(preg: SineRegion, alpha, amps, length, edge, s):
    """The free part's point (r, z) and tangent angle at arclength ``s`` (a column) from the
    contact edge ``edge`` = (r0, z0): its angle integrated by a Gauss rule on [0, s / L4]."""
    tq, wq = gauss_legendre(CLEARANCE_QUADRATURE)
    jpi = np.pi * np.arange(1, preg.modes + 1)

    def angle(tau):
        u = 1.0 - tau
        return (alpha + (math.pi - alpha) * tau + (u ** 3 - u) * amps[0]
                + ca.mtimes(ca.sin(ca.mtimes(tau, jpi[None, :])), amps[1:]))

    tau = s / length
    pts = ca.vec(ca.mtimes(tau, tq[None, :]).T)          # node q of point j at row j * Q + q
    psi = ca.reshape(angle(pts), CLEARANCE_QUADRATURE, s.numel())
    wsum = length * tau.T
    r = edge[0] + wsum * ca.mtimes(wq[None, :], ca.cos(psi))
    z = edge[1] + wsum * ca.mtimes(wq[None, :], ca.sin(psi))
    return r.T, z.T, angle(tau)


def clearance_nodes(numerics: Numerics3D) -> int:
    """How many outer-membrane nodes (from the contact edge) carry non-penetration rows: those
    within CLEARANCE_FRACTION of the outer membrane's length (graded)."""
    g_tau, _ = node_grading(SineRegion(numerics.modes, numerics.nodes).tau, numerics.grading)
    return int(np.count_nonzero(g_tau < CLEARANCE_FRACTION))


def problem_elastic3d(numerics: Numerics3D, contact: bool = False) -> ProblemE3D:
    """Build (once per ``numerics`` and variant, cached) the NLP of an elastic vesicle's state;
    ``contact`` adds the non-penetration rows (see :func:`solve_elastic3d`)."""
    return _build(numerics, bool(contact))


@lru_cache(maxsize=8)
def _build(numerics: Numerics3D, contact: bool) -> ProblemE3D:
    n = numerics.modes
    reg, preg = SineRegion(n, numerics.nodes), SineRegion(n, particle_nodes(n))
    lay = _layout(n, len(preg.tau), len(reg.tau))
    w = ca.MX.sym("w", lay["r_o"].stop)
    p = ca.MX.sym("p", len(PARAMS))
    par = {name: p[i] for i, name in enumerate(PARAMS)}
    v_ = {name: w[s] for name, s in lay.items()}
    alpha = v_["alpha"]
    con = _region(preg, 0.0, alpha, v_["a_c"], v_["l_c"], v_["r_c"], 0.0, True)
    r0, z0 = con["r_end"], con["z_end"]
    fre = _region(preg, alpha, math.pi, v_["a_p"], v_["l_p"], v_["r_p"], r0, False)
    a_o = v_["a_o"]
    out = outer_membrane(numerics, reg, (r0, z0, alpha), (a_o[1:], v_["beta"], v_["l_o"]),
                         v_["r_o"], par["sigma"], par["tail"], a_o[0])
    k = par["k"]
    parts = ca.vertcat((1.0 + k) * con["bending"], k * fre["bending"],
                       par["sigma"] * (con["area"] - r0 * r0 / 2.0), out["bending"],
                       out["tension"], out["far_field"])
    g = ca.vertcat(con["area"] - 2.0 * par["f"], con["area"] + fre["area"] - 2.0,
                   con["volume"] + fre["volume"] - 4.0 * par["v"] / 3.0, fre["r_end"],
                   out["r_end"] - par["r_out"], v_["r_c"] - con["r_int"],
                   v_["r_p"] - fre["r_int"], v_["r_o"] - out["r_int"])
    n_eq = int(g.numel())
    if contact:
        m = clearance_nodes(numerics)
        s_o = v_["l_o"] * node_grading(reg.tau, numerics.grading)[0][:m]
        pr, pz, ppsi = _free_point(preg, alpha, v_["a_p"], v_["l_p"], (r0, z0), s_o)
        # the membrane node on the outer side of the free part's tangent at the same arclength
        g = ca.vertcat(g, (v_["r_o"][:m] - pr) * ca.sin(ppsi) - (out["z_int"][:m] - pz)
                       * ca.cos(ppsi))
    opts = {"print_time": False, "calc_lam_p": True,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "constr_viol_tol": 1e-11,
                      "max_iter": 300, "mu_strategy": "adaptive"}}
    solver = ca.nlpsol(f"elastic3d_{n}_{int(contact)}", "ipopt",
                       {"x": w, "p": p, "f": ca.sum1(parts), "g": g}, opts)
    shape = ca.Function("shape", [w, p], [ca.vertcat(con["r_int"], fre["r_int"]),
                                          ca.vertcat(con["dz"], z0 + fre["dz"]),
                                          v_["r_o"], out["z_int"],
                                          ca.vertcat(r0, z0, alpha, z0 + fre["z_end"])])
    g_tau, _ = node_grading(reg.tau, numerics.grading)
    return ProblemE3D(numerics, solver, ca.Function("g", [w, p], [g]), shape,
                      ca.Function("parts", [w, p], [parts]), reg, preg,
                      float(np.diff(g_tau)[0]), int(w.numel()), int(g.numel()), n_eq,
                      Variant3D("elastic", contact))


def _params(particle: ElasticVesicle3D, sigma: float, f: float,
            numerics: Numerics3D) -> np.ndarray:
    lam = decay_length(sigma)
    r_out = particle.b + numerics.far * lam
    return np.array([f, sigma, particle.stiffness_ratio, particle.reduced_volume, r_out,
                     tail_coefficient(r_out / lam)])


def _cold_guess(prob: ProblemE3D, particle: ElasticVesicle3D, sigma: float,
                f: float) -> tuple[np.ndarray, State3D]:
    """The rigid state of the free shape at f (k -> inf), its meridian split at the edge; and
    that rigid state (its solves)."""
    num, preg = prob.numerics, prob.particle_region
    rigid = particle.rigid
    st = solve_state3d(rigid, sigma, f, numerics=num)
    n, nqo = num.modes, len(prob.region.tau)
    frac = float(st.x[0]) / math.pi
    length = rigid.meridian[0]
    alpha = float(particle_meridian(rigid, np.array([frac]))[2][0])
    tau = preg.tau
    r_c, _z, psi_c = particle_meridian(rigid, frac * tau)[:3]
    r_p, _z, psi_p = particle_meridian(rigid, frac + (1.0 - frac) * tau)[:3]
    a_c = np.linalg.lstsq(np.c_[edge_cubic(tau, True)[0], preg.basis],
                          psi_c - alpha * tau, rcond=None)[0]
    a_p = np.linalg.lstsq(np.c_[edge_cubic(tau, False)[0], preg.basis],
                          psi_p - alpha - (math.pi - alpha) * tau, rcond=None)[0]
    return np.concatenate([[alpha, frac * length, (1.0 - frac) * length], a_c, a_p,
                           [0.0], st.x[1:n + 3], np.maximum(r_c, 1e-6), np.maximum(r_p, 1e-6),
                           st.x[n + 3:n + 3 + nqo]]), st


def _bounds(prob: ProblemE3D) -> tuple[np.ndarray, np.ndarray]:
    n = prob.numerics.modes
    lay = _layout(n, len(prob.particle_region.tau), len(prob.region.tau))
    lbx, ubx = np.full(prob.n_w, -np.inf), np.full(prob.n_w, np.inf)
    lbx[lay["alpha"]], ubx[lay["alpha"]] = -0.5 * math.pi, 1.5 * math.pi
    lbx[lay["l_c"]] = lbx[lay["l_p"]] = 1e-6
    lbx[lay["l_o"]] = 1e-3
    lbx[lay["r_c"]] = lbx[lay["r_p"]] = 1e-9
    lbx[lay["r_o"]] = R_MIN
    return lbx, ubx


def solve_elastic3d(particle: ElasticVesicle3D, sigma: float, f: float, *, modes: int = 40,
                    numerics: Numerics3D | None = None, guess: State3D | None = None,
                    x0: np.ndarray | None = None, contact: bool | None = None) -> ElasticState3D:
    """Minimise dE_el (units pi kappa2) of the elastic vesicle's state at wrapping degree f.

    Args:
        particle: the elastic vesicle particle.
        sigma: tension sigma-bar > 0.
        f: wrapping degree in (0, 1).
        modes / numerics: the discretisation (N modes in each of the three regions).
        guess: an earlier state to warm-start from (same numerics); ``x0`` a raw start vector;
            neither: the rigid state of the free shape (k -> inf) at f.
        contact: None (default): solve without the non-penetration rows and, if the outer
            membrane then enters the particle's free part, again from there with them (the
            membrane may rest on the free part near the edge without adhering; State3D.contact);
            True / False: with / without them only. A state whose membrane still enters the
            particle is reported as not converged.
    """
    sigma = check_sigma(sigma)
    f = check_wrapping_degree(f)
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    t0 = time.perf_counter()
    prob, build_s = timed_build(problem_elastic3d, _build, numerics, bool(contact))
    lam_g = None
    if x0 is None and guess is not None and guess.numerics == numerics and len(
            guess.x) == prob.n_w:
        x0, lam_g = guess.x, guess.lam_g
    before: tuple = ()                        # the rigid cold start's solves
    if x0 is None or len(x0) != prob.n_w:
        x0, rigid = _cold_guess(prob, particle, sigma, f)
        before, build_s = rigid.solves, build_s + rigid.build_s
    st = _solve(prob, particle, sigma, f, np.asarray(x0, dtype=float), lam_g)
    st.solves = before + st.solves
    if contact is None and st.converged and _enters(st):
        # the membrane entered the free part: solve again with the non-penetration rows
        prob, more = timed_build(problem_elastic3d, _build, numerics, True)
        st2 = _solve(prob, particle, sigma, f, st.x, None)
        st2.iterations += st.iterations
        st2.solves, build_s = st.solves + st2.solves, build_s + more
        st = st2
    if st.converged and _enters(st):
        st.converged, st.status = False, "membrane enters the particle"
    st.solve_s = time.perf_counter() - t0
    st.build_s = build_s
    return st


def clearance(state: ElasticState3D) -> np.ndarray:
    """The non-penetration rows of an elastic state (a): for each of the first
    :func:`clearance_nodes` outer-membrane nodes, its offset along the free part's outward
    normal from the free part's point at the same arclength from the contact edge (>= 0: on
    the outer side; 0 where the membrane rests on the particle)."""
    prob = problem_elastic3d(state.numerics, True)
    p = _params(state.particle, state.sigma, state.f, state.numerics)
    return np.array(prob.constraints(state.x, p)).ravel()[prob.n_eq:]


def _solve(prob: ProblemE3D, particle: ElasticVesicle3D, sigma: float, f: float,
           x0: np.ndarray, lam_g: np.ndarray | None) -> ElasticState3D:
    numerics = prob.numerics
    p = _params(particle, sigma, f, numerics)
    lbx, ubx = _bounds(prob)
    ubg = np.zeros(prob.n_g)
    ubg[prob.n_eq:] = np.inf                  # non-penetration rows (contact variant)

    def decode(run: IpoptRun) -> ElasticState3D:
        x = run.x
        pr, pz, r, z, edge = (np.array(a).ravel() for a in prob.shape(x, p))
        parts = np.array(prob.parts(x, p)).ravel().tolist()
        parts.append(-particle.stiffness_ratio * particle.free_bending(numerics.modes))
        lay = _layout(numerics.modes, len(prob.particle_region.tau), len(prob.region.tau))
        neck = float(min(r.min(), edge[0]))
        l_o = float(x[lay["l_o"]][0])
        return ElasticState3D(
            particle=particle, f=f, sigma=sigma, dE_el=float(sum(parts)),
            gamma_eq=-0.5 * run.lam_f, psi_edge=float(edge[2]), neck=neck,
            residual=run.residual, converged=run.success and run.residual < 1e-8,
            status=run.status, iterations=run.iterations, solve_s=0.0, x=x,
            lam_g=run.lam_g, numerics=numerics, r=r, z=z,
            edge=(float(edge[0]), float(edge[1])),
            resolved=neck >= NECK_NODES * prob.edge_spacing * l_o,
            parts=dict(zip(ELASTIC_PARTS, parts, strict=True)), contact=prob.n_g > prob.n_eq,
            penetration=0.0, f_contact=f, particle_r=pr, particle_z=pz,
            contact_nodes=len(prob.particle_region.tau),
            lengths=(float(x[lay["l_c"]][0]), float(x[lay["l_p"]][0])), height=float(edge[3]))

    return run_ipopt(prob.solver, prob.constraints, prob.variant, (x0, lam_g), p,
                     (lbx, ubx, np.zeros(prob.n_g), ubg), decode)


def _enters(st: ElasticState3D) -> bool:
    """True if an outer-membrane node lies inside the deformed particle's meridian section."""
    r = np.r_[0.0, st.particle_r, 0.0]
    z = np.r_[0.0, st.particle_z, st.height]
    section = np.c_[np.r_[r, -r[::-1]], np.r_[z, z[::-1]]]
    inside = points_in_polygon(np.c_[st.r, st.z], section)
    far = np.hypot(st.r - st.edge[0], st.z - st.edge[1]) > 0.02
    return bool(inside[far].any())


# ----------------------------------------------------------------------------- either kind

def solve_any3d(particle, sigma: float, f: float, *, cover: bool = False, **kwargs) -> State3D:
    """:func:`solve_elastic3d` for an :class:`ElasticVesicle3D`, else
    :func:`nlp.axisym.solve_state3d` (same arguments). ``cover`` (the membrane may lie on a
    rigid particle beyond f) applies to rigid particles only: an elastic cap's area is f."""
    if isinstance(particle, ElasticVesicle3D):
        return solve_elastic3d(particle, sigma, f, **kwargs)
    if cover:
        kwargs["cover"] = True
    return solve_state3d(particle, sigma, f, **kwargs)


def enveloped_energy(particle, sigma: float) -> float:
    """dE_el of the enveloped state f = 1 (units pi kappa2). Rigid: the whole particle's cap
    energy (:func:`nlp.axisym.cap_energy`). Elastic: the whole particle is in contact and bends
    with 1 + k at fixed area and volume, so it takes its free shape: (1 + k) B_free - k B_free
    + 2 sigma-bar = B_free + 2 sigma-bar (the closed neck adds nothing)."""
    if isinstance(particle, ElasticVesicle3D):
        return particle.free_bending() + 2.0 * sigma
    return cap_energy(particle, sigma, 1.0)


def onset_elastic3d(particle) -> float:
    """gamma-bar at which wrapping from the lower pole starts, 4 (a c)^2 k / (k + 1) with c the
    free shape's curvature at the pole (rigid, k = inf: 4 (a c)^2). The contact cap bends to
    c' and costs (1 + k) 8 c'^2 f, the particle gives up its own 8 k c^2 f there, and the rest
    of it takes the angle (c - c') rho at the cap's edge (rho^2 = 4 f) at the first-order cost
    of its bending moment, 16 k c (c - c') f; the minimum over c' is at c' = k c / (k + 1) and
    gives dE_el = 8 c^2 f k / (k + 1) (the 3D analogue of nlp.onset's kappa^2 k / (k + 1))."""
    shape = particle.rigid if isinstance(particle, ElasticVesicle3D) else particle
    c = pole_curvature(shape)
    k = particle.stiffness_ratio
    return 4.0 * c * c * (1.0 if math.isinf(k) else k / (k + 1.0))


def section(state: State3D) -> dict[str, np.ndarray]:
    """The meridian section of a state as :func:`nlp.axisym.meridian` (``particle``,
    ``contact``, ``membrane``; lengths in a); for an elastic state the deformed particle,
    shifted so that its centre of height is at z = 0 (the membrane with it)."""
    if not isinstance(state, ElasticState3D):
        return meridian(state)
    shift = 0.5 * state.height
    part = np.c_[np.r_[0.0, state.particle_r, 0.0],
                 np.r_[0.0, state.particle_z, state.height] - shift]
    cap = part[:state.contact_nodes + 1]
    edge = np.array([state.edge[0], state.edge[1] - shift])
    mem = np.r_[[edge], np.c_[state.r, state.z - shift]]
    return {"particle": part, "contact": np.r_[cap, [edge]], "membrane": mem}
