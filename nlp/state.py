"""The NLP of one wrapping state at fixed wrapping degree f, and the `State` it returns.

Geometry (docs/model.md §1-2). Lengths in a = L/(2 pi), energies in kappa2/a. The membrane runs
from the far left to the far right; the particle sits on it and is traversed counterclockwise:

* region 3 (contact, length 2 pi f): psi from alpha_L (left contact edge, at the origin) to
  alpha_R (right contact edge); membrane and particle coincide there, bending rigidity k + 1;
* region 1 (free particle, length 2 pi (1 - f)): psi from alpha_R to alpha_L + 2 pi, rigidity k;
* region 2 (outer membrane), left and right: a Fourier "near" segment next to each contact edge,
  rigidity 1, tension sigma-bar. Two far-field treatments (``outer``):

  - ``"tail"`` (default): the near segment has a fixed length ``outer_length``; beyond it the
    membrane is free, so it is exactly the semi-infinite solution of docs/model.md §4 with the angle
    beta at the junction, of energy 4 sqrt(2 sigma) sin^2(beta/4). Exponentially exact far field.
  - ``"paper"``: the paper's choice. psi = 0 at the far end (beta = 0), the segment length is a
    decision variable fixed by a prescribed horizontal projection (20 a).

Decision variables: the sine amplitudes of every region, the edge angles and (paper) the outer
lengths; the rigid particle instead has its rotation theta and the arclength s0 of the contact
start on its frozen contour. Parameters (never rebuilt): f, v, k, sigma, the contact centre of a
symmetric rigid state, the rigid shape's harmonics, and the non-penetration assignment.

Non-penetration (the ``contact`` variant, used when a solve without it lets the membrane cross
the particle): up to ``SLOTS`` contact points per side, one at each local minimum of the outer
membrane's distance to the particle that comes near it. A point is a membrane point P at
arclength eps beyond a membrane node and a particle point Q at arclength delta beyond a node of
region 1 (base nodes: parameters, one-hot rows; eps, delta: decision variables appended to the
reduced ones, P and Q from the nodes by a short Gauss integral of the exact tangent angle).
Rows: the gap (P - Q) . n_Q >= 0, Q the foot point of P ((P - Q) . t_Q = 0) and P the
membrane's closest point (its tangent parallel to t_Q). So the constraint is the exact distance
of membrane and particle, not a node-to-node one: the point slides continuously as f changes
(node rows made gamma_eq flip sign along a branch of a concave particle, tests/test_state.py).
Between solves the bases move to the nodes nearest the points; a point that runs into the
contact edge (where membrane and particle meet and the rows would vanish identically) is pinned
at ``EDGE_GAP`` from it. Measured: one point binds per side, at a lobe.

Symmetric branches are solved by their own half-size NLP (mirror-symmetric variables only); in it
the vertical closure is identically satisfied and is dropped, which keeps the constraint Jacobian
of full rank. At v = 1 the only admissible shape is the circle (the area constraint's gradient
vanishes there), so v = 1 is solved as the rigid circle: the particle cannot deform, its bending
is a constant, ΔE_el contains only the membrane and the contact term (see docs/numerics.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from . import geometry
from .cost import Solve
from .fourier import SineRegion, gauss_legendre
from .free_shape import FreeShape, ellipse_shape, free_shape
from .hessian import ClosedFormHessian, ContactHessian
from .numerics import Numerics
from .particle import Particle
from .validation import check_modes, check_tension, check_wrapping_degree

TWO_PI = 2.0 * math.pi
#: Non-penetration contact points per side (one per local minimum of the membrane's distance
#: to the particle; measured: one binds per side, at a lobe).
SLOTS = 2
#: Gauss-Legendre points of the short integrals from a node to a contact point.
LOCAL_NODES = 8
#: Largest offset (arclength, a) of a contact point from its base node, membrane and particle.
WINDOW = 0.4
#: A local minimum of the membrane's distance to the particle closer than this gets a contact
#: point (inside the particle: always).
ADD_GAP = 0.02
#: Harmonics of a rigid shape's tangent angle Psi(s) = s + sum b_m sin(2 m s).
SHAPE_MODES = 40
#: From this many modes a rigid particle's NLP uses the closed-form Hessian (hessian="auto"):
#: rigid v = 0.8 profiles took 1.15 / 1.33 / 1.84 s with it and 0.99 / 1.23 / 2.07 s with
#: CasADi's at modes 20 / 40 / 80 (bench/profiles.py, one core).
RIGID_ANALYTIC_MODES = 64
#: The same for a rigid particle's non-penetration NLP (whose CasADi Hessian is dearer): per
#: evaluation the closed form took 0.8 / 1.1 (symmetric / full) of CasADi's time at modes 20,
#: 0.7 at 40 and 0.4-0.5 at 80.
RIGID_CONTACT_ANALYTIC_MODES = 32
#: Membrane nodes closer than this (arclength, a) to the contact edge are not tested for contact.
EDGE_GAP = 0.01
#: A local minimum within this arclength (a) of a contact point is that point's.
COVERED = 0.2
#: The membrane entering the particle deeper than this (a) is a crossing.
CROSSING_TOL = 1e-4


# ----------------------------------------------------------------------------- variable layout

class Layout(Mapping):
    """Named consecutive blocks of a vector: ``layout[name]`` is the block's slice, ``names``,
    ``sizes`` and ``size`` describe it, :meth:`split` cuts a vector into its named parts."""

    def __init__(self, parts: Iterable[tuple[str, int]]) -> None:
        self._slices: dict[str, slice] = {}
        i = 0
        for name, size in parts:
            self._slices[name] = slice(i, i + size)
            i += size
        self.size = i

    def __getitem__(self, name: str) -> slice:
        return self._slices[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._slices)

    def __len__(self) -> int:
        return len(self._slices)

    def __repr__(self) -> str:
        return f"Layout({[(n, self.sizes[n]) for n in self]})"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._slices)

    @property
    def sizes(self) -> dict[str, int]:
        return {name: s.stop - s.start for name, s in self._slices.items()}

    def split(self, x):
        """The named parts of ``x`` (a NumPy or CasADi vector of length ``size``)."""
        return {name: x[s] for name, s in self._slices.items()}


@dataclass(frozen=True)
class Variant:
    """Which NLP of a wrapping state (one CasADi solver per variant and :class:`Numerics`).

    Attributes:
        kind: ``"elastic"`` (a deformable contour) or ``"rigid"`` (a frozen one, and the circle).
        area: with the area constraint (elastic only).
        symmetric: the half-size NLP of mirror-symmetric states.
        contact: with the non-penetration rows (module docstring).
    """

    kind: str
    area: bool = False
    symmetric: bool = False
    contact: bool = False

    def __post_init__(self) -> None:
        if self.kind not in ("elastic", "rigid"):
            raise ValueError(f"kind must be 'elastic' or 'rigid', got {self.kind!r}")
        if self.area and self.kind != "elastic":
            raise ValueError("only an elastic particle has an area constraint")

    @classmethod
    def of(cls, particle: Particle, *, symmetric: bool = False,
           contact: bool = False) -> Variant:
        """The variant of ``particle``: rigid for k = inf and for the circle (which cannot
        deform), else elastic, with the area constraint when it has a reduced area."""
        if particle.rigid or particle.circular:
            return cls("rigid", False, symmetric, contact)
        return cls("elastic", particle.reduced_area is not None, symmetric, contact)

    def but(self, **changes: bool) -> Variant:
        """This variant with some fields changed (``symmetric``, ``contact``)."""
        return replace(self, **changes)


def decision_layout(kind: str, modes: int) -> Layout:
    """The full decision vector (the asymmetric problem's) of a ``kind`` particle."""
    names = (["alpha_L", "alpha_R", "a3", "a1"] if kind == "elastic" else ["theta", "s0"])
    names += ["mL", "mR", "beta_L", "beta_R", "len_L", "len_R"]
    sizes = {"a3": modes, "a1": modes, "mL": modes, "mR": modes}
    return Layout((name, sizes.get(name, 1)) for name in names)


@dataclass(frozen=True)
class Problem:
    """A built NLP: the Ipopt solver plus what is needed to encode guesses and decode results."""

    variant: Variant
    numerics: Numerics
    solver: ca.Function
    constraints: ca.Function  # (w, p) -> g, for the independent residual check
    objective: ca.Function    # (w, p) -> E_el (before subtracting E_el^0)
    expand: ca.Function       # w (reduced) -> full variable vector
    reduce: np.ndarray        # full -> w, a 0/1 selection of the primary copies
    layout: Layout            # of the full decision vector
    n_w: int
    n_g: int
    g_contact: slice          # the non-penetration gap rows (L slots, then R)
    n_p: int
    region: SineRegion = field(repr=False)
    node_xy: ca.Function = field(repr=False)  # (w, p) -> membrane L, R and particle nodes
    lbx: np.ndarray = field(repr=False)       # bounds on w (read-only; see _reduced_bounds)
    ubx: np.ndarray = field(repr=False)
    hessian: object = field(default=None, repr=False, compare=False)  # keeps a callback alive
    n_off: int = 0            # contact-point offsets, after the reduced variables in w
    g_local: slice = field(default_factory=lambda: slice(0, 0))  # their foot, closest rows

    @property
    def kind(self) -> str:
        return self.variant.kind

    @property
    def area(self) -> bool:
        return self.variant.area

    @property
    def symmetric(self) -> bool:
        return self.variant.symmetric

    @property
    def contact(self) -> bool:
        return self.variant.contact

    @property
    def parameters(self) -> Layout:
        """The layout of the parameter vector."""
        return parameter_layout(len(self.region.tau), self.contact)


def parameter_layout(n_nodes: int, contact: bool) -> Layout:
    """The parameter vector of an NLP with ``n_nodes`` nodes per region: f, v, k, sigma, the
    contact centre s_c, the rigid shape's harmonics and (``contact``) the one-hot rows of the
    contact points' membrane (M) and particle (P) nodes per side."""
    names = [("f", 1), ("v", 1), ("k", 1), ("sigma", 1), ("s_c", 1), ("shape", SHAPE_MODES)]
    if contact:
        for side in "LR":
            names += [(f"M_{side}", SLOTS * n_nodes), (f"P_{side}", SLOTS * n_nodes)]
    return Layout(names)


def _tail_energy(beta, sigma):
    """Energy of a free semi-infinite membrane leaving at angle beta (docs/model.md §4)."""
    return 4.0 * ca.sqrt(2.0 * sigma) * ca.sin(beta / 4.0) ** 2


def _rigid_psi(s, b):
    m = np.arange(1, SHAPE_MODES + 1, dtype=float)
    return s + ca.mtimes(ca.sin(2.0 * ca.mtimes(s, m[None, :])), b)


def _rigid_dpsi(s, b):
    m = np.arange(1, SHAPE_MODES + 1, dtype=float)
    return 1.0 + ca.mtimes(ca.cos(2.0 * ca.mtimes(s, m[None, :])), 2.0 * m * b)


def _angles_at(psi0, psil, amps, t, n: int):
    """A region's tangent angle at the points t (a column, in [0, 1]) of its parameter."""
    j = np.arange(1, n + 1, dtype=float)[None, :]
    return psi0 + (psil - psi0) * t + ca.mtimes(ca.sin(np.pi * ca.mtimes(t, j)), amps)


@dataclass
class _Terms:
    """Pieces of a state's NLP as its builders make them (symbolic CasADi expressions)."""

    energy: object = 0.0
    g_eq: list = field(default_factory=list)
    angles: dict = field(default_factory=dict)    # tangent angles at the nodes, per region
    edges: dict = field(default_factory=dict)     # aL, aR (contact edges), bL, bR (far ends)
    nodes: dict = field(default_factory=dict)     # (x, z) node positions: L, R, particle
    psi_at: dict = field(default_factory=dict)    # t -> tangent angle: L, R, particle
    closure: tuple = ()                           # (x, z) of the right contact edge


def _reduced_variables(variant: Variant, lay: Layout, n: int) -> tuple[ca.MX, ca.MX, np.ndarray]:
    """The decision vector w, its expansion to the full variables and the selection full ->
    w (the identity, or for a symmetric state the primary copies)."""
    if not variant.symmetric:
        w = ca.MX.sym("w", lay.size)
        return w, w, np.eye(lay.size)
    even = np.arange(2, n + 1, 2) - 1          # indices of even j (j = 2, 4, ...)
    elastic = variant.kind == "elastic"
    names = ([("alpha", 1), ("a3e", len(even)), ("a1e", len(even))] if elastic else [])
    blocks = Layout(names + [("mL", n), ("beta", 1), ("len", 1)])
    w = ca.MX.sym("w", blocks.size)
    parts = blocks.split(w)
    pieces = {}
    if elastic:
        e_mat = np.zeros((n, len(even)))
        e_mat[even, np.arange(len(even))] = 1.0
        pieces.update(alpha_L=-parts["alpha"], alpha_R=parts["alpha"],
                      a3=ca.mtimes(e_mat, parts["a3e"]), a1=ca.mtimes(e_mat, parts["a1e"]))
    else:
        pieces.update(theta=ca.MX(1, 1), s0=ca.MX(1, 1))
    pieces.update(mL=parts["mL"], mR=(-1.0) ** np.arange(1, n + 1) * parts["mL"],
                  beta_L=parts["beta"], beta_R=-parts["beta"], len_L=parts["len"],
                  len_R=parts["len"])
    full = ca.vertcat(*[pieces[name] for name in lay])
    # full -> w: pick the left/primary copies
    primary = {"alpha": "alpha_R", "a3e": "a3", "a1e": "a1", "mL": "mL", "beta": "beta_L",
               "len": "len_L"}
    reduce = np.zeros((blocks.size, lay.size))
    for name, rows in blocks.items():
        cols = lay[primary[name]]
        picked = even if name in ("a3e", "a1e") else np.arange(cols.stop - cols.start)
        reduce[np.arange(rows.start, rows.stop), cols.start + picked] = 1.0
    return w, full, reduce


def _elastic_particle(variant: Variant, reg: SineRegion, var: dict, par: dict,
                      n: int) -> _Terms:
    """Bending of the contact (k + 1) and free (k) regions, the tension's work over the
    contact, the closure rows (z only when not symmetric) and the area row."""
    v, k, sigma, l3, l1 = (par[name] for name in ("v", "k", "sigma", "l3", "l1"))
    aL, aR = var["alpha_L"], var["alpha_R"]
    psi3 = reg.angles(aL, aR, var["a3"])
    psi1 = reg.angles(aR, aL + TWO_PI, var["a1"])
    c3, s3, c1, s1 = ca.cos(psi3), ca.sin(psi3), ca.cos(psi1), ca.sin(psi1)
    x_r, z_r = reg.integral(c3, l3), reg.integral(s3, l3)
    terms = _Terms(energy=(k / 2.0 * reg.bending(aR, aL + TWO_PI, var["a1"], l1)
                           + (k + 1.0) / 2.0 * reg.bending(aL, aR, var["a3"], l3)
                           + sigma / 2.0 * (l3 - x_r)))
    terms.g_eq.append(x_r + reg.integral(c1, l1))
    if not variant.symmetric:
        terms.g_eq.append(z_r + reg.integral(s1, l1))
    x1, z1 = reg.positions(c1, s1, l1)
    x1, z1 = x1 + x_r, z1 + z_r
    if variant.area:
        # A = closed integral of x dz (equal to (1/2)(x dz - z dx) on a closed curve, which
        # the closure rows ensure): x positions only
        x3 = l3 * reg.cumulate(c3)
        a_tot = reg.integral(x3 * s3, l3) + reg.integral(x1 * s1, l1)
        terms.g_eq.append(a_tot - math.pi * v)
    terms.angles.update({"3": psi3, "1": psi1})
    terms.edges.update(aL=aL, aR=aR)
    terms.nodes["particle"] = (x1, z1)   # region 1: faces the outer membrane
    terms.psi_at["particle"] = lambda t: _angles_at(aR, aL + TWO_PI, var["a1"], t, n)
    terms.closure = (x_r, z_r)
    return terms


def _rigid_particle(variant: Variant, reg: SineRegion, var: dict, par: dict) -> _Terms:
    """The frozen contour rotated by theta, its contact from arclength s0 (for a symmetric
    state both fixed by the contact centre): the contact's bending and the tension's work."""
    f, sigma, b, s_c = par["f"], par["sigma"], par["shape"], par["s_c"]
    l3, l1 = par["l3"], par["l1"]
    tau = reg.tau
    if variant.symmetric:
        s0 = s_c - math.pi * f
        theta = -_rigid_psi(s_c, b)
    else:
        s0, theta = var["s0"], var["theta"]
    s_nodes = s0 + l3 * tau
    psi3 = theta + _rigid_psi(s_nodes, b)
    aL = theta + _rigid_psi(s0, b)
    aR = theta + _rigid_psi(s0 + l3, b)
    c3 = ca.cos(psi3)
    x_r, z_r = reg.integral(c3, l3), reg.integral(ca.sin(psi3), l3)
    terms = _Terms(energy=0.5 * reg.integral(_rigid_dpsi(s_nodes, b) ** 2, l3)
                   + sigma / 2.0 * (l3 - x_r))
    # region 1 of the frozen contour, from the right edge round to the left edge
    psi1 = theta + _rigid_psi(s0 + l3 + l1 * tau, b)
    x1, z1 = reg.positions(ca.cos(psi1), ca.sin(psi1), l1)
    terms.angles.update({"3": psi3, "1": psi1})
    terms.edges.update(aL=aL, aR=aR)
    terms.nodes["particle"] = (x1 + x_r, z1 + z_r)
    terms.psi_at["particle"] = lambda t: theta + _rigid_psi(s0 + l3 + l1 * t, b)
    terms.closure = (x_r, z_r)
    return terms


def _outer_membranes(terms: _Terms, variant: Variant, numerics: Numerics, reg: SineRegion,
                     var: dict, par: dict, n: int) -> None:
    """Add the outer membranes to ``terms``: their bending and the tension's work, the far
    field (``tail``: the semi-infinite solution's energy; ``paper``: the projection rows), their
    node positions (left edge at the origin) and tangent angles."""
    sigma = par["sigma"]
    alpha_L, alpha_R = terms.edges["aL"], terms.edges["aR"]
    bL, bR, lL, lR = var["beta_L"], var["beta_R"], var["len_L"], var["len_R"]
    psiL = reg.angles(bL, alpha_L, var["mL"])     # far end -> left edge
    psiR = reg.angles(alpha_R, bR, var["mR"])     # right edge -> far end
    cL, sL, cR, sR = ca.cos(psiL), ca.sin(psiL), ca.cos(psiR), ca.sin(psiR)
    terms.psi_at["L"] = lambda t: _angles_at(bL, alpha_L, var["mL"], t, n)
    terms.psi_at["R"] = lambda t: _angles_at(alpha_R, bR, var["mR"], t, n)
    projL, projR = reg.integral(cL, lL), reg.integral(cR, lR)
    terms.energy += 0.5 * (reg.bending(bL, alpha_L, var["mL"], lL)
                           + reg.bending(alpha_R, bR, var["mR"], lR))
    terms.energy += sigma / 2.0 * ((lL - projL) + (lR - projR))
    if numerics.outer == "tail":
        terms.energy += _tail_energy(bL, sigma) + _tail_energy(bR, sigma)
    else:
        terms.g_eq.append(projL - numerics.projection)
        if not variant.symmetric:
            terms.g_eq.append(projR - numerics.projection)
    xL, zL = reg.positions(cL, sL, lL)
    xR, zR = reg.positions(cR, sR, lR)
    x_r, z_r = terms.closure
    terms.nodes["L"] = (xL - projL, zL - reg.integral(sL, lL))
    terms.nodes["R"] = (xR + x_r, zR + z_r)
    terms.angles.update(L=psiL, R=psiR)
    terms.edges.update(bL=bL, bR=bR)


#: Per contact point, the entries of its geometry vector h (:func:`_contact_rows`): the base
#: nodes' positions (membrane x, z, particle x, z), then the membrane's tangent angle at the
#: ``LOCAL_NODES`` Gauss points of the short integral and at the point itself, then the
#: particle's likewise.
POINT_SIZE = 4 + 2 * (LOCAL_NODES + 1)


def _contact_rows(terms: _Terms, variant: Variant, reg: SineRegion, par: dict,
                  var: dict) -> tuple[ca.MX, ca.MX, ca.Function, list]:
    """The non-penetration rows (module docstring) in two stages: the contact points' offsets
    ``off`` (eps, delta per slot, L slots then R) and their geometry ``h`` (``POINT_SIZE`` per
    slot: base-node positions and tangent angles at the points of the short integrals), and
    the rows as a function of both, ``rows(h, off) -> (gap rows, foot-point and closest-point
    rows)``; the split lets nlp.hessian differentiate the rows through h. Last, per contact
    point, the region parameters (in [0, 1]) of its short integrals' points on the membrane
    and on the particle: ``[(side, t_membrane), ("particle", t_particle)]``."""
    sides = ("L",) if variant.symmetric else ("L", "R")
    off = ca.MX.sym("off", 2 * SLOTS * len(sides))
    t_loc = ca.DM(gauss_legendre(LOCAL_NODES)[0])
    t_all = ca.vertcat(t_loc, 1.0)
    tau, q, l1 = reg.tau, len(reg.tau), par["l1"]
    part_x, part_z = terms.nodes["particle"]
    psi_p = terms.psi_at["particle"]
    h, where = [], []
    for n_side, side in enumerate(sides):
        mx, mz = terms.nodes[side]
        psi_m, len_m = terms.psi_at[side], var[f"len_{side}"]
        sel_m = ca.reshape(par[f"M_{side}"], SLOTS, q)   # row k: one-hot membrane node
        sel_p = ca.reshape(par[f"P_{side}"], SLOTS, q)   # row k: one-hot particle node
        for kk in range(SLOTS):
            eps = off[2 * (n_side * SLOTS + kk)]
            dlt = off[2 * (n_side * SLOTS + kk) + 1]
            tau_m = ca.mtimes(sel_m[kk, :], tau)
            tau_p = ca.mtimes(sel_p[kk, :], tau)
            t_m, t_p = tau_m + eps * t_all / len_m, tau_p + dlt * t_all / l1
            h += [ca.mtimes(sel_m[kk, :], mx), ca.mtimes(sel_m[kk, :], mz),
                  ca.mtimes(sel_p[kk, :], part_x), ca.mtimes(sel_p[kk, :], part_z),
                  psi_m(t_m), psi_p(t_p)]
            where.append([(side, t_m), ("particle", t_p)])
    h = ca.vertcat(*h)
    # the rows inline in the NLP (CasADi's own Hessian is slower through a Function call), and
    # as a Function of symbols for nlp.hessian
    h_s, off_s = ca.MX.sym("h", h.numel()), ca.MX.sym("off", off.numel())
    rows = ca.Function("contact_rows", [h_s, off_s], list(_contact_residuals(h_s, off_s)))
    return off, h, rows, where


def _contact_residuals(h, off) -> tuple:
    """The gap rows and the foot-point and closest-point rows of the contact points with
    geometry ``h`` (``POINT_SIZE`` per point) and offsets ``off`` (CasADi columns): P and Q
    from their base nodes by the short Gauss integral of the tangent angle, the gap
    (P - Q) . n_Q, (P - Q) . t_Q and sin(angle of t_Q - angle of t_P)."""
    w_loc = gauss_legendre(LOCAL_NODES)[1]
    gap, local = [], []
    m = LOCAL_NODES
    for i in range(int(off.numel()) // 2):
        mx, mz, nx, nz = (h[POINT_SIZE * i + j] for j in range(4))
        ang_m = h[POINT_SIZE * i + 4: POINT_SIZE * i + 4 + m]
        t_m = h[POINT_SIZE * i + 4 + m]
        ang_p = h[POINT_SIZE * i + 5 + m: POINT_SIZE * i + 5 + 2 * m]
        t_p = h[POINT_SIZE * i + 5 + 2 * m]
        eps, dlt = off[2 * i], off[2 * i + 1]
        px = mx + eps * ca.dot(w_loc, ca.cos(ang_m))
        pz = mz + eps * ca.dot(w_loc, ca.sin(ang_m))
        qx = nx + dlt * ca.dot(w_loc, ca.cos(ang_p))
        qz = nz + dlt * ca.dot(w_loc, ca.sin(ang_p))
        dx, dz = px - qx, pz - qz
        gap.append(dx * ca.sin(t_p) - dz * ca.cos(t_p))       # gap along the normal
        local.append(dx * ca.cos(t_p) + dz * ca.sin(t_p))     # q: foot point of p
        local.append(ca.sin(t_p - t_m))                        # p: closest on membrane
    return ca.vertcat(*gap), ca.vertcat(*local)


def ipopt_options(numerics: Numerics | None = None) -> dict:
    """The options of every state's CasADi/Ipopt solver, with ``numerics.ipopt`` in place of
    the defaults it names."""
    return {
        "print_time": False,
        "calc_lam_p": True,
        "ipopt": {
            "print_level": 0, "sb": "yes", "tol": 1e-10, "constr_viol_tol": 1e-11,
            "max_iter": 150, "mu_strategy": "adaptive", "bound_relax_factor": 0.0,
            **dict(numerics.ipopt if numerics is not None else ()),
        },
    }


def _uses_closed_form(variant: Variant, numerics: Numerics) -> bool:
    """Whether the NLP gets the closed-form Hessian (``Numerics.hessian``)."""
    rigid_from = RIGID_CONTACT_ANALYTIC_MODES if variant.contact else RIGID_ANALYTIC_MODES
    analytic = (numerics.hessian == "analytic" or (
        numerics.hessian == "auto"
        and (variant.kind == "elastic" or numerics.modes >= rigid_from)))
    return analytic and numerics.outer == "tail"


@lru_cache(maxsize=32)
def problem(variant: Variant, numerics: Numerics) -> Problem:
    """Build (once, cached) the NLP of a wrapping state of this :class:`Variant`: the
    particle's terms, the outer membranes', the contact rows, Ipopt's options."""
    n = numerics.modes
    reg = SineRegion(n, numerics.nodes)
    lay = decision_layout(variant.kind, n)
    play = parameter_layout(len(reg.tau), variant.contact)
    p = ca.MX.sym("p", play.size)
    par = play.split(p)
    par["l3"], par["l1"] = TWO_PI * par["f"], TWO_PI * (1.0 - par["f"])   # region lengths
    w, full, reduce = _reduced_variables(variant, lay, n)
    var = lay.split(full)
    if variant.kind == "elastic":
        terms = _elastic_particle(variant, reg, var, par, n)
    else:
        terms = _rigid_particle(variant, reg, var, par)
    _outer_membranes(terms, variant, numerics, reg, var, par, n)
    off, g_gap, g_local, contact = ca.MX(0, 1), ca.MX(0, 1), ca.MX(0, 1), None
    if variant.contact:
        off, h, rows, where = _contact_rows(terms, variant, reg, par, var)
        g_gap, g_local = _contact_residuals(h, off)
        contact = (h, off, rows, where)
    g = ca.vertcat(*terms.g_eq, g_gap, g_local)
    n_eq, n_gap = len(terms.g_eq), int(g_gap.numel())
    w_all = ca.vertcat(w, off)
    opts, hessian = ipopt_options(numerics), None
    if _uses_closed_form(variant, numerics):
        hessian = _closed_form_hessian(variant, w_all, p, play, lay, reg, var, terms, g,
                                       contact)
        opts["hess_lag"] = hessian
    kind, area, symmetric, contact = (variant.kind, variant.area, variant.symmetric,
                                      variant.contact)
    solver = ca.nlpsol(f"state_{kind}_{int(area)}_{int(symmetric)}_{int(contact)}", "ipopt",
                       {"x": w_all, "p": p, "f": terms.energy, "g": g}, opts)
    nodes = [ca.horzcat(*terms.nodes[key]) for key in ("L", "R", "particle")]
    lbx, ubx = _reduced_bounds(lay, numerics, reduce)
    return Problem(
        variant=variant, numerics=numerics, solver=solver,
        constraints=ca.Function("g", [w_all, p], [g]),
        objective=ca.Function("energy", [w_all, p], [terms.energy]),
        expand=ca.Function("expand", [w], [full]), reduce=reduce, layout=lay,
        n_w=int(w_all.numel()), n_g=int(g.numel()), g_contact=slice(n_eq, n_eq + n_gap),
        n_p=play.size, region=reg, node_xy=ca.Function("nodes", [w, p], nodes), lbx=lbx,
        ubx=ubx, hessian=hessian, n_off=int(off.numel()),
        g_local=slice(n_eq + n_gap, int(g.numel())))


def _closed_form_hessian(variant: Variant, w: ca.MX, p: ca.MX, play: Layout, lay: Layout,
                         reg: SineRegion, var: dict, terms: _Terms, g: ca.MX,
                         contact: tuple | None) -> ClosedFormHessian:
    """The callback giving Ipopt this NLP's Lagrangian Hessian (nlp.hessian): the regions'
    tangent angles at the nodes, the edge angles (``aL``, ``aR`` of the particle, ``bL``,
    ``bR`` at the far ends), the bending forms, the constraint rows and, for a rigid particle,
    a CasADi Function for what depends on its rotation and contact position; ``contact``:
    the non-penetration rows' (h, off, rows, where) of :func:`_contact_rows`, or None."""
    kind, area, symmetric = variant.kind, variant.area, variant.symmetric
    angles, energy = terms.angles, terms.energy
    aL, aR, bL, bR = (terms.edges[key] for key in ("aL", "aR", "bL", "bR"))
    psi = {"L": angles["L"], "R": angles["R"]}
    quad = {"L": (aL - bL) ** 2 + ca.dot(reg.j2, var["mL"] ** 2),
            "R": (bR - aR) ** 2 + ca.dot(reg.j2, var["mR"] ** 2)}
    rows, aux, z_index = {}, None, ()
    if kind == "elastic":
        psi.update({"3": angles["3"], "1": angles["1"]})
        quad.update({"3": (aR - aL) ** 2 + ca.dot(reg.j2, var["a3"] ** 2),
                     "1": (aL - aR) ** 2 + ca.dot(reg.j2, var["a1"] ** 2)})
        rows = {"x": 0} if symmetric else {"x": 0, "z": 1}
        if area:
            rows["area"] = len(rows)
    else:
        # the particle's own variables enter nonlinearly: their Hessian rows from CasADi
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
        z_index = () if symmetric else (lay["theta"].start, lay["s0"].start)
        rows_z = ca.MX(1, 1)
        if z_index:
            grad = ca.gradient(lam_f * energy + ca.dot(lam_g, g), w)
            rows_z = ca.jacobian(ca.vertcat(*[grad[i] for i in z_index]), w)
        aux = ca.Function("hess_aux", [w, p, lam_f, lam_g],
                          [angles["L"], angles["R"], angles["1"], rows_z])
    p0 = np.zeros(int(p.numel()))
    p0[play["f"]], p0[play["k"]], p0[play["sigma"]], p0[play["v"]] = 0.5, 1.0, 1.0, 1.0
    contact_part = None
    if contact is not None:
        h, off, rows_fn, where = contact
        # the (psi0, psil, amplitudes) of the regions the contact points lie on, where affine
        series = {"L": ca.vertcat(bL, aL, var["mL"]), "R": ca.vertcat(aR, bR, var["mR"]),
                  "particle": (ca.vertcat(aR, aL + TWO_PI, var["a1"]) if kind == "elastic"
                               else None)}
        contact_part = ContactHessian(w=w, p=p, p0=p0, h=h, off=off, rows=rows_fn, psi=psi,
                                      where=where, series=series, fixed=z_index,
                                      lengths=(var["len_L"], var["len_R"]),
                                      point_size=POINT_SIZE, n_positions=4)
    return ClosedFormHessian(
        f"hess_{kind}_{int(area)}_{int(symmetric)}_{int(variant.contact)}", w=w, p=p, p0=p0,
        play=play, reg=reg, psi=psi, quad=quad, beta=(bL, bR),
        length=(var["len_L"], var["len_R"]), rows=rows, n_g=int(g.numel()), aux=aux,
        z_index=z_index, contact=contact_part)


# ----------------------------------------------------------------------------- the State


@dataclass(frozen=True)
class State:
    """One solved wrapping state. Energies in kappa2/a, angles in rad, lengths in a.

    Attributes:
        f, sigma: the wrapping degree and tension it was solved at.
        dE_el: E_el(f) - E_el^0.
        gamma_eq: (1/pi) d dE_el/df, from Ipopt's multiplier of the parameter f.
        psi_left, psi_right: membrane tangent angles at the contact edges.
        asymmetry: |psi_left + psi_right| / pi (0 for mirror-symmetric states).
        tilt_deg: angle between the particle's long principal axis and the far-field membrane.
        residual: max violation of the state's constraints, re-evaluated at the solution.
        crossing: True if an outer membrane enters the particle deeper than ``CROSSING_TOL``
            (geometric check, contact edges excluded).
        iterations: Ipopt iterations, summed over its solves.
        converged: Ipopt succeeded, residual < 1e-8 and no crossing.
        solve_s: wall time of :func:`solve_state` (s).
        build_s: of it, building NLPs (s; 0 when every NLP it used was built before, in this
            process: :func:`problem` is cached).
        solves: every Ipopt solve it took (:class:`Solve`; several with non-penetration rows).
        particle_xy: closed particle contour (n, 2); membrane_xy: membrane polyline (m, 2),
            left far end to right far end.
    """

    particle: Particle
    f: float
    sigma: float
    symmetric: bool
    dE_el: float
    gamma_eq: float
    psi_left: float
    psi_right: float
    asymmetry: float
    tilt_deg: float
    residual: float
    crossing: bool
    iterations: int
    converged: bool
    status: str
    solve_s: float
    particle_xy: np.ndarray = field(repr=False)
    membrane_xy: np.ndarray = field(repr=False)
    x_full: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    numerics: Numerics = field(repr=False)
    contact_center: float | None = None
    assignment: dict = field(default_factory=dict, repr=False)
    membrane_parts: dict = field(default_factory=dict, repr=False)
    solves: tuple[Solve, ...] = field(default=(), repr=False)
    build_s: float = 0.0


# ----------------------------------------------------------------------------- solving


def _built(variant: Variant, numerics: Numerics) -> tuple[Problem, float]:
    """:func:`problem`, and the seconds it spent building (0 if it came from the cache)."""
    misses, t0 = problem.cache_info().misses, time.perf_counter()
    prob = problem(variant, numerics)
    return prob, (time.perf_counter() - t0 if problem.cache_info().misses > misses else 0.0)


def shape_of(particle: Particle) -> FreeShape:
    """The particle's free (or rigid ellipse) contour."""
    if particle.aspect_ratio is not None:
        return ellipse_shape(particle.aspect_ratio, modes=SHAPE_MODES)
    return free_shape(particle.reduced_area, modes=SHAPE_MODES)


def parameters(prob: Problem, particle: Particle, *, sigma: float, f: float,
               contact_center: float, assignment: dict | None = None,
               shape: FreeShape | None = None) -> np.ndarray:
    """The parameter vector of ``prob`` (:func:`parameter_layout`) for ``particle`` at tension
    ``sigma`` and wrapping degree ``f``, with the contact centre of a symmetric rigid state and
    (non-penetration rows) the contact points of ``assignment``; ``shape`` defaults to
    :func:`shape_of` the particle."""
    shape = shape_of(particle) if shape is None else shape
    s_c, assignment = contact_center, assignment or {}
    q = len(prob.region.tau)
    play = prob.parameters
    p = np.zeros(prob.n_p)
    p[play["f"]] = f
    p[play["v"]] = particle.reduced_area if particle.reduced_area is not None else 1.0
    p[play["k"]] = 0.0 if math.isinf(particle.stiffness_ratio) else particle.stiffness_ratio
    p[play["sigma"]] = sigma
    p[play["s_c"]] = s_c
    b = np.zeros(SHAPE_MODES)
    b[: len(shape.coeffs)] = shape.coeffs[:SHAPE_MODES]
    p[play["shape"]] = b
    if prob.contact:
        for side, pairs in assignment.items():
            sel_m, sel_p = np.zeros((SLOTS, q)), np.zeros((SLOTS, q))
            for k, row in enumerate(pairs):
                if row[0] >= 0:
                    sel_m[k, int(row[0])] = sel_p[k, int(row[1])] = 1.0
            p[play[f"M_{side}"]] = sel_m.ravel(order="F")
            p[play[f"P_{side}"]] = sel_p.ravel(order="F")
    return p


def _fit_amplitudes(reg: SineRegion, psi, psi0: float, psil: float) -> np.ndarray:
    """Sine amplitudes of psi(tau) - (linear part), by least squares on 4N uniform points (on
    the N + 16 Gauss nodes the fit is ill-conditioned at large N: amplitudes ~1e4 at N = 80)."""
    tau = np.linspace(0.0, 1.0, 4 * reg.modes + 2)[1:-1]
    basis = np.sin(np.pi * np.outer(tau, np.arange(1, reg.modes + 1)))
    resid = psi(tau) - (psi0 + (psil - psi0) * tau)
    return np.linalg.lstsq(basis, resid, rcond=None)[0]


def cold_guess(prob: Problem, shape: FreeShape, sigma: float, f: float, s_c: float) -> np.ndarray:
    """A full-variable starting point: the free shape with the contact centred at s_c, the
    exact free-membrane solutions outside."""
    reg, lay, num = prob.region, prob.layout, prob.numerics
    x = np.zeros(lay.size)
    l3, l1 = TWO_PI * f, TWO_PI * (1.0 - f)
    s0 = s_c - math.pi * f
    theta = -float(shape.tangent(np.array([s_c]))[0])
    aL = theta + float(shape.tangent(np.array([s0]))[0])
    aR = theta + float(shape.tangent(np.array([s0 + l3]))[0])
    if prob.kind == "elastic":
        x[lay["alpha_L"]], x[lay["alpha_R"]] = aL, aR
        x[lay["a3"]] = _fit_amplitudes(reg, lambda t: theta + shape.tangent(s0 + l3 * t),
                                       aL, aR)
        x[lay["a1"]] = _fit_amplitudes(reg, lambda t: theta + shape.tangent(s0 + l3 + l1 * t),
                                       aR, aL + TWO_PI)
    else:
        x[lay["theta"]], x[lay["s0"]] = theta, s0
    length = num.outer_length if num.outer == "tail" else num.projection
    tail = geometry.tail_angle
    bL = float(tail(aL, sigma, np.array([length]))[0]) if num.outer == "tail" else 0.0
    bR = float(tail(aR, sigma, np.array([length]))[0]) if num.outer == "tail" else 0.0
    x[lay["mL"]] = _fit_amplitudes(reg, lambda t: tail(aL, sigma, length * (1 - t)), bL, aL)
    x[lay["mR"]] = _fit_amplitudes(reg, lambda t: tail(aR, sigma, length * t), aR, bR)
    x[lay["beta_L"]], x[lay["beta_R"]] = bL, bR
    x[lay["len_L"]] = x[lay["len_R"]] = length
    return x


def bounds(prob: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the reduced variables: fixed lengths (tail) or fixed far angles (paper)."""
    return prob.lbx, prob.ubx


def _reduced_bounds(lay: Layout, num: Numerics,
                    reduce: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of :func:`bounds`, computed once per NLP (read-only arrays)."""
    lo = np.full(lay.size, -np.inf)
    hi = np.full(lay.size, np.inf)
    if num.outer == "tail":
        for name in ("len_L", "len_R"):
            lo[lay[name]] = hi[lay[name]] = num.outer_length
    else:
        for name in ("beta_L", "beta_R"):
            lo[lay[name]] = hi[lay[name]] = 0.0
        for name in ("len_L", "len_R"):
            lo[lay[name]] = 0.5 * num.projection
    # map to reduced variables (the selection picks primary copies)
    pick = np.argmax(reduce, axis=1)
    lo_w, hi_w = lo[pick], hi[pick]
    lo_w.flags.writeable = hi_w.flags.writeable = False
    return lo_w, hi_w


def solve_state(particle: Particle, sigma: float, f: float, *, modes: int = 80,
                guess: State | None = None, symmetric: bool = False,
                contact_center: float | None = None, outer: str = "tail",
                numerics: Numerics | None = None) -> State:
    """Minimise the elastic energy of the wrapping state at wrapping degree ``f``.

    Args:
        particle: the particle (v, k; rigid for k = inf).
        sigma: membrane tension sigma-bar > 0.
        f: wrapping degree in (0, 1).
        modes: sine modes per region (ignored if ``numerics`` is given).
        guess: an earlier State to warm-start from (its variables and multipliers).
        symmetric: restrict to mirror-symmetric states (the half-size NLP).
        contact_center: arclength on the free contour where the contact is centred for the cold
            start (and, for symmetric rigid states, exactly): pi/2 = flat side (default),
            0 = tip. Free shapes have their tips at s = 0 and pi.
        outer: ``"tail"`` or ``"paper"`` far-field treatment (ignored if ``numerics`` given).
        numerics: full discretisation choices.

    Returns:
        The :class:`State`; check ``converged`` (a failed solve is returned, flagged).
    """
    sigma = check_tension(sigma)
    f = check_wrapping_degree(f)
    if numerics is None:
        numerics = Numerics(modes=check_modes(modes), outer=outer)
    variant = Variant.of(particle)
    if variant.kind == "rigid" and (particle.circular or particle.reduced_area is None):
        symmetric = True                       # a circle has no asymmetric branch to find
    shape = shape_of(particle)
    if contact_center is None:
        contact_center = guess.contact_center if guess is not None else math.pi / 2.0
    warm = guess is not None and guess.numerics == numerics
    contact = warm and bool(guess.assignment) and guess.symmetric == symmetric
    t0 = time.perf_counter()
    prob, build_s = _built(variant.but(symmetric=symmetric, contact=contact), numerics)
    if warm:
        x_full = guess.x_full.copy()
        lam_g = guess.lam_g if guess.symmetric == symmetric else None
    else:
        x_full, lam_g = cold_guess(prob, shape, sigma, f, contact_center), None
    if contact:
        state = _solve_contact(prob, particle, shape, sigma, f, contact_center, x_full, lam_g,
                               guess.assignment, ())
    else:
        state = _solve(prob, particle, shape, sigma, f, contact_center, x_full, lam_g, {})
        if state.crossing:
            # the membrane entered the particle: switch the non-penetration rows on
            prob, more = _built(prob.variant.but(contact=True), numerics)
            build_s += more
            state = _solve_contact(prob, particle, shape, sigma, f, contact_center,
                                   state.x_full, None, None, state.solves, start=state)
    return replace(state, solve_s=time.perf_counter() - t0, build_s=build_s)


def _solve(prob: Problem, particle: Particle, shape: FreeShape, sigma: float, f: float,
           s_c: float, x_full: np.ndarray, lam_g: np.ndarray | None,
           assignment: dict) -> State:
    """One Ipopt solve from a full-variable starting point (and, with non-penetration rows,
    the contact points of ``assignment``)."""
    lbx, ubx = bounds(prob)
    p = parameters(prob, particle, sigma=sigma, f=f, contact_center=s_c, assignment=assignment,
                   shape=shape)
    lbg, ubg = np.zeros(prob.n_g), np.zeros(prob.n_g)
    x0 = prob.reduce @ x_full
    if prob.contact:
        active = np.concatenate([assignment[side][:, 0] >= 0 for side in _sides(prob)])
        ubg[prob.g_contact] = np.inf
        lbg[prob.g_contact] = np.where(active, 0.0, -np.inf)
        free = np.concatenate([assignment[side][:, 4] > 0 for side in _sides(prob)])
        rows = np.column_stack([active, active & free]).ravel()   # foot point, closest point
        lbg[prob.g_local] = np.where(rows, 0.0, -np.inf)
        ubg[prob.g_local] = np.where(rows, 0.0, np.inf)
        lo, hi = _offset_bounds(prob, assignment, x_full, f)
        lbx, ubx = np.concatenate([lbx, lo]), np.concatenate([ubx, hi])
        x0 = np.concatenate([x0, np.clip(_offsets(prob, assignment), lo, hi)])
    args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if lam_g is not None and len(lam_g) == prob.n_g:
        args["lam_g0"] = lam_g
    t0 = time.perf_counter()
    sol = prob.solver(**args)
    t1 = time.perf_counter()
    stats = prob.solver.stats()
    w = np.array(sol["x"]).ravel()
    if prob.contact:
        assignment = _with_offsets(prob, assignment, w[prob.n_w - prob.n_off:])
    iterations = int(stats.get("iter_count", 0))
    state = _decode(prob, particle, shape, sigma, f, s_c,
                    np.array(prob.expand(w[:prob.n_w - prob.n_off])).ravel(), w, p, sol, stats,
                    lbg, ubg, assignment, iterations)
    record = Solve(prob.variant, iterations, ipopt_s=t1 - t0,
                   decode_s=time.perf_counter() - t1,
                   hessian_s=float(stats.get("t_wall_nlp_hess_l", 0.0)))
    return replace(state, solves=(record,))


def _sides(prob: Problem) -> tuple[str, ...]:
    return ("L",) if prob.symmetric else ("L", "R")


def _offsets(prob: Problem, assignment: dict) -> np.ndarray:
    """The contact points' offset variables (eps, delta per slot, L slots then R)."""
    return np.concatenate([assignment[side][:, 2:4].ravel() for side in _sides(prob)])


def _offset_bounds(prob: Problem, assignment: dict, x_full: np.ndarray,
                   f: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the offsets: within ``WINDOW`` of their nodes and on their segments, the
    membrane point not within ``EDGE_GAP`` of the contact edge (where membrane and particle
    meet: the rows would vanish identically); fixed for a pinned point; 0 for unused
    slots."""
    tau = prob.region.tau
    lengths = _outer_lengths(prob, x_full)
    l1 = TWO_PI * (1.0 - f)
    lo, hi = [], []
    for side in _sides(prob):
        for row in assignment[side]:
            for col, length in ((0, lengths[side]), (1, l1)):
                if row[0] < 0:
                    lo.append(0.0)
                    hi.append(0.0)
                    continue
                t = tau[int(row[col])]
                room = (0.0, EDGE_GAP) if col == 0 and side == "L" else (0.0, 0.0)
                if col == 0 and side == "R":
                    room = (EDGE_GAP, 0.0)
                if col == 0 and row[4] == 0:        # pinned: this membrane point only
                    lo.append(row[2])
                    hi.append(row[2])
                    continue
                lo.append(max(-WINDOW, room[0] - t * length))
                hi.append(min(WINDOW, (1.0 - t) * length - room[1]))
    return np.array(lo), np.array(hi)


def _with_offsets(prob: Problem, assignment: dict, off: np.ndarray) -> dict:
    out = {}
    for n, side in enumerate(_sides(prob)):
        rows = assignment[side].copy()
        rows[:, 2:4] = off[2 * SLOTS * n: 2 * SLOTS * (n + 1)].reshape(SLOTS, 2)
        rows[rows[:, 0] < 0, 2:4] = 0.0
        out[side] = rows
    return out


def _solve_contact(prob: Problem, particle: Particle, shape: FreeShape, sigma: float,
                   f: float, s_c: float, x_full: np.ndarray, lam_g: np.ndarray | None,
                   assignment: dict | None, solves: tuple[Solve, ...],
                   start: State | None = None) -> State:
    """Solve with the non-penetration contact points, adding one at every local minimum of the
    membrane's distance to the particle that comes near (or inside) it, until none is added
    (at most 4 rounds). ``solves``: the Ipopt solves of this state so far."""
    if assignment is None:
        assignment, _ = _assign(prob, start, {})
    else:
        assignment = _rebase(prob, assignment, x_full, f)
    for _round in range(5):
        state = _solve(prob, particle, shape, sigma, f, s_c, x_full, lam_g, assignment)
        solves += state.solves
        pinned = _pin_at_edge(prob, state.assignment, x_full, f)
        if pinned is not None:
            assignment = pinned          # again from the same start, the point pinned
            continue
        new, added = _assign(prob, state, state.assignment)
        if not added and not state.crossing:
            break
        assignment, x_full, lam_g = new, state.x_full, state.lam_g
    state = replace(state, iterations=sum(rec.iterations for rec in solves), solves=solves)
    if state.converged and not any(binding_pairs(prob, state, state.assignment).values()):
        # nothing presses on the membrane: the next step starts without the rows (the plain
        # NLP is cheaper) and switches them on again if the membrane would cross the particle
        state = replace(state, assignment={})
    return state


def _pin_at_edge(prob: Problem, assignment: dict, x_full: np.ndarray, f: float) -> dict | None:
    """The assignment with every free contact point that has run into its bound next to the
    contact edge pinned there (the membrane's closest point to the particle has merged into
    the edge, where no closest-point row can hold), or None if there is none."""
    lo, hi = _offset_bounds(prob, assignment, x_full, f)
    tau, out, hit = prob.region.tau, {}, False
    lengths = _outer_lengths(prob, x_full)
    for n, side in enumerate(_sides(prob)):
        rows = assignment[side].copy()
        for k, row in enumerate(rows):
            if row[0] < 0 or row[4] == 0:
                continue
            i = 2 * (n * SLOTS + k)
            to_edge = lengths[side] * ((1.0 - tau[int(row[0])]) if side == "L"
                                       else tau[int(row[0])])
            bound, edge_side = (hi[i], 1.0) if side == "L" else (lo[i], -1.0)
            if abs(row[2] - bound) < 1e-9 and abs(edge_side * bound - (to_edge - EDGE_GAP)) \
                    < 1e-9:
                row[4], hit = 0.0, True
        out[side] = rows
    return out if hit else None


def _decode(prob: Problem, particle: Particle, shape: FreeShape, sigma: float, f: float,
            s_c: float, x_full: np.ndarray, w: np.ndarray, p: np.ndarray, sol, stats,
            lbg: np.ndarray, ubg: np.ndarray, assignment: dict, iterations: int) -> State:
    num = prob.numerics
    g = np.array(prob.constraints(w, p)).ravel()
    viol = np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)
    residual = float(viol.max()) if viol.size else 0.0
    play = parameter_layout(len(prob.region.tau), prob.contact)
    lam_f = float(np.array(sol["lam_p"]).ravel()[play["f"]][0])
    e0 = particle.stiffness_ratio * shape.bending if prob.kind == "elastic" else 0.0
    geo = geometry.assemble(prob, particle, shape, sigma, f, s_c, x_full)
    geo.parts["nodes"] = [np.array(a) for a in prob.node_xy(w[:prob.n_w - prob.n_off], p)]
    psi_l, psi_r = geo.psi_left, geo.psi_right
    crossing = geometry.membrane_crosses(geo, edge_gap=EDGE_GAP, tol=CROSSING_TOL)
    # an elastic contour may satisfy closure and (signed) area while looping over itself: a
    # KKT point of the NLP but no particle (seen past a fold, from an extrapolated start)
    looped = prob.kind == "elastic" and geometry.self_intersects(geo.particle_xy)
    ok = bool(stats["success"]) and residual < 1e-8 and not crossing and not looped
    return State(
        particle=particle, f=f, sigma=sigma, symmetric=prob.symmetric,
        dE_el=float(sol["f"]) - e0, gamma_eq=-lam_f / math.pi, psi_left=psi_l, psi_right=psi_r,
        asymmetry=abs(psi_l + psi_r) / math.pi,
        tilt_deg=geometry.tilt_deg(geo.particle_xy), residual=residual, crossing=crossing,
        iterations=iterations, converged=ok, status=str(stats["return_status"]), solve_s=0.0,
        particle_xy=geo.particle_xy, membrane_xy=geo.membrane_xy, x_full=x_full,
        lam_g=np.array(sol["lam_g"]).ravel(), numerics=num, contact_center=s_c,
        assignment=dict(assignment), membrane_parts=geo.parts,
    )


def _outer_lengths(prob: Problem, x_full: np.ndarray) -> dict[str, float]:
    lay = prob.layout
    return {"L": float(x_full[lay["len_L"]][0]), "R": float(x_full[lay["len_R"]][0])}


def _rebase(prob: Problem, assignment: dict, x_full: np.ndarray, f: float) -> dict:
    """The same contact points with the nearest nodes as bases (small offsets keep the short
    integrals from the nodes exact)."""
    tau = prob.region.tau
    lengths = _outer_lengths(prob, x_full)
    l1 = TWO_PI * (1.0 - f)
    out = {}
    for side in _sides(prob):
        rows = np.array(assignment[side], dtype=float).copy()
        for row in rows:
            if row[0] < 0:
                continue
            for col, length in ((0, lengths[side]), (1, l1)):
                t = tau[int(row[col])] + row[col + 2] / length
                base = int(np.argmin(np.abs(tau - t)))
                row[col], row[col + 2] = base, (t - tau[base]) * length
        out[side] = rows
    return out


def _assign(prob: Problem, state: State, keep: dict) -> tuple[dict, bool]:
    """Contact points per side, an (SLOTS, 5) array of (membrane node, particle node, eps,
    delta, free): the membrane point eps (arclength) beyond its node and the particle point
    delta beyond its node of region 1, -1 nodes for unused slots; ``free`` 1 for a point that
    is the membrane's closest to the particle, 0 for one pinned at ``EDGE_GAP`` from the
    contact edge (its closest point merged into the edge). The points of ``keep`` stay
    (rebased); a new one goes to each local minimum (over the membrane nodes) of the
    distance to the particle below ``ADD_GAP`` (or inside it), not within ``EDGE_GAP`` of a
    contact edge and not within ``COVERED`` of a point already there. Returns (the
    assignment, whether a point was added)."""
    mem_l, mem_r, part = state.membrane_parts["nodes"]
    tau = prob.region.tau
    lengths = _outer_lengths(prob, state.x_full)
    keep = _rebase(prob, keep, state.x_full, state.f) if keep else {}
    out, added = {}, False
    for side, nodes in (("L", mem_l), ("R", mem_r)):
        if side not in _sides(prob):
            continue
        length = lengths[side]
        to_edge = length * ((1.0 - tau) if side == "L" else tau)
        signed = geometry.distance_to_polyline(nodes, state.particle_xy)
        signed[geometry.depth_inside(nodes, state.particle_xy) > 0] *= -1.0
        rows, points = [], []
        for r in keep.get(side, np.zeros((0, 5))):
            u = tau[int(r[0])] * length + r[2]
            if r[0] < 0 or any(abs(u - other) < 1e-6 for other in points):
                continue                 # two points that slid onto each other: one is enough
            rows.append(r)
            if r[4] > 0:
                points.append(u)
        interior = np.arange(1, len(nodes) - 1)
        minima = interior[(signed[interior] <= signed[interior - 1])
                          & (signed[interior] <= signed[interior + 1])]
        minima = [i for i in minima if (signed[i] < ADD_GAP and to_edge[i] >= EDGE_GAP)]
        minima.sort(key=lambda i: signed[i])
        for i in minima:
            if len(rows) >= SLOTS:
                break
            if any(abs(tau[i] * length - u) < COVERED for u in points):
                continue
            j = int(np.argmin(((part - nodes[i]) ** 2).sum(axis=1)))
            rows.append(np.array([i, j, 0.0, 0.0, 1.0]))
            points.append(tau[i] * length)
            added = True
        table = np.zeros((SLOTS, 5))
        table[:, :2] = -1
        for k, row in enumerate(rows[:SLOTS]):
            table[k] = row
        out[side] = table
    return out, added


def asymmetric_perturbation(state: State, amount: float) -> np.ndarray:
    """The full variables of ``state`` moved off the mirror-symmetric family by ``amount``: both
    contact-edge angles turned by it (elastic) or the contact start s0 shifted (rigid)."""
    x = state.x_full.copy()
    lay = decision_layout(Variant.of(state.particle).kind, state.numerics.modes)
    if "alpha_L" in lay:
        x[lay["alpha_L"]] += amount
        x[lay["alpha_R"]] += amount
    else:
        x[lay["s0"]] += amount
    return x


def mirrored_assignment(prob: Problem, assignment: dict) -> dict:
    """The contact points of a symmetric state (left side only) for the full NLP ``prob``:
    the left points and their mirror images on the right (nodes tau -> 1 - tau, offsets
    reversed)."""
    left = np.asarray(assignment["L"], dtype=float)
    q = len(prob.region.tau)
    right = left.copy()
    used = left[:, 0] >= 0
    right[used, :2] = q - 1 - left[used, :2]
    right[used, 2:4] = -left[used, 2:4]
    return {"L": left, "R": right}


def binding_pairs(prob: Problem, state: State, assignment: dict) -> dict:
    """The (membrane node, particle node) pairs of ``assignment`` whose contact points touch
    (gap below 1e-7) at ``state``, per side."""
    p = parameters(prob, state.particle, sigma=state.sigma, f=state.f,
                   contact_center=state.contact_center or 0.0, assignment=assignment)
    w = np.concatenate([prob.reduce @ state.x_full, _offsets(prob, assignment)])
    gap = np.array(prob.constraints(w, p)).ravel()[prob.g_contact]
    out = {}
    for n, side in enumerate(_sides(prob)):
        rows = assignment[side]
        g = gap[n * SLOTS:(n + 1) * SLOTS]
        out[side] = [(int(r[0]), int(r[1])) for r, gk in zip(rows, g, strict=True)
                     if r[0] >= 0 and gk < 1e-7]
    return out
