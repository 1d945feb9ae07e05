"""Independent shooting solution of the free membrane around a rigid sphere wrapped to f.

    OMP_NUM_THREADS=1 .venv/bin/python bench/shooting_sphere.py validate [--sigma 2 --f 0.3 0.6]
    OMP_NUM_THREADS=1 .venv/bin/python bench/shooting_sphere.py count --sigma 10 --f 0.93
    OMP_NUM_THREADS=1 .venv/bin/python bench/shooting_sphere.py cusp [--sigma 9.5 9.75 9.8]

Prints markdown tables: ``validate`` against nlp.axisym (modes 80; the one import of nlp),
``count`` every free membrane at each f, ``cusp`` the tension where a second one first
appears and, at each --sigma, the fold of the forward branch and the jump a continuation step
across it makes (about 10 s a tension, one core).

Units as in :mod:`nlp.axisym`: lengths in a (the sphere's radius), energies in pi kappa2,
sigma-bar = 2 sigma a^2 / kappa2, decay length lambda = sqrt(2 / sigma-bar), f = wrapped area
fraction, gamma_eq = (1/2) d dE_el / df.

Shape equations (Hamiltonian form of Juelicher & Seifert, zero pressure; kappa = 1 and
sigma = sigma-bar / 2 inside the ODE). The outer membrane's meridian has arclength s, tangent
angle psi (dr/ds = cos psi, dz/ds = sin psi) and momenta p = r (c1 + c2) = r psi' + sin psi,
q (conjugate to r):

    psi' = (p - sin psi) / r,   p' = p cos psi / r + q sin psi,
    q'   = p^2 / (2 r^2) - p sin psi / r^2 + sigma.

The momentum conjugate to z (the vertical force) is 0: the decaying far field K0 carries no
force, and z is free. The arclength is free, so H = p^2/(2r) - p sin psi / r - sigma r +
q cos psi = 0, which fixes q at the contact line (cos psi != 0, i.e. f != 1/2). At fixed f the
contact line (r, z) = (sin t, -cos t), t = arccos(1 - 2f), and psi = t are fixed; the one free
parameter is the membrane's meridional curvature c = psi'(0) there. The shot is integrated
outwards to R = 1 + far lambda; the mismatch is the growing Bessel component there,
psi = A K1(r/lambda) + B I1(r/lambda), m = B I1(R/lambda). A root m(c) = 0 is a free membrane;
its energy is int [(c1 + c2)^2 + sigma-bar (1 - cos psi)] r ds up to R, plus the linear tail
psi(R)^2 x K0(x)/K1(x), plus the sphere's cap 8 f + 2 sigma-bar f^2. The contact curvature
condition gives gamma_eq = (1 - c)^2 independently of the finite difference of dE_el.

A shot to a far R is exponentially sensitive to c (the I1 mode), so a root is found at
R = 1 + 2 lambda and refined at 4 and 8 lambda, each from the last (:func:`refine`; 4 and 8
agree to 1e-13 in f on the branch). Solutions at fixed f are counted from sign changes of m on
a grid of c (:func:`count`). Near f = 0.93 the branch is traced with c as its parameter, f(c)
from m(f; c) = 0 (:func:`branch_f`): a second solution exists where f(c) is not monotonic,
and it first appears where the least slope df/dc reaches 0 (a cusp, :func:`cusp_sigma`).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import i1e, k0e, k1e

#: Matching radius R = 1 + FAR lambda (the NLP's R_out with far = 4; 8 here).
FAR = 8.0
RTOL, ATOL = 1e-11, 1e-13
#: A shot ends (no root there) when it comes this close to the axis (a), turns by more than
#: 3 pi / 2, or its membrane energy passes 2 (8 + 2 sigma-bar) (twice the enveloped state).
AXIS = 1e-4


@dataclass(frozen=True)
class Shot:
    """One shot at (sigma-bar, f, c): mismatch ``m`` (nan if the shot did not reach R),
    ``energy`` = dE_el (pi kappa2), ``neck`` (smallest r), ``inside`` (largest depth of the
    membrane inside the sphere, 1 - r^2 - z^2 more than 0.02 a from the contact line, >= 0);
    both at the integrator's steps."""

    sigma: float
    f: float
    c: float
    m: float
    energy: float
    neck: float
    inside: float

    @property
    def gamma_eq(self) -> float:
        """The contact curvature condition c = 1/a - sqrt(gamma-bar) (the free membrane
        bends away from the sphere): (1 - c)^2."""
        return (self.c - 1.0) ** 2


def _rhs(sig: float, sigma_bar: float):
    def rhs(_s, y):
        psi, r, _z, p, q, _e = y
        sn, cs = math.sin(psi), math.cos(psi)
        return [(p - sn) / r, cs, sn, p * cs / r + q * sn,
                p * p / (2 * r * r) - p * sn / (r * r) + sig,
                p * p / r + sigma_bar * r * (1.0 - cs)]
    return rhs


def _events(r_match: float, e_max: float):
    def out(_s, y):
        return y[1] - r_match
    out.terminal, out.direction = True, 1

    def axis(_s, y):
        return y[1] - AXIS
    axis.terminal = True

    def curl(_s, y):
        return abs(y[0]) - 1.5 * math.pi
    curl.terminal = True

    def costly(_s, y):
        return y[5] - e_max
    costly.terminal = True
    return [out, axis, curl, costly]


def check_inputs(sigma: float, f: float) -> None:
    """One-line ValueError for a tension or wrapping degree out of range."""
    if not (math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma must be > 0, got {sigma!r}")
    if not (0.0 < f < 1.0) or abs(f - 0.5) < 1e-9:
        raise ValueError(f"f must be in (0, 1) and != 1/2, got {f!r}")


def shoot(sigma: float, f: float, c: float, far: float = FAR) -> Shot:
    """Integrate the free membrane from the contact line at curvature c (1/a) to R."""
    check_inputs(sigma, f)
    t = math.acos(1.0 - 2.0 * f)
    r0, z0, sig = math.sin(t), -math.cos(t), 0.5 * sigma
    p0 = r0 * c + math.sin(t)
    q0 = (sig * r0 - p0 * p0 / (2 * r0) + p0 * math.sin(t) / r0) / math.cos(t)
    lam = math.sqrt(2.0 / sigma)
    r_match = 1.0 + far * lam
    sol = solve_ivp(_rhs(sig, sigma), (0.0, 20.0 * r_match + 20.0), [t, r0, z0, p0, q0, 0.0],
                    method="DOP853", rtol=RTOL, atol=ATOL,
                    events=_events(r_match, 16.0 + 4.0 * sigma))
    ys = sol.y
    neck = float(ys[1].min())
    away = np.hypot(ys[1] - r0, ys[2] - z0) > 0.02
    depth = 1.0 - ys[1] ** 2 - ys[2] ** 2
    inside = float(max(0.0, depth[away].max())) if away.any() else 0.0
    if not (sol.status == 1 and len(sol.t_events[0])):
        return Shot(sigma, f, c, math.nan, math.nan, neck, inside)
    psi, r, _z, p, _q, e = sol.y_events[0][0]
    x = r / lam
    dpsi_dx = lam * (p - math.sin(psi)) / r / math.cos(psi)
    # scaled Bessel functions: K1 = k1e e^-x, I1 = i1e e^x; K1' = -K0 - K1/x
    k1, k1p = k1e(x), -(k0e(x) + k1e(x) / x)
    m = x * (dpsi_dx * k1 - psi * k1p) * i1e(x)      # B I1(x) (the e^-x e^x cancel)
    tail = psi * psi * x * k0e(x) / k1e(x)
    energy = e + tail + 8.0 * f + 2.0 * sigma * f * f
    return Shot(sigma, f, c, float(m), float(energy), neck, inside)


def roots(sigma: float, f: float, c_grid: np.ndarray, far: float = FAR) -> list[Shot]:
    """Every root of m(c) bracketed by a sign change between neighbouring grid points where
    both shots reach R (brentq to 1e-13 in c)."""
    ms = [shoot(sigma, f, c, far).m for c in c_grid]
    out = []
    for i in range(len(ms) - 1):
        if math.isfinite(ms[i]) and math.isfinite(ms[i + 1]) and ms[i] * ms[i + 1] < 0:
            c = brentq(lambda u: shoot(sigma, f, u, far).m, c_grid[i], c_grid[i + 1],
                       xtol=1e-13, rtol=1e-14)
            out.append(shoot(sigma, f, c, far))
    return out


def _bracket_root(fun, x0: float, step: float, lo: float = -math.inf,
                  hi: float = math.inf) -> float | None:
    """A root of fun near x0: brackets [x0 - d, x0 + d] with d = step, 2 step, ... (both ends
    finite, a sign change), then brentq; None if none within 12 doublings."""
    d = step
    for _ in range(12):
        a, b = max(lo, x0 - d), min(hi, x0 + d)
        fa, fb = fun(a), fun(b)
        if math.isfinite(fa) and math.isfinite(fb) and fa * fb < 0:
            return brentq(fun, a, b, xtol=1e-14, rtol=1e-15)
        d *= 2.0 if math.isfinite(fa) and math.isfinite(fb) else 0.5   # a curl: closer
    return None


def refine(sigma: float, f: float, c0: float, fars: tuple[float, ...] = (2.0, 4.0, 8.0),
           step: float = 1e-2) -> Shot | None:
    """The root of m(c) near c0 at fixed f, refined through growing matching radii (a shot to
    a far R is exponentially sensitive to c, so each radius starts from the last root)."""
    c = c0
    for i, far in enumerate(fars):
        c = _bracket_root(lambda u, fr=far: shoot(sigma, f, u, fr).m, c,
                          step if i == 0 else 1e-5)
        if c is None:
            return None
    return shoot(sigma, f, c, fars[-1])


def f_at(sigma: float, c: float, f0: float,
         fars: tuple[float, ...] = (2.0, 4.0)) -> float | None:
    """The wrapping degree at which contact curvature c is a free membrane (m(f) = 0 near
    f0, f in (1/2, 1)), refined through ``fars`` like :func:`refine`: the branch traced with
    c as its parameter."""
    f = f0
    for i, far in enumerate(fars):
        f = _bracket_root(lambda u, fr=far: shoot(sigma, u, c, fr).m, f,
                          1e-3 if i == 0 else 1e-6, 0.5 + 1e-6, 1.0 - 1e-7)
        if f is None:
            return None
    return f


def branch_f(sigma: float, cs: np.ndarray, f0: float = 0.929) -> np.ndarray:
    """f along the branch at the contact curvatures ``cs`` (increasing; :func:`f_at`, each
    from the linear extrapolation of the last two); nan after the first failure."""
    out = np.full(len(cs), math.nan)
    for i, c in enumerate(cs):
        guess = f0 if i == 0 else out[i - 1]
        if i >= 2:
            guess += (out[i - 1] - out[i - 2]) * (cs[i] - cs[i - 1]) / (cs[i - 1] - cs[i - 2])
        g = f_at(sigma, float(c), min(guess, 1.0 - 1e-6))
        if g is None:
            break
        out[i] = g
    return out


def s_window(sigma: float, cs: np.ndarray) -> tuple[float, float, float]:
    """The least slope df/dc along the branch (a secant of the grid ``cs``) and the local
    maximum and minimum of f(c) after it: three free membranes at every f between them
    (nan if f(c) is monotonic on the grid)."""
    fs = branch_f(sigma, cs)
    slope = np.diff(fs) / np.diff(cs)
    i = int(np.nanargmin(slope))
    if slope[i] >= 0:
        return float(slope[i]), math.nan, math.nan
    j = np.flatnonzero(slope < 0)
    return float(slope[i]), float(fs[j[0]]), float(fs[j[-1] + 1])


def fold_jump(sigma: float, cs: np.ndarray) -> dict[str, float]:
    """Where the forward branch (f increasing from small c) ends at its fold f_max, and the
    free membrane it would land on at the same f (the upper branch, beyond the local minimum
    of f(c)): the jump in dE_el (pi kappa2) and in gamma_eq a continuation step across the fold
    makes. Empty dict if f(c) is monotonic on the grid."""
    fs = branch_f(sigma, cs)
    rise = np.diff(fs) > 0
    if rise[~np.isnan(fs[1:])].all():
        return {}
    i = int(np.argmax(~rise))                         # first local maximum of f(c)
    j = i + int(np.argmax(rise[i:]))                  # the following local minimum
    upper = count(sigma, float(fs[i]), c_lo=float(cs[j]), c_hi=0.95, dc=0.01)
    if not upper:
        return {}
    low, up = shoot(sigma, fs[i], cs[i], 4.0), upper[-1]
    return {"f_max": float(fs[i]), "f_min": float(fs[j]), "c_fold": float(cs[i]),
            "c_up": up.c, "dE": up.energy - low.energy, "dgamma": up.gamma_eq - low.gamma_eq}


def cusp_sigma(lo: float, hi: float, cs: np.ndarray, tol: float = 1e-3) -> float:
    """The tension at which f(c) first stops increasing (bisection on the sign of its least
    slope on the grid ``cs``): below it one free membrane at every f near 0.93, above it
    three in a window of f."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if s_window(mid, cs)[0] > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def count(sigma: float, f: float, c_lo: float = -2.5, c_hi: float = 0.95, dc: float = 0.02,
          fars: tuple[float, ...] = (2.0, 4.0)) -> list[Shot]:
    """Every free membrane at fixed f: sign changes of m on a c grid at R = 1 + 2 lambda (the
    shots reach R over a wide range of c there), each refined through ``fars``."""
    grid = np.arange(c_lo, c_hi + 0.5 * dc, dc)
    found = roots(sigma, f, grid, far=2.0)
    out = [refine(sigma, f, s.c, fars, step=dc) for s in found]
    return [s for s in out if s is not None]


def _nlp_state(sigma: float, f: float):
    from nlp.axisym import Particle3D, solve_state3d  # the comparison only
    return solve_state3d(Particle3D(), sigma, f, modes=80)


def validate(sigma: float, fs: list[float]) -> None:
    """Markdown table: shooting against nlp.axisym (modes 80) at each f."""
    print("| f | dE_el shooting | dE_el NLP | gamma_eq (1 - c)^2 | (1/2) dE/df (FD) | "
          "gamma_eq NLP |")
    print("|---|---|---|---|---|---|")
    h = 1e-4
    for f in fs:
        st = _nlp_state(sigma, f)
        sh = refine(sigma, f, 1.0 - math.sqrt(max(st.gamma_eq, 0.0)))
        lo, hi = (refine(sigma, f + d, sh.c) for d in (-h, h))
        fd = (hi.energy - lo.energy) / (4 * h)
        print(f"| {f} | {sh.energy:.8f} | {st.dE_el:.8f} | {sh.gamma_eq:.7f} | {fd:.7f} | "
              f"{st.gamma_eq:.7f} |")


def table(sigma: float, fs: list[float]) -> None:
    """Markdown table: the free membranes at each f (c, gamma_eq, dE_el, neck, depth)."""
    print("| sigma-bar | f | n | c | gamma_eq | dE_el | neck | inside |")
    print("|---|---|---|---|---|---|---|---|")
    for f in fs:
        sols = count(sigma, f)
        for s in sols:
            print(f"| {sigma} | {f} | {len(sols)} | {s.c:.6f} | {s.gamma_eq:.6f} | "
                  f"{s.energy:.7f} | {s.neck:.4f} | {s.inside:.1e} |", flush=True)


def cusp(sigmas: list[float]) -> None:
    """Markdown: the tension of the cusp, then the fold of the forward branch at each tension
    and the jump (dE_el, gamma_eq) onto the other free membrane at the same f."""
    sc = cusp_sigma(9.40, 9.50, np.arange(0.0, 0.2 + 1e-9, 0.01), tol=2e-4)
    print(f"cusp: sigma-bar_c = {sc:.4f} (sigma~ = {sc / 2:.4f})\n")
    print("| sigma-bar | three solutions for f in | fold c | jump dE_el | jump gamma_eq |")
    print("|---|---|---|---|---|")
    for sigma in sigmas:
        j = fold_jump(sigma, np.arange(-0.8, 0.8 + 1e-9, 0.05))
        if not j:
            print(f"| {sigma} | none | | | |")
            continue
        print(f"| {sigma} | [{j['f_min']:.6f}, {j['f_max']:.6f}] | {j['c_fold']:.2f} | "
              f"{j['dE']:.2e} | {j['dgamma']:.3f} |", flush=True)


def main(argv: list[str] | None = None) -> None:
    """CLI: ``validate``, ``count`` or ``cusp`` (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["validate", "count", "cusp"])
    ap.add_argument("--sigma", type=float, nargs="+", default=None)
    ap.add_argument("--f", type=float, nargs="+", default=[0.3, 0.6, 0.9])
    args = ap.parse_args(argv)
    if args.what == "cusp":
        cusp(args.sigma or [9.5, 9.6, 9.7, 9.75, 9.8, 9.9])
        return
    for sigma in args.sigma or [2.0]:
        (validate if args.what == "validate" else table)(sigma, args.f)


if __name__ == "__main__":
    main()
