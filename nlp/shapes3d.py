"""Shapes of revolution of area 4 pi a^2 for the axisymmetric (3D) geometry: the spheroid's
scale, the spheroid of a given reduced volume, and a vesicle's free shape (least bending at
fixed area and reduced volume v = V / (4 pi a^3 / 3)) of the family prolate, oblate or
stomatocyte. Lengths in a, bending in pi kappa.

Public: :func:`spheroid_scale`, :func:`spheroid_of_volume`, :func:`vesicle_free_shape`
(:class:`VesicleShape`), :func:`free_shape` (also v = 1, the sphere), :func:`section`,
:func:`crosses_itself`, :func:`wall_gap`, :data:`FAMILIES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from .fourier import SineRegion, gauss_legendre
from .geometry import self_intersects, trace
from .validation import check_modes

#: Gauss-Legendre nodes of the spheroid's area integral.
AREA_NODES = 64
#: The free-shape families: the start (spheroid, or the stomatocyte's continuation) Ipopt
#: finds the local minimum from.
FAMILIES = ("prolate", "oblate", "stomatocyte")
#: The stomatocyte branch is started at this v from two nested spheres joined by a neck and
#: followed in v in steps of at most STOMATOCYTE_STEP, halved on a jump down to
#: STOMATOCYTE_MIN_STEP (docs/axisymmetric.md, "Stomatocytes").
STOMATOCYTE_SEED_V = 0.5
STOMATOCYTE_STEP = 0.01
STOMATOCYTE_MIN_STEP = 1e-4
#: A stomatocyte's meridian turns past psi = STOMATOCYTE_PSI (rad) inside its invagination
#: (1.63 pi to 1.82 pi along the branch; the biconcave oblate reaches 1.14 pi at most).
STOMATOCYTE_PSI = 1.4 * math.pi


def spheroid_scale(q: float) -> float:
    """Equatorial semi-axis b (units a) of the spheroid (b, b, q b) of area 4 pi a^2."""
    t, w = gauss_legendre(AREA_NODES)
    th = math.pi * t
    integral = math.pi * float(np.dot(w, np.sin(th) * np.sqrt(np.cos(th) ** 2
                                                               + q * q * np.sin(th) ** 2)))
    return math.sqrt(2.0 / integral)


@dataclass(frozen=True)
class VesicleShape:
    """The axisymmetric free shape of a vesicle particle of area 4 pi a^2 and reduced volume v:
    ``bending`` = int (c1 + c2)^2 r ds in units pi kappa1 (8 for the sphere), ``family``
    (:data:`FAMILIES`: the start it was found from), the meridian ``r``, ``z``,
    ``psi`` at the nodes (pole to pole), its length, and ``converged``."""

    v: float
    family: str
    bending: float
    length: float
    r: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    psi: np.ndarray = field(repr=False)
    converged: bool = True
    amplitudes: tuple[float, ...] = ()


@lru_cache(maxsize=8)
def _vesicle_problem(modes: int, nodes: int,
                     warm: bool = False) -> tuple[ca.Function, SineRegion, ca.Function]:
    """Least bending at fixed area 4 pi and volume 4 pi v / 3: the meridian from the lower
    pole (psi = 0) to the upper pole (psi = pi), psi = pi tau + sine series; r at the nodes are
    variables. At the poles sin psi / r -> dpsi/ds (regular): the Gauss nodes never reach them.
    ``warm``: for continuation from a solved shape (Ipopt keeps the start: no push off the
    bound r > 0, a small initial barrier; without it a step off the stomatocyte's r ~ 1e-3
    pole nodes can throw the solve onto the oblate branch)."""
    reg = SineRegion(modes, nodes)
    tau = reg.tau
    jpi = np.pi * np.arange(1, modes + 1)
    dbasis = np.cos(np.outer(tau, jpi)) * jpi[None, :]
    p = ca.SX.sym("p", 1)
    w = ca.SX.sym("w", modes + 1 + len(tau))
    amps, length, r = w[:modes], w[modes], w[modes + 1:]
    psi = np.pi * tau + ca.mtimes(reg.basis, amps)
    dpsi = np.pi + ca.mtimes(dbasis, amps)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    r_int = length * reg.cumulate(cpsi)
    mean = dpsi / length + spsi / r
    energy = length * ca.dot(reg.weights, mean * mean * r)
    g = ca.vertcat(r - r_int, length * ca.dot(reg.weights, cpsi),
                   length * ca.dot(reg.weights, r) - 2.0,
                   length * ca.dot(reg.weights, r * r * spsi) - 4.0 * p[0] / 3.0)
    ipopt = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 500}
    if warm:
        ipopt.update(bound_push=1e-9, bound_frac=1e-9, mu_init=1e-7)
    opts = {"print_time": False, "ipopt": ipopt}
    solver = ca.nlpsol(f"vesicle_{modes}", "ipopt", {"x": w, "p": p, "f": energy, "g": g}, opts)
    shape = ca.Function("vesicle_shape", [w], [r, length * reg.cumulate(spsi), psi])
    return solver, reg, shape


def spheroid_of_volume(v: float, prolate: bool) -> float:
    """Aspect ratio q of the prolate (q > 1) or oblate (q < 1) spheroid of reduced volume v."""
    lo, hi = (1.0, 50.0) if prolate else (0.01, 1.0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        bigger = mid * spheroid_scale(mid) ** 3 > v
        if prolate:
            lo, hi = (mid, hi) if bigger else (lo, mid)
        else:
            lo, hi = (lo, mid) if bigger else (mid, hi)
    return 0.5 * (lo + hi)


def _check_family(family: str) -> None:
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {' | '.join(FAMILIES)}, got {family!r}")


def _solve(v: float, x0: np.ndarray, modes: int, nodes: int,
           warm: bool = False) -> tuple[np.ndarray, float, bool]:
    """(x, bending, converged) of the free-shape NLP at v from x0."""
    solver, reg, _ = _vesicle_problem(modes, nodes, warm)
    lbx = np.full(len(x0), -np.inf)
    lbx[modes], lbx[modes + 1:] = 0.1, 1e-8
    n_g = len(reg.tau) + 3
    sol = solver(x0=x0, p=[float(v)], lbx=lbx, ubx=np.inf, lbg=np.zeros(n_g),
                 ubg=np.zeros(n_g))
    return np.array(sol["x"]).ravel(), float(sol["f"]), bool(solver.stats()["success"])


def _spheroid_start(v: float, family: str, reg: SineRegion) -> np.ndarray:
    """The NLP's variables for the prolate or oblate spheroid of reduced volume v."""
    q = spheroid_of_volume(v, family == "prolate")
    b = spheroid_scale(q)
    th = np.linspace(0.0, math.pi, 4001)
    speed = b * np.sqrt(np.cos(th) ** 2 + q * q * np.sin(th) ** 2)
    s = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(th))]
    psi0 = np.interp(reg.tau * s[-1], s, np.arctan2(q * np.sin(th), np.cos(th)))
    amps, *_ = np.linalg.lstsq(reg.basis, psi0 - np.pi * reg.tau, rcond=None)
    r0 = np.interp(reg.tau * s[-1], s, b * np.sin(th))
    return np.r_[amps, s[-1], r0]


def _nested_spheres(v: float, reg: SineRegion, delta: float = 0.5,
                    rho: float = 0.15) -> np.ndarray:
    """The NLP's variables for two nested spheres (R1^2 + R2^2 = 1, R1^3 - R2^3 = v): the
    outer one from the lower pole to psi = pi - delta, a neck arc of radius rho turning to
    2 pi - eps, the inner sphere back down to psi = pi at its lower pole (r returns to 0)."""
    lo, hi = math.sqrt(0.5), 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid ** 3 - (1.0 - mid * mid) ** 1.5 < v else (lo, mid)
    r1 = 0.5 * (lo + hi)
    r2 = math.sqrt(1.0 - r1 * r1)
    eps = math.asin(min(0.99, (r1 - rho) * math.sin(delta) / (r2 + rho)))
    l1, l2 = r1 * (math.pi - delta), rho * (math.pi + delta - eps)
    length = l1 + l2 + r2 * (math.pi - eps)
    s = reg.tau * length
    psi = np.where(s < l1, s / r1, np.where(s < l1 + l2, math.pi - delta + (s - l1) / rho,
                                            2.0 * math.pi - eps - (s - l1 - l2) / r2))
    amps, *_ = np.linalg.lstsq(reg.basis, psi - np.pi * reg.tau, rcond=None)
    r0 = length * np.asarray(reg.cumulate(np.cos(psi))).ravel()
    return np.r_[amps, length, np.maximum(r0, 1e-6)]


def _psi(x: np.ndarray, reg: SineRegion) -> np.ndarray:
    return np.pi * reg.tau + reg.basis @ x[:reg.modes]


def _upright(x: np.ndarray, reg: SineRegion) -> np.ndarray:
    """The same shape with its invagination opening upwards (the convex pole first): psi(tau)
    -> pi - psi(1 - tau), i.e. b_m -> (-1)^m b_m and r reversed (the nodes are symmetric)."""
    psi = _psi(x, reg)
    if psi.max() >= STOMATOCYTE_PSI or psi.min() > math.pi - STOMATOCYTE_PSI:
        return x
    m = np.arange(1, reg.modes + 1)
    return np.r_[x[:reg.modes] * (-1.0) ** m, x[reg.modes], x[reg.modes + 1:][::-1]]


def _same_branch(x0: np.ndarray, x1: np.ndarray, jump: float, h: float,
                 reg: SineRegion) -> bool:
    """A continuation step stayed on the stomatocyte branch: the meridian still turns past
    STOMATOCYTE_PSI, its largest angle moved by < 0.05 pi, and the bending moved by
    ``jump`` (from its linear prediction) < 0.2 |h| + 1e-4 (``jump`` nan on the first step:
    then the bending itself moved by < 5 |h|; the stomatocyte's slope is about -1)."""
    p0, p1 = _psi(x0, reg).max(), _psi(x1, reg).max()
    return p1 > STOMATOCYTE_PSI and abs(p1 - p0) < 0.05 * math.pi and (
        abs(jump) < 0.2 * abs(h) + 1e-4 if math.isfinite(jump) else True)


@lru_cache(maxsize=32)
def _stomatocyte(v: float, modes: int, nodes: int) -> tuple[np.ndarray, float, float]:
    """(x, bending, v reached): the stomatocyte branch from STOMATOCYTE_SEED_V towards v."""
    reg = _vesicle_problem(modes, nodes)[1]
    x, bend, ok = _solve(STOMATOCYTE_SEED_V, _nested_spheres(STOMATOCYTE_SEED_V, reg),
                         modes, nodes)
    x, bend, ok = _solve(STOMATOCYTE_SEED_V, _upright(x, reg), modes, nodes, warm=True)
    at, slope = STOMATOCYTE_SEED_V, math.nan
    h = math.copysign(STOMATOCYTE_STEP, v - STOMATOCYTE_SEED_V)
    if not ok or _psi(x, reg).max() < STOMATOCYTE_PSI:
        return x, bend, math.nan
    while at != v and abs(h) >= STOMATOCYTE_MIN_STEP:
        nxt = v if abs(v - at) <= abs(h) else at + h
        x1, b1, ok = _solve(nxt, x, modes, nodes, warm=True)
        jump = b1 - bend - slope * (nxt - at)
        if math.isnan(slope) and abs(b1 - bend) > 5.0 * abs(nxt - at):
            jump = math.inf
        if ok and _same_branch(x, x1, jump, nxt - at, reg):
            slope, at, x, bend = (b1 - bend) / (nxt - at), nxt, x1, b1
            h = math.copysign(min(1.5 * abs(h), STOMATOCYTE_STEP), h)
        else:
            h /= 2.0
    return x, bend, at


def vesicle_free_shape(v: float, family: str = "prolate", *, modes: int = 40,
                       nodes: int | None = None) -> VesicleShape:
    """The axisymmetric shape of least bending at area 4 pi a^2 and reduced volume v in
    (0, 1) of ``family`` (:data:`FAMILIES`; ``nodes`` Gauss nodes, default modes + 24).
    Prolate and oblate start from the spheroid of the same v (Ipopt finds the local minimum
    of that family). The stomatocyte (invagination opening upwards, its convex pole at z = 0)
    is followed in v from STOMATOCYTE_SEED_V; a v its branch does not reach is a ValueError.
    ``converged`` also requires a meridian section that does not cross itself."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v < 1.0:
        raise ValueError(f"reduced_volume must be in (0, 1) (v = 1 is the sphere), got {v!r}")
    _check_family(family)
    modes = check_modes(modes)
    nodes = nodes or modes + 24
    reg, shape = _vesicle_problem(modes, nodes)[1:]
    if family == "stomatocyte":
        x, bend, reached = _stomatocyte(float(v), modes, nodes)
        if reached != float(v):
            raise ValueError(f"reduced_volume {v!r}: no stomatocyte free shape there (its "
                             f"branch, followed from v = {STOMATOCYTE_SEED_V}, ends at "
                             f"v = {reached:.4f} at {modes} modes)")
        ok = True
    else:
        x, bend, ok = _solve(float(v), _spheroid_start(float(v), family, reg), modes, nodes)
    r, z, psi = (np.array(a).ravel() for a in shape(x))
    out = VesicleShape(float(v), family, bend, float(x[modes]), r, z, psi, ok,
                       tuple(map(float, x[:modes])))
    return out if not crosses_itself(out) else replace(out, converged=False)


def section(shape: VesicleShape, points: int = 801) -> np.ndarray:
    """The meridian (r, z) of a free shape (a), lower pole to upper pole, on ``points``
    equally spaced arclengths, traced from its sine series."""
    tau = np.linspace(0.0, 1.0, points)
    m = np.arange(1, len(shape.amplitudes) + 1)
    psi = np.pi * tau + np.sin(np.pi * np.outer(tau, m)) @ np.array(shape.amplitudes)
    return trace(psi, shape.length)


def crosses_itself(shape: VesicleShape) -> bool:
    """True if the closed meridian section (the meridian and its mirror image) crosses
    itself: e.g. a stomatocyte whose inner sheet passes through its outer sheet."""
    xy = section(shape)
    return self_intersects(np.vstack([xy, (xy * [-1.0, 1.0])[-2::-1]]))


def wall_gap(shape: VesicleShape) -> float:
    """The thinnest wall (a): the least distance between two points of the meridian more than a
    quarter of its length apart (for a convex shape a chord; for a stomatocyte the gap between
    its inner and outer sheets)."""
    xy = section(shape, 401)
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    i, j = np.triu_indices(len(xy), 101)
    return float(d[i, j].min())


def free_shape(v: float, family: str = "prolate", *, modes: int = 40,
               nodes: int | None = None) -> VesicleShape:
    """:func:`vesicle_free_shape` for v in (0, 1), and at v = 1 the sphere itself (the only
    shape of that area and volume): bending 8 (units pi kappa1), meridian length pi."""
    if isinstance(v, (int, float)) and not isinstance(v, bool) and v == 1.0:
        _check_family(family)
        if family == "stomatocyte":
            raise ValueError("reduced_volume 1 is the sphere: no stomatocyte there, use v < 1")
        tau = SineRegion(check_modes(modes), nodes or modes + 24).tau
        return VesicleShape(1.0, family, 8.0, math.pi, np.sin(np.pi * tau),
                            1.0 - np.cos(np.pi * tau), np.pi * tau, True, (0.0,) * modes)
    return vesicle_free_shape(v, family, modes=modes, nodes=nodes)
