"""Axisymmetric (3D) wrapping of a rigid particle of revolution: one state as a CasADi/Ipopt NLP.

Geometry. Everything is a surface of revolution about the z axis; a meridian curve has
arclength s and tangent angle psi(s) from the r axis (dr/ds = cos psi, dz/ds = sin psi), and
principal curvatures c1 = dpsi/ds, c2 = sin psi / r. The particle is a rigid spheroid of
semi-axes (b, b, q b) (q = 1 the sphere, q > 1 prolate entering tip first, q < 1 oblate entering
face first), scaled so that its area is 4 pi a^2: lengths are in units of a. It is wrapped from
its lower pole; the contact cap ends at the polar angle theta_c of the parametrisation
r = b sin theta, z = -q b cos theta, and the wrapping degree is f = (cap area) / (4 pi a^2).

Energy unit pi kappa2. With sigma-bar = 2 sigma a^2 / kappa2 and gamma-bar = 2 gamma a^2 /
kappa2 the adhesion term is -2 gamma-bar f, so a state's equilibrium adhesion is
``gamma_eq = (1/2) d dE_el / df`` (Ipopt's multiplier of the parameter f). Terms of dE_el:

* the cap (membrane on the particle): bending int (c1 + c2)^2 r ds (the membrane's own kappa2;
  a rigid particle's bending is a constant and drops out of dE_el) and tension
  sigma-bar (int r ds - r_edge^2 / 2) (area minus projected area, divided by 2 pi);
* the outer membrane, from the contact edge (tangent continuous: it starts at the particle's
  meridian angle there) to r = R_out: int [(c1 + c2)^2 + sigma-bar (1 - cos psi)] r ds. Its
  angle is a linear part plus a sine series (:class:`nlp.fourier.SineRegion`) in tau, with
  s = L g(tau), g(tau) = (exp(mu tau) - 1) / (exp(mu) - 1) grading the nodes towards the edge;
* the far field r > R_out: the linearised membrane (del^4 - lambda^-2 del^2) h = 0,
  lambda = sqrt(2 / sigma-bar), decays like h ~ K0(r / lambda). Its energy for a slope beta at
  R_out is exactly beta^2 x K0(x) / K1(x), x = R_out / lambda (integrate by parts:
  int_x^inf t (K0^2 + K1^2) dt = x K0 K1); beta is a decision variable, so the matching of
  curvature at R_out is the NLP's natural boundary condition. Zero tension (a catenoid far
  field, no length scale) is not treated: sigma must be > 0.

Gaussian curvature: int c1 c2 dA of each surface is constant by Gauss-Bonnet as long as the
topology is fixed (the particle closed, the membrane a disc flat at its far boundary) and the
tangent is continuous at the contact edge, so it is left out; it changes only when the neck
pinches off (not modelled).

A particle can instead be given by its meridian as data (``Particle3D.meridian``: length and
sine amplitudes of its tangent angle; e.g. a vesicle's free shape from
:func:`nlp.shapes3d.vesicle_free_shape`, frozen by ``Particle3D.rigid_vesicle``): theta_c / pi
is then the cap's fraction of the meridian's arclength, and there are no non-penetration rows (a
crossing is reported as not converged).

Public: :class:`Particle3D`, :class:`Numerics3D`, :func:`solve_state3d` (:class:`State3D`),
:func:`cap_energy`, :func:`meridian`, :func:`particle_meridian`, :func:`check_sigma`; for
nlp.elastic3d's NLP too: :func:`run_ipopt` (one Ipopt call, :class:`IpoptRun`, its
:class:`nlp.cost.Solve` record with a :class:`Variant3D`) and :func:`timed_build`. Profiles
and transitions are in :mod:`nlp.continuation3d`, the particle shapes in :mod:`nlp.shapes3d`.

Decision variables: theta_c, the outer amplitudes, beta, the outer arclength L and r at the
outer nodes (and z, in the non-penetration variant); constraints: cap area = 4 pi f,
r(L) = R_out, the node positions equal to the integrated angles, r >= R_MIN and, in the
non-penetration variant (spheroids, used only when a plain solve enters the particle), every
outer node outside the particle ((r/b)^2 + (z/qb)^2 >= 1). Parameters (one solver per
:class:`Numerics3D` and variant, cached): f, sigma-bar, q, R_out, the tail coefficient
x K0/K1, v, k (reserved for elastic particles), the lower pole's height and a general meridian.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TypeVar

import casadi as ca
import numpy as np

from .cost import Solve
from .fourier import SineRegion, gauss_legendre, integration_matrix
from .geometry import points_in_polygon
from .shapes3d import AREA_NODES, spheroid_scale, vesicle_free_shape
from .validation import check_modes, check_tension, check_wrapping_degree

#: Outer membrane nodes must keep this distance from the axis (a).
R_MIN = 1e-4
#: A state is resolved while its neck is at least this many node spacings (at the edge) wide:
#: at sigma-bar = 2 (modes 40, 80) gamma_eq is within 5e-4 of the converged value above it.
NECK_NODES = 5.0
#: A solve without non-penetration rows whose nodes enter the particle by more than this (in
#: 1 - (r/b)^2 - (z/qb)^2, about twice the depth in b) is solved again with them.
PENETRATION_TOL = 1e-7
#: The terms of dE_el in State3D.parts (units pi kappa2).
PARTS = ("cap_bending", "cap_tension", "outer_bending", "outer_tension", "far_field")
#: Sine modes of a general rigid meridian (Particle3D.meridian).
SHAPE_MODES3D = 40
#: Parameter layout of every axisymmetric NLP (then the meridian block, SHAPE_MODES3D + 1).
PARAMS = ("f", "sigma", "q", "r_out", "tail", "v", "k", "z_pole")
GEOMETRY = "axisymmetric"


# ----------------------------------------------------------------------------- helpers

def bessel_k(nu: int, x: float) -> float:
    """Modified Bessel function K_nu(x), x > 0, from K_nu(x) = int_0^inf exp(-x cosh t)
    cosh(nu t) dt by the trapezoid rule (spectrally accurate for this integrand)."""
    if not x > 0:
        raise ValueError(f"bessel_k needs x > 0, got {x!r}")
    t_max = math.acosh(max(1.0, 745.0 / x + 1.0))
    t = np.linspace(0.0, t_max, 4001)
    y = np.exp(-x * np.cosh(t)) * np.cosh(nu * t)
    h = t[1] - t[0]
    return float(h * (y.sum() - 0.5 * (y[0] + y[-1])))


def tail_coefficient(x: float) -> float:
    """Far-field energy per beta^2 (units pi kappa2) beyond R_out = x lambda: x K0(x)/K1(x)."""
    return x * bessel_k(0, x) / bessel_k(1, x)


def decay_length(sigma: float) -> float:
    """lambda = sqrt(kappa2 / sigma) in units of a: sqrt(2 / sigma-bar)."""
    return math.sqrt(2.0 / sigma)



@dataclass(frozen=True)
class Particle3D:
    """A rigid particle of revolution of area 4 pi a^2.

    By default the spheroid of aspect ratio q = (polar / equatorial semi-axis): q = 1 is the
    sphere of radius a; q > 1 prolate (enters tip first), q < 1 oblate (enters face first).
    With ``meridian`` = (L, b_1, ..., b_M) it is instead the frozen shape whose meridian has
    length L and tangent angle psi(tau) = pi tau + sum b_m sin(pi m tau), tau = s / L, from the
    lower pole (e.g. a vesicle's free shape: :meth:`rigid_vesicle`); ``aspect_ratio`` is then
    only a label (height / width).
    """

    aspect_ratio: float = 1.0
    meridian: tuple[float, ...] | None = None
    label_v: float | None = None

    def __post_init__(self) -> None:
        q = self.aspect_ratio
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not (
                math.isfinite(q) and 0.05 <= q <= 20.0):
            raise ValueError(f"aspect_ratio must be a number in [0.05, 20], got {q!r}")
        object.__setattr__(self, "aspect_ratio", float(q))
        if self.meridian is not None:
            mer = tuple(float(x) for x in self.meridian)
            if len(mer) != SHAPE_MODES3D + 1 or not mer[0] > 0:
                raise ValueError(f"meridian must be (length > 0, {SHAPE_MODES3D} amplitudes)")
            object.__setattr__(self, "meridian", mer)

    @classmethod
    def rigid_vesicle(cls, v: float, family: str = "prolate") -> Particle3D:
        """The rigid particle frozen in the free shape of a vesicle of reduced volume v
        (:func:`vesicle_free_shape` at SHAPE_MODES3D modes)."""
        sh = vesicle_free_shape(v, family, modes=SHAPE_MODES3D)
        if not sh.converged:
            raise RuntimeError(f"no converged {family} free shape at v = {v}")
        height = float(sh.z.max() - sh.z.min())
        width = 2.0 * float(sh.r.max())
        return cls(min(20.0, max(0.05, height / width)), (sh.length, *sh.amplitudes),
                   float(v))

    @property
    def general(self) -> bool:
        """True for a meridian given as data (not a spheroid)."""
        return self.meridian is not None

    @property
    def b(self) -> float:
        """Equatorial radius (a): the largest distance from the axis."""
        if self.general:
            return float(_meridian_np(self, np.linspace(0.0, 1.0, 801))[0].max())
        return spheroid_scale(self.aspect_ratio)

    @property
    def stiffness_ratio(self) -> float:
        """k = kappa1/kappa2: inf (rigid)."""
        return math.inf

    @property
    def reduced_volume(self) -> float:
        """v = V / (4 pi a^3 / 3) (q b^3 for a spheroid, 1 for the sphere): the table's v."""
        if self.general:
            return float(self.label_v)
        return self.aspect_ratio * self.b ** 3


def _meridian_np(particle: Particle3D, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """r, z (lower pole at z = 0), psi, c1, c2 of a general meridian at tau (numpy)."""
    length, amps = particle.meridian[0], np.array(particle.meridian[1:])
    m = np.arange(1, len(amps) + 1)
    t, w = gauss_legendre(64)

    def psi_at(x):
        return np.pi * x + np.sin(np.pi * np.multiply.outer(x, m)) @ amps

    tau = np.asarray(tau, dtype=float)
    inner = np.multiply.outer(tau, t)                       # tau x 64
    r = length * tau * (np.cos(psi_at(inner)) @ w)
    z = length * tau * (np.sin(psi_at(inner)) @ w)
    psi = psi_at(tau)
    c1 = (np.pi + np.cos(np.pi * np.multiply.outer(tau, m)) @ (np.pi * m * amps)) / length
    with np.errstate(divide="ignore", invalid="ignore"):
        c2 = np.where(r > 1e-12, np.sin(psi) / np.where(r > 1e-12, r, 1.0), c1)
    return r, z, psi, c1, c2


@dataclass(frozen=True)
class Numerics3D:
    """Discretisation of the axisymmetric NLP (one solver per distinct value).

    Attributes:
        modes: sine modes N of the outer membrane.
        nodes: its Gauss nodes (default N + 24), 8 per panel.
        cap_nodes: Gauss nodes on the contact cap (in theta; default 48).
        far: the outer domain ends at R_out = b + far * lambda (b the equatorial radius).
        grading: mu of the node grading s = L (exp(mu tau) - 1)/(exp(mu) - 1) (0 = uniform).
    """

    modes: int = 40
    nodes: int | None = None
    cap_nodes: int = 48
    far: float = 4.0
    grading: float = 3.0

    def __post_init__(self) -> None:
        check_modes(self.modes)
        if self.nodes is None:
            object.__setattr__(self, "nodes", self.modes + 24)
        if not self.far > 0:
            raise ValueError(f"far must be > 0 (outer domain size in decay lengths), got "
                             f"{self.far!r}")
        if not 0.0 <= self.grading <= 12.0:
            raise ValueError(f"grading must be in [0, 12], got {self.grading!r}")


@dataclass(frozen=True)
class Variant3D:
    """Which axisymmetric NLP a solve used (:class:`nlp.cost.Solve`): ``kind`` ``"rigid"``
    (:func:`problem3d`) or ``"elastic"`` (:func:`nlp.elastic3d.problem_elastic3d`), with the
    non-penetration rows (``contact``), with the rigid meridian as data (``general``)."""

    kind: str
    contact: bool = False
    general: bool = False


@dataclass(frozen=True)
class Problem3D:
    """A built axisymmetric NLP: the Ipopt solver and what decodes its results."""

    numerics: Numerics3D
    contact: bool
    solver: ca.Function
    constraints: ca.Function       # (w, p) -> g
    radii: ca.Function             # (w, p) -> r at the nodes integrated from the angles
    shape: ca.Function             # (w, p) -> r, z, psi at the outer nodes; (r0, z0, alpha, b)
    parts: ca.Function             # (w, p) -> the terms of dE_el (State3D.parts)
    region: SineRegion = field(repr=False)
    edge_spacing: float = 0.0      # node spacing at the contact edge per unit outer length
    n_w: int = 0
    n_g: int = 0
    n_eq: int = 0
    n_r: int = 0                   # nodes: r (then z, contact variant) are the last variables
    variant: Variant3D = Variant3D("rigid")


def node_grading(tau: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """g(tau) and g'(tau) of the outer membrane's node grading
    g = (exp(mu tau) - 1) / (exp(mu) - 1) (mu = 0: uniform)."""
    if mu == 0.0:
        return tau.copy(), np.ones_like(tau)
    den = math.expm1(mu)
    return np.expm1(mu * tau) / den, mu * np.exp(mu * tau) / den


def outer_membrane(numerics: Numerics3D, reg: SineRegion, edge: tuple, var: tuple, r,
                   sigma, tail, cubic=None) -> dict:
    """The outer membrane's terms (CasADi SX or MX), from the contact edge to R_out.

    Args:
        numerics: its discretisation (grading); ``reg`` its SineRegion.
        edge: (r0, z0, alpha) at the contact edge (alpha: the tangent angle there).
        var: (amps, beta, length): its sine amplitudes, end angle and arclength.
        r: the node radii (decision variables tied to ``r_int`` by equality rows).
        sigma: sigma-bar; ``tail``: the far-field coefficient x K0(x) / K1(x).
        cubic: optional coefficient of (1 - tau)^3 - (1 - tau) added to the angle (its second
            derivative is free at the edge, where the sine series' vanishes).
    Returns: psi, r_int, z_int (node angles and positions integrated from the edge), r_end
    (r at the end), bending, tension and far_field (units pi kappa2).
    """
    r0, z0, alpha = edge
    amps, beta, length = var
    g_tau, dg_tau = node_grading(reg.tau, numerics.grading)
    jpi = np.pi * np.arange(1, reg.modes + 1)
    dbasis = np.cos(np.outer(reg.tau, jpi)) * jpi[None, :]     # d/dtau of the sine basis
    psi = reg.angles(alpha, beta, amps)
    dpsi = (beta - alpha) + ca.mtimes(dbasis, amps)            # d psi / d tau
    if cubic is not None:
        u = 1.0 - reg.tau
        psi, dpsi = psi + cubic * (u ** 3 - u), dpsi + cubic * (1.0 - 3.0 * u ** 2)
    ds = length * dg_tau                                       # d s / d tau at the nodes
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    mean = dpsi / ds + spsi / r
    return {"psi": psi, "r_int": r0 + length * reg.cumulate(cpsi * dg_tau),
            "z_int": z0 + length * reg.cumulate(spsi * dg_tau),
            "r_end": r0 + length * ca.dot(reg.weights, cpsi * dg_tau),
            "bending": ca.dot(reg.weights, mean * mean * r * ds),
            "tension": sigma * ca.dot(reg.weights, (1.0 - cpsi) * r * ds),
            "far_field": tail * beta * beta}


def _spheroid_terms(theta, q, b):
    """Meridian of the spheroid at polar angles theta: r, z, psi, c1, c2 and ds/dtheta."""
    st, ct = ca.sin(theta), ca.cos(theta)
    d2 = ct * ct + q * q * st * st
    speed = b * ca.sqrt(d2)
    c1 = q / (b * d2 * ca.sqrt(d2))
    c2 = q / (b * ca.sqrt(d2))
    return b * st, -q * b * ct, ca.atan2(q * st, ct), c1, c2, speed


def problem3d(numerics: Numerics3D, contact: bool = False, general: bool = False) -> Problem3D:
    """Build (once per ``numerics`` and variant, cached) the NLP of an axisymmetric
    rigid-particle state; ``contact`` adds the non-penetration rows (every outer node outside
    the particle), used only when a solve without them lets the membrane enter the particle;
    ``general`` takes the particle's meridian from the parameters (Particle3D.meridian; no
    non-penetration rows: a crossing is reported as not converged)."""
    if contact and general:
        raise ValueError("non-penetration rows exist for spheroids only")
    return _build(numerics, bool(contact), bool(general))


@lru_cache(maxsize=16)
def _build(numerics: Numerics3D, contact: bool, general: bool) -> Problem3D:
    n = numerics.modes
    reg = SineRegion(n, numerics.nodes)
    tau = reg.tau
    g_tau, _dg = node_grading(tau, numerics.grading)

    p = ca.SX.sym("p", len(PARAMS) + SHAPE_MODES3D + 1)
    par = {name: p[i] for i, name in enumerate(PARAMS)}
    f, sigma, q = par["f"], par["sigma"], par["q"]
    nq = len(tau)
    w = ca.SX.sym("w", n + 3 + (2 if contact else 1) * nq)
    theta_c, amps, beta, length = w[0], w[1:n + 1], w[n + 1], w[n + 2]
    # r (and, with the non-penetration rows, z) at the outer nodes are variables tied to the
    # angles by equality rows, so that the Lagrangian's Hessian stays O(nodes * modes^2): as
    # cumulative integrals inside the energy and the contact rows they cost O(nodes^2 modes^2)
    r = w[n + 3:n + 3 + nq]

    # particle scale b from its area (Gauss quadrature, symbolic in q)
    ta, wa = gauss_legendre(AREA_NODES)
    tha = math.pi * ta
    b = ca.sqrt(2.0 / (math.pi * ca.dot(wa, np.sin(tha) * ca.sqrt(np.cos(tha) ** 2
                                                                   + q * q * np.sin(tha) ** 2))))
    # contact cap
    tc, wc = gauss_legendre(numerics.cap_nodes)
    if not general:
        th = theta_c * tc
        r_c, _z_c, _psi_c, c1_c, c2_c, sp_c = _spheroid_terms(th, q, b)
        cap_area = theta_c * ca.dot(wc, r_c * sp_c)            # cap area / (2 pi)
        r0, z0, alpha, _c1, _c2, _sp = _spheroid_terms(theta_c, q, b)
        cap_bend = theta_c * ca.dot(wc, (c1_c + c2_c) ** 2 * r_c * sp_c)
    else:
        # the meridian as data: theta_c / pi is the cap's fraction of its arclength
        shape = p[len(PARAMS):]
        lp, bm = shape[0], shape[1:]
        mpi = np.pi * np.arange(1, SHAPE_MODES3D + 1)
        frac = theta_c / math.pi

        def angle(t):
            return math.pi * t + ca.mtimes(ca.sin(ca.mtimes(t, mpi[None, :])), bm)

        t_nodes = frac * tc
        psi_c = angle(t_nodes)
        c1_c = (math.pi + ca.mtimes(ca.cos(ca.mtimes(t_nodes, mpi[None, :])), mpi * bm)) / lp
        cumul = integration_matrix(numerics.cap_nodes)
        r_c = lp * frac * ca.mtimes(cumul, ca.cos(psi_c))
        c2_c = ca.sin(psi_c) / r_c
        cap_area = lp * frac * ca.dot(wc, r_c)
        r0 = lp * frac * ca.dot(wc, ca.cos(psi_c))
        z0 = par["z_pole"] + lp * frac * ca.dot(wc, ca.sin(psi_c))
        alpha = angle(frac)
        cap_bend = lp * frac * ca.dot(wc, (c1_c + c2_c) ** 2 * r_c)
        b = r0                               # only the (unused) non-penetration rows need it
    cap_tens = sigma * (cap_area - r0 * r0 / 2.0)

    # outer membrane
    out = outer_membrane(numerics, reg, (r0, z0, alpha), (amps, beta, length), r, sigma,
                         par["tail"])
    psi, r_int, z_int, r_end = out["psi"], out["r_int"], out["z_int"], out["r_end"]
    out_bend, out_tens, tail = out["bending"], out["tension"], out["far_field"]
    z = w[n + 3 + nq:] if contact else z_int
    energy = cap_bend + cap_tens + out_bend + out_tens + tail

    outside = (r / b) ** 2 + (z / (q * b)) ** 2 - 1.0    # > 0: the node is outside the particle
    rows = [cap_area - 2.0 * f, r_end - par["r_out"], r - r_int]
    g = ca.vertcat(*rows, z - z_int, outside) if contact else ca.vertcat(*rows)
    nlp = {"x": w, "p": p, "f": energy, "g": g}
    opts = {"print_time": False, "calc_lam_p": True,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "constr_viol_tol": 1e-11,
                      "max_iter": 200, "mu_strategy": "adaptive"}}
    solver = ca.nlpsol(f"axisym_{n}_{int(contact)}_{int(general)}", "ipopt", nlp, opts)
    return Problem3D(numerics, contact, solver, ca.Function("g", [w, p], [g]),
                     ca.Function("radii", [w, p], [ca.vertcat(r_int, z_int)]),
                     ca.Function("shape", [w, p], [r, z, psi, ca.vertcat(r0, z0, alpha, b),
                                                   outside]),
                     ca.Function("parts", [w, p], [ca.vertcat(cap_bend, cap_tens, out_bend,
                                                              out_tens, tail)]),
                     reg, float(np.diff(g_tau)[0]), int(w.numel()), int(g.numel()),
                     2 + (2 if contact else 1) * nq, nq, Variant3D("rigid", contact, general))


def check_sigma(sigma: object) -> float:
    """sigma-bar > 0 (a clear error at 0: the catenoid far field is not treated)."""
    if isinstance(sigma, (int, float)) and not isinstance(sigma, bool) and sigma == 0:
        raise ValueError("sigma = 0: the axisymmetric far field at zero tension (a catenoid) "
                         "is not implemented; use sigma > 0")
    return check_tension(sigma)



# ----------------------------------------------------------------------------- the state

@dataclass
class State3D:
    """One solved axisymmetric state. Energies in pi kappa2, lengths in a, angles in rad.

    Attributes:
        dE_el: E_el(f) - E_el(flat membrane, free particle).
        gamma_eq: (1/2) d dE_el/df (the gamma-bar at which this state is in equilibrium).
        psi_edge: the membrane's tangent angle at the contact edge.
        neck: smallest distance of the outer membrane from the axis (a).
        resolved: the neck is at least ``NECK_NODES`` node spacings wide (below that the
            narrowing neck near full wrapping is under-resolved and gamma_eq unreliable).
        residual: max constraint violation re-evaluated at the solution.
        parts: the terms of dE_el (``PARTS``): cap bending and tension, outer membrane
            bending and tension, far field.
        converged: Ipopt succeeded and residual < 1e-8 (non-penetration included when the
            ``contact`` rows are on; without them ``penetration`` is below PENETRATION_TOL).
        iterations: Ipopt iterations of the state's own NLP (a re-solve with the
            non-penetration rows included); solve_s: wall time of the state's solve (s).
        solves: every Ipopt solve it took (:class:`nlp.cost.Solve`, in order: an elastic
            state's cold start from the rigid state included); build_s: of solve_s, building
            NLPs (s; 0 when every NLP it used was built before, in this process).
    """

    particle: Particle3D
    f: float
    sigma: float
    dE_el: float
    gamma_eq: float
    psi_edge: float
    neck: float
    residual: float
    converged: bool
    status: str
    iterations: int
    solve_s: float
    x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    numerics: Numerics3D = field(repr=False)
    r: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    edge: tuple[float, float] = (0.0, 0.0)
    resolved: bool = True
    parts: dict = field(default_factory=dict, repr=False)
    contact: bool = False          # solved with the non-penetration rows
    penetration: float = 0.0       # max of 1 - (r/b)^2 - (z/qb)^2 over the outer nodes (>= 0)
    f_contact: float = math.nan    # the cap's area / 4 pi: f, or more where the membrane lies
    solves: tuple[Solve, ...] = field(default=(), repr=False)
    build_s: float = 0.0

    def outer_sines(self) -> tuple[np.ndarray, float]:
        """The outer membrane's sine amplitudes of its tangent angle and its end angle beta."""
        n = self.numerics.modes
        return self.x[1:n + 1], float(self.x[n + 1])


def _params(particle: Particle3D, sigma: float, f: float, numerics: Numerics3D) -> np.ndarray:
    lam = decay_length(sigma)
    r_out = _equator(particle) + numerics.far * lam
    shape = np.zeros(SHAPE_MODES3D + 1)
    z_pole = 0.0
    if particle.general:
        shape[:] = particle.meridian
        z_pole = -_height(particle) / 2.0
    return np.r_[f, sigma, particle.aspect_ratio, r_out, tail_coefficient(r_out / lam),
                 1.0, 0.0, z_pole, shape]


@lru_cache(maxsize=64)
def _equator(particle: Particle3D) -> float:
    return particle.b


@lru_cache(maxsize=64)
def _height(particle: Particle3D) -> float:
    return float(_meridian_np(particle, np.array([1.0]))[1][0])


def edge_angle(particle: Particle3D, f: float) -> tuple[float, float]:
    """Polar angle theta_c of the contact edge at wrapping degree f, and the meridian's tangent
    angle there (numpy quadrature and bisection, for guesses and checks). For a general
    meridian theta_c is pi times the cap's fraction of the meridian's arclength."""
    if particle.general:
        lo, hi = 0.0, 1.0
        tg, wg = gauss_legendre(96)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            area = particle.meridian[0] * mid * float(
                np.dot(wg, _meridian_np(particle, mid * tg)[0]))
            lo, hi = (mid, hi) if area < 2.0 * f else (lo, mid)
        frac = 0.5 * (lo + hi)
        return math.pi * frac, float(_meridian_np(particle, np.array([frac]))[2][0])
    q, b = particle.aspect_ratio, particle.b
    tc, wc = gauss_legendre(96)

    def cap(theta: float) -> float:
        th = theta * tc
        return theta * float(np.dot(wc, b * np.sin(th) * b * np.sqrt(
            np.cos(th) ** 2 + q * q * np.sin(th) ** 2)))

    lo, hi = 0.0, math.pi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cap(mid) < 2.0 * f else (lo, mid)
    th = 0.5 * (lo + hi)
    return th, math.atan2(q * math.sin(th), math.cos(th))


def _cold_guess(prob: Problem3D, particle: Particle3D, sigma: float, f: float,
                p: np.ndarray) -> np.ndarray:
    """The membrane leaving the edge at angle alpha and relaxing to 0 like exp(-s/lambda)."""
    num = prob.numerics
    theta_c, alpha = edge_angle(particle, f)
    lam = decay_length(sigma)
    r0 = (float(_meridian_np(particle, np.array([theta_c / math.pi]))[0][0])
          if particle.general else particle.b * math.sin(theta_c))
    length = p[PARAMS.index("r_out")] - r0 + lam * abs(alpha) * 0.5
    reg = prob.region
    g_tau, _ = node_grading(reg.tau, num.grading)
    psi = alpha * np.exp(-length * g_tau / lam)
    beta = float(alpha * math.exp(-length / lam))
    lin = alpha + (beta - alpha) * reg.tau
    amps, *_ = np.linalg.lstsq(reg.basis, psi - lin, rcond=None)
    x = np.concatenate([[theta_c], amps, [beta, length], np.zeros(prob.n_r)])
    return _to_layout(prob, x, p)


def _to_layout(prob: Problem3D, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A start vector of either variant in the layout of ``prob``: the node positions are
    recomputed from the angles (exact for a solution), z appended or dropped."""
    head = x[:prob.numerics.modes + 3]
    pos = np.array(prob.radii(np.concatenate([head, np.zeros(prob.n_w - len(head))]),
                              p)).ravel()
    tail = pos if prob.contact else pos[:prob.n_r]
    return np.concatenate([head, tail])


def solve_state3d(particle: Particle3D, sigma: float, f: float, *, modes: int = 40,
                  numerics: Numerics3D | None = None, guess: State3D | None = None,
                  x0: np.ndarray | None = None, cover: bool = False) -> State3D:
    """Minimise dE_el of the axisymmetric state at wrapping degree f (units pi kappa2).

    Args:
        particle: the rigid particle of revolution.
        sigma: tension sigma-bar > 0 (zero tension is not treated: module docstring).
        f: wrapping degree in (0, 1).
        modes / numerics: the discretisation.
        guess: an earlier state to warm-start from (same numerics); ``x0`` a raw start vector.
        cover: the membrane may lie on the particle beyond the adhered cap f without adhering
            (cap area >= 4 pi f, an inequality): a rigid particle's lying stretch costs exactly
            the cap energy, so the contact edge moves to where the membrane leaves the particle
            (``State3D.f_contact``) and gamma_eq is 0 while it lies beyond f.
    """
    sigma = check_sigma(sigma)
    f = check_wrapping_degree(f)
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    t0 = time.perf_counter()
    contact = False
    lam_g = None
    gen = particle.general
    build_s = 0.0
    if x0 is None:
        if guess is not None and guess.numerics == numerics:
            x0, lam_g, contact = guess.x, guess.lam_g, guess.contact
        else:
            prob, build_s = timed_build(problem3d, _build, numerics, False, gen)
            x0 = _cold_guess(prob, particle, sigma, f, _params(particle, sigma, f, numerics))
    prob, more = timed_build(problem3d, _build, numerics, contact and not gen, gen)
    st = _solve(prob, particle, sigma, f, x0, lam_g, cover)
    if gen:
        st.penetration = 0.0                      # measured for spheroids only
        if _enters(particle, st):
            st.converged, st.status = False, "membrane enters the particle"
    elif not contact and st.penetration > PENETRATION_TOL:
        # the membrane entered the particle: solve again with the non-penetration rows
        prob, extra = timed_build(problem3d, _build, numerics, True, False)
        more += extra
        st2 = _solve(prob, particle, sigma, f, st.x, None, cover)
        st2.iterations += st.iterations
        st2.solves = st.solves + st2.solves
        st = st2
    st.solve_s = time.perf_counter() - t0
    st.build_s = build_s + more
    return st


def _enters(particle: Particle3D, st: State3D) -> bool:
    """A general meridian has no non-penetration rows: True if an outer-membrane node lies
    inside the particle's meridian section (ray casting on the closed section)."""
    r, z = _meridian_np(particle, np.linspace(0.0, 1.0, 721))[:2]
    z = z - _height(particle) / 2.0
    section = np.c_[np.r_[r, -r[::-1]], np.r_[z, z[::-1]]]
    inside = points_in_polygon(np.c_[st.r, st.z], section)
    return bool(inside[np.hypot(st.r - st.edge[0], st.z - st.edge[1]) > 0.02].any())


def _solve(prob: Problem3D, particle: Particle3D, sigma: float, f: float, x0: np.ndarray,
           lam_g: np.ndarray | None, cover: bool = False) -> State3D:
    numerics = prob.numerics
    p = _params(particle, sigma, f, numerics)
    n = numerics.modes
    lbx = np.full(prob.n_w, -np.inf)
    ubx = np.full(prob.n_w, np.inf)
    lbx[0], ubx[0] = 0.0, math.pi
    lbx[n + 2] = 1e-3
    lbx[n + 3:n + 3 + prob.n_r] = R_MIN
    lbg = np.zeros(prob.n_g)
    ubg = np.zeros(prob.n_g)
    ubg[prob.n_eq:] = np.inf                  # non-penetration rows (contact variant)
    if cover:
        ubg[0] = np.inf                       # cap area >= 4 pi f: may lie beyond f
    if len(x0) != prob.n_w:
        x0, lam_g = _to_layout(prob, x0, p), None

    def decode(run: IpoptRun) -> State3D:
        x, g = run.x, run.g
        r, z, psi, edge, outside = (np.array(a).ravel() for a in prob.shape(x, p))
        neck = float(min(r.min(), edge[0]))
        resolved = neck >= NECK_NODES * prob.edge_spacing * float(x[n + 2])
        return State3D(particle, f, sigma, run.objective, -0.5 * run.lam_f, float(edge[2]),
                       neck, run.residual, run.success and run.residual < 1e-8, run.status,
                       run.iterations, 0.0, x, run.lam_g, numerics, r, z,
                       (float(edge[0]), float(edge[1])), resolved,
                       dict(zip(PARTS, np.array(prob.parts(x, p)).ravel().tolist(),
                                strict=True)),
                       prob.contact, float(max(0.0, -outside.min())), f + 0.5 * float(g[0]))

    return run_ipopt(prob.solver, prob.constraints, prob.variant, (x0, lam_g), p,
                     (lbx, ubx, lbg, ubg), decode)


#: What :func:`run_ipopt` decodes a solution into (a state with a ``solves`` field).
S = TypeVar("S", bound=State3D)


@dataclass(frozen=True)
class IpoptRun:
    """One Ipopt call's solution: the variables ``x``, the constraints' multipliers ``lam_g``,
    the multiplier of the parameter f (``lam_f``, the first parameter), the objective, the
    constraint values ``g`` at x, their largest violation of [lbg, ubg] (``residual``), and
    Ipopt's success, return status and iterations."""

    x: np.ndarray
    lam_g: np.ndarray
    lam_f: float
    objective: float
    g: np.ndarray
    residual: float
    success: bool
    status: str
    iterations: int


def run_ipopt(solver: ca.Function, constraints: ca.Function, variant: Variant3D,
              start: tuple[np.ndarray, np.ndarray | None], p: np.ndarray,
              bounds: tuple[np.ndarray, ...], decode: Callable[[IpoptRun], S]) -> S:
    """One Ipopt solve of an axisymmetric NLP (rigid or elastic): ``solver`` from ``start`` =
    (x0, lam_g0 or None; a lam_g0 of another length is dropped) at parameters ``p`` within
    ``bounds`` = (lbx, ubx, lbg, ubg); ``constraints`` (w, p) -> g re-evaluates the rows at the
    solution. Returns ``decode`` of the :class:`IpoptRun`, carrying this solve's
    :class:`nlp.cost.Solve` record (Ipopt, Hessian and decoding seconds) as its ``solves``."""
    x0, lam_g = start
    lbx, ubx, lbg, ubg = bounds
    args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if lam_g is not None and len(lam_g) == len(lbg):
        args["lam_g0"] = lam_g
    t0 = time.perf_counter()
    sol = solver(**args)
    t1 = time.perf_counter()
    stats = solver.stats()
    x = np.array(sol["x"]).ravel()
    g = np.array(constraints(x, p)).ravel()
    viol = np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)
    run = IpoptRun(x, np.array(sol["lam_g"]).ravel(), float(np.array(sol["lam_p"]).ravel()[0]),
                   float(sol["f"]), g, float(viol.max()), bool(stats["success"]),
                   str(stats["return_status"]), int(stats.get("iter_count", 0)))
    state = decode(run)
    state.solves = (Solve(variant, run.iterations, ipopt_s=t1 - t0,
                          decode_s=time.perf_counter() - t1,
                          hessian_s=float(stats.get("t_wall_nlp_hess_l", 0.0))),)
    return state


#: What an NLP builder returns (:func:`timed_build`).
P = TypeVar("P")


def timed_build(make: Callable[..., P], cached: Callable, *args: object) -> tuple[P, float]:
    """``make(*args)`` and the seconds it spent building NLPs (s): its time if ``cached``, the
    ``functools.lru_cache`` builder behind it, missed (built a new NLP), else 0."""
    misses, t0 = cached.cache_info().misses, time.perf_counter()
    out = make(*args)
    return out, (time.perf_counter() - t0 if cached.cache_info().misses > misses else 0.0)


# ----------------------------------------------------------------------------- closed forms

def cap_energy(particle: Particle3D, sigma: float, f: float, nodes: int = 200) -> float:
    """dE_el of the contact cap alone (units pi kappa2), by numpy quadrature: bending
    int (c1 + c2)^2 r ds plus sigma-bar (cap area / 2 pi - r_edge^2 / 2). For the sphere
    8 f + 2 sigma-bar f^2. At f = 1 this is the enveloped state (the closed neck adds nothing)."""
    theta_c = math.pi if f >= 1.0 else edge_angle(particle, f)[0]
    if particle.general:
        t, w = gauss_legendre(nodes)
        frac = theta_c / math.pi
        r, _z, _psi, c1, c2 = _meridian_np(particle, frac * t)
        scale = particle.meridian[0] * frac
        r_edge = float(_meridian_np(particle, np.array([frac]))[0][0])
        return (scale * float(np.dot(w, (c1 + c2) ** 2 * r))
                + sigma * (scale * float(np.dot(w, r)) - r_edge ** 2 / 2.0))
    q, b = particle.aspect_ratio, particle.b
    t, w = gauss_legendre(nodes)
    th = theta_c * t
    d2 = np.cos(th) ** 2 + q * q * np.sin(th) ** 2
    r, speed = b * np.sin(th), b * np.sqrt(d2)
    mean = q / (b * d2 ** 1.5) + q / (b * np.sqrt(d2))
    bend = theta_c * float(np.dot(w, mean ** 2 * r * speed))
    area = theta_c * float(np.dot(w, r * speed))
    return bend + sigma * (area - (b * math.sin(theta_c)) ** 2 / 2.0)



def particle_meridian(particle: Particle3D, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """r, z (lower pole at z = 0), psi, c1, c2 at parameters ``tau`` in [0, 1] (pole to pole)
    of a particle given by its meridian (``particle.general``; lengths in a)."""
    return _meridian_np(particle, tau)


def pole_curvature(particle) -> float:
    """dpsi/ds at the lower pole (1/a): q / b for a spheroid (b, b, q b), the meridian's value
    for a particle given by its meridian (``general``, also an elastic vesicle's free shape);
    < 0 where the particle is concave there (a biconcave shape)."""
    if particle.general:
        return float(particle_meridian(particle, np.array([0.0]))[3][0])
    return particle.aspect_ratio / particle.b


def meridian(state: State3D, points: int = 181) -> dict[str, np.ndarray]:
    """The meridian section of a state (lengths in a, r >= 0): ``particle`` (points x 2, pole
    to pole, r and z), ``contact`` (the cap from the lower pole to the edge) and ``membrane``
    (from the contact edge to R_out, at the solver's nodes). Mirror r -> -r for a full
    section."""
    particle = state.particle
    theta_c = float(state.x[0])          # the contact edge (beyond f where the membrane lies)
    th = np.linspace(0.0, math.pi, points)
    tc = np.linspace(0.0, theta_c, max(2, int(points * theta_c / math.pi)))
    if particle.general:
        shift = _height(particle) / 2.0
        r, z = _meridian_np(particle, th / math.pi)[:2]
        part = np.c_[r, z - shift]
        r, z = _meridian_np(particle, tc / math.pi)[:2]
        cap = np.c_[r, z - shift]
    else:
        q, b = particle.aspect_ratio, particle.b
        part = np.c_[b * np.sin(th), -q * b * np.cos(th)]
        cap = np.c_[b * np.sin(tc), -q * b * np.cos(tc)]
    mem = np.r_[[state.edge], np.c_[state.r, state.z]]
    return {"particle": part, "contact": cap, "membrane": mem}
