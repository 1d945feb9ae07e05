"""An independent multi-start audit of axisymmetric (3D) profiles: is the profile's lowest state
the lowest that exists at f?

    OMP_NUM_THREADS=1 .venv/bin/python bench/multistart3d.py rigid [--modes 40 --f-step 0.05]
    OMP_NUM_THREADS=1 .venv/bin/python bench/multistart3d.py shooting [--sigma 2 10]
    OMP_NUM_THREADS=1 .venv/bin/python bench/multistart3d.py elastic [--v 0.95 0.8 --k 1 5]
    OMP_NUM_THREADS=1 .venv/bin/python bench/multistart3d.py cross [--v 0.8 --k 1 5]

Prints markdown tables. For each (particle, sigma-bar) point :func:`energy_profile3d` runs
once; then at a sample of its grid f many independent solves are started (:func:`starts`):

* cold (the solver's own cold guess), with and without ``cover`` (rigid particles);
* warm from every state of the profile at f and at the neighbouring grid f, with and
  without ``cover``;
* from states of *other* profiles (other sigma-bar, k or family: ``foreign``) near f, as raw
  start vectors (so their multipliers are not reused);
* perturbed starting vectors: the sine amplitudes of the cold guess and of the profile's
  lowest state at f, each amplitude m shifted by eps * scale * N(0, 1) / m (fixed seeds).

A converged state counts if it passes the profile's own acceptance checks (:func:`rejects`):
constraint residual < 1e-8, neck resolved (``State3D.resolved``) and sine tail <= ``TAIL_TOL``
(:func:`nlp.continuation3d.spectral_tail`). The audit reports the lowest such state and how
far it lies below the profile's lowest at that f (``gap`` < 0: the profile missed it).

Units (nlp.axisym): energies in pi kappa2, gamma_eq = (1/2) d dE_el / df. For elastic vesicles
(nlp.elastic3d) dE_el is measured from the particle's own free shape; states of different
free-shape families of the same (v, k) are compared by the whole energy
k B_free(family) + dE_el (:func:`whole_energy`).

``shooting`` lists every free membrane of the rigid sphere at a few f by the independent
shooting solver (bench/shooting_sphere.py) and compares the lowest with the profile's lowest.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nlp.axisym import Numerics3D, Particle3D, State3D
from nlp.continuation3d import TAIL_TOL, Profile3D, energy_profile3d, spectral_tail
from nlp.elastic3d import ElasticVesicle3D, section, solve_any3d
from nlp.geometry import self_intersects

#: A start lands on a state lower than the profile's lowest by more than this (pi kappa2):
#: the profile missed it. The profile itself tells states apart at 1e-6 (DISTINCT).
MISSED = 1e-5
#: Two accepted states at the same f are the same state within this (pi kappa2).
SAME = 1e-6
#: Relative sizes of the random amplitude perturbations, and the seeds used with each.
PERTURBATIONS = (0.1, 0.3, 1.0)
SEEDS = (0, 1, 2)
#: Lowest contact curvature the shooting scans (1/a): gamma_eq = (1 - c)^2 up to 36 (the
#: sphere's gamma_eq stays below 20 at sigma-bar <= 10).
C_LO = -5.0


@dataclass(frozen=True)
class Start:
    """One solve of the audit: how it was seeded (``seed``) and the state it converged to."""

    seed: str
    state: State3D

    @property
    def why_not(self) -> str | None:
        """Why the state is not accepted (None: accepted)."""
        return rejects(self.state)


@dataclass(frozen=True)
class Audit:
    """The multi-start audit at one f: the profile's lowest dE_el there (nan if the profile has
    no state at f), and every start."""

    f: float
    profile_low: float
    profile_low_accepted: bool
    starts: tuple[Start, ...] = field(repr=False)

    @property
    def accepted(self) -> list[Start]:
        """The starts whose state passes :func:`rejects`, lowest first."""
        return sorted((s for s in self.starts if s.why_not is None), key=lambda s: s.state.dE_el)

    @property
    def best(self) -> Start | None:
        """The lowest accepted state (None if no start gave one)."""
        acc = self.accepted
        return acc[0] if acc else None

    @property
    def gap(self) -> float:
        """best dE_el - the profile's lowest (pi kappa2; < -MISSED: the profile missed a
        lower state; nan if either is missing)."""
        return self.best.state.dE_el - self.profile_low if self.best else math.nan

    @property
    def missed(self) -> bool:
        """True if an accepted state lies below the profile's lowest by more than MISSED, or
        the profile has no state at f and a start found one."""
        if self.best is None:
            return False
        return math.isnan(self.profile_low) or self.gap < -MISSED

    def distinct(self) -> list[Start]:
        """One accepted start per distinct state (dE_el apart by more than SAME), lowest first."""
        out: list[Start] = []
        for s in self.accepted:
            if not out or s.state.dE_el - out[-1].state.dE_el > SAME:
                out.append(s)
        return out


def rejects(st: State3D) -> str | None:
    """Why a solved state is not a state the profile would accept, or None: not converged,
    constraint residual >= 1e-8, neck unresolved, or sine tail > TAIL_TOL."""
    if not st.converged:
        return f"not converged ({st.status})"
    if not st.residual < 1e-8:
        return f"residual {st.residual:.1e}"
    if not st.resolved:
        return f"neck unresolved ({st.neck:.4f} a)"
    tail = spectral_tail(st)
    if tail > TAIL_TOL:
        return f"sine tail {tail:.1e}"
    return None


def whole_energy(st: State3D) -> float:
    """dE_el plus, for an elastic vesicle, k B_free of its own family (pi kappa2): the energy
    from the flat membrane and a particle of zero bending, comparable across families."""
    p = st.particle
    if isinstance(p, ElasticVesicle3D):
        return st.dE_el + p.stiffness_ratio * p.free_bending(st.numerics.modes)
    return st.dE_el


def amplitude_blocks(st: State3D) -> list[slice]:
    """The slices of a state's start vector that hold sine amplitudes: the outer membrane's
    (rigid: x[1:N+1]); elastic: the contact region's, the free part's and the outer
    membrane's, each a cubic coefficient and N amplitudes (nlp.elastic3d's layout: alpha,
    L3, L4, then the three blocks). Checked against ``State3D.outer_sines``."""
    n = st.numerics.modes
    if isinstance(st.particle, ElasticVesicle3D):
        blocks = [slice(3 + j * (n + 1), 3 + (j + 1) * (n + 1)) for j in range(3)]
        outer = slice(blocks[2].start + 1, blocks[2].stop)
    else:
        blocks = [slice(1, n + 1)]
        outer = blocks[0]
    if not np.array_equal(st.x[outer], st.outer_sines()[0]):
        raise RuntimeError("amplitude layout of the state's vector changed")
    return blocks


def perturbed(st: State3D, eps: float, seed: int) -> np.ndarray:
    """The state's vector with each sine amplitude m (of every block) shifted by
    eps * scale * N(0, 1) / m, scale = the block's largest amplitude (at least 0.05)."""
    rng = np.random.default_rng(seed)
    x = st.x.copy()
    for sl in amplitude_blocks(st):
        a = x[sl]
        scale = max(float(np.abs(a).max()), 0.05)
        m = np.arange(1, len(a) + 1)
        x[sl] = a + eps * scale * rng.standard_normal(len(a)) / m
    return x


def _kind(p) -> tuple:
    """Particles whose states share a start-vector layout."""
    return ("elastic",) if isinstance(p, ElasticVesicle3D) else ("rigid",)


def near(states: dict[float, State3D], f: float, width: float) -> list[State3D]:
    """The states (by f) within ``width`` of f."""
    return [st for g, st in sorted(states.items()) if abs(g - f) <= width + 1e-9]


def starts(particle, sigma: float, f: float, numerics: Numerics3D, profile: Profile3D,
           width: float, foreign: Sequence[Profile3D] = ()) -> Iterator[Start]:
    """Every start of the audit at f (module docstring); ``width``: how far in f a warm
    start's state may lie (one grid step)."""
    covers = (False,) if isinstance(particle, ElasticVesicle3D) else (False, True)

    def run(seed: str, **kw) -> Iterator[Start]:
        for c in covers:
            st = solve_any3d(particle, sigma, f, numerics=numerics, cover=c, **kw)
            yield Start(f"{seed}{' +cover' if c else ''}", st)

    cold = solve_any3d(particle, sigma, f, numerics=numerics)
    yield Start("cold", cold)
    if len(covers) > 1:
        yield Start("cold +cover", solve_any3d(particle, sigma, f, numerics=numerics,
                                               cover=True))
    for name, states in profile.states.items():
        for g in near(states, f, width):
            yield from run(f"warm {name} f={g.f:.4f}", guess=g)
    for other in foreign:
        for name, states in other.states.items():
            for g in near(states, f, width):
                if _kind(g.particle) == _kind(particle) and g.numerics == numerics:
                    yield from run(f"foreign {_label(g.particle)} s={g.sigma:g} {name} "
                                   f"f={g.f:.4f}", x0=g.x)
    here = [st for states in profile.states.values() for g, st in states.items()
            if abs(g - f) < 1e-9]
    bases = [("cold", cold)] + ([("lowest", min(here, key=lambda s: s.dE_el))] if here else [])
    for label, base in bases:
        for eps in PERTURBATIONS:
            for seed in SEEDS:
                yield from run(f"perturbed {label} eps={eps} seed={seed}",
                               x0=perturbed(base, eps, seed))


def _label(p) -> str:
    if isinstance(p, ElasticVesicle3D):
        return f"v={p.reduced_volume:g} k={p.stiffness_ratio:g} {p.family}"
    if p.general:
        return f"rigid v={p.reduced_volume:g}"
    return f"q={p.aspect_ratio:g}"


def label(p) -> str:
    """A short name of a particle for the tables."""
    return _label(p)


def profile_lowest(profile: Profile3D) -> dict[float, tuple[float, bool]]:
    """The profile's lowest dE_el at each f of its states (no full-wrapping row), and whether
    that state passes :func:`rejects`."""
    out: dict[float, tuple[float, bool]] = {}
    for states in profile.states.values():
        for g, st in states.items():
            if g not in out or st.dE_el < out[g][0]:
                out[g] = (st.dE_el, rejects(st) is None)
    return out


def grid_of(profile: Profile3D, f_start: float, f_step: float) -> np.ndarray:
    """The profile's grid f (f_start + j f_step below 1)."""
    n = int(math.floor((1.0 - 1e-9 - f_start) / f_step)) + 1
    return f_start + f_step * np.arange(n)


def audit(particle, sigma: float, fs: Iterable[float], *, profile: Profile3D,
          numerics: Numerics3D, width: float, foreign: Sequence[Profile3D] = ()) -> list[Audit]:
    """The multi-start audit at each f of ``fs`` against ``profile``."""
    low = profile_lowest(profile)
    out = []
    for f in fs:
        f = float(f)
        key = min(low, key=lambda g: abs(g - f)) if low else None
        e, ok = low[key] if key is not None and abs(key - f) < 1e-9 else (math.nan, False)
        out.append(Audit(f, e, ok, tuple(starts(particle, sigma, f, numerics, profile, width,
                                                foreign))))
    return out


def print_audits(name: str, sigma: float, audits: Sequence[Audit]) -> None:
    """Markdown rows: per f the profile's lowest, the lowest accepted start, the gap, the
    number of starts / accepted / distinct accepted states and the best start's seed."""
    for a in audits:
        b = a.best
        dist = a.distinct()
        print(f"| {name} | {sigma:g} | {a.f:.4f} | {a.profile_low:.7f}"
              f"{'' if a.profile_low_accepted or math.isnan(a.profile_low) else ' (u)'} | "
              f"{b.state.dE_el if b else math.nan:.7f} | {a.gap:+.1e} | "
              f"{len(a.starts)}/{len(a.accepted)}/{len(dist)} | "
              f"{'; '.join(f'{d.state.dE_el:.5f}' for d in dist[:4])} | "
              f"{b.seed if b else ''} | {'MISSED' if a.missed else 'ok'} |", flush=True)


HEADER = ("| particle | sigma | f | profile lowest | multi-start lowest | gap | "
          "starts/accepted/distinct | distinct dE_el | best seed | verdict |\n"
          "|---|---|---|---|---|---|---|---|---|---|")


def run_point(particle, sigma: float, *, modes: int, f_step: float, f_start: float,
              every: int = 1, foreign: Sequence[Profile3D] = (),
              profile: Profile3D | None = None) -> tuple[Profile3D, list[Audit]]:
    """One audit point: the profile (unless given) and the audit at every ``every``-th grid f
    (the last grid f included)."""
    num = Numerics3D(modes=modes)
    if profile is None:
        profile = energy_profile3d(particle, sigma, f_start=f_start, f_step=f_step,
                                   numerics=num)
    grid = grid_of(profile, f_start, f_step)
    fs = sorted(set(grid[::every]) | {float(grid[-1])})
    return profile, audit(particle, sigma, fs, profile=profile, numerics=num, width=f_step,
                          foreign=foreign)


# ----------------------------------------------------------------------------- the sphere

def load_shooting():
    """bench/shooting_sphere.py as a module (the independent shooting solver)."""
    spec = importlib.util.spec_from_file_location(
        "shooting_sphere", Path(__file__).resolve().parent / "shooting_sphere.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["shooting_sphere"] = mod
    spec.loader.exec_module(mod)
    return mod


def shooting_check(profile: Profile3D, sigma: float, fs: Sequence[float]) -> list[dict]:
    """At each f: every free membrane of the sphere by shooting (energy, gamma_eq, neck) and
    the profile's lowest at f. The profile's lowest may lie below the shooting's lowest only
    by a lying state (``cover``: the contact edge beyond f), never above it."""
    shooting = load_shooting()
    low = profile_lowest(profile)
    out = []
    for f in fs:
        sols = shooting.count(sigma, f, c_lo=C_LO, c_hi=0.95)
        here = [st for states in profile.states.values() for g, st in states.items()
                if abs(g - f) < 1e-9]
        best = min(here, key=lambda s: s.dE_el) if here else None
        key = min(low, key=lambda g: abs(g - f))
        out.append({"f": f, "shots": sols,
                    "profile": low[key][0] if abs(key - f) < 1e-9 else math.nan,
                    "f_contact": best.f_contact if best else math.nan})
    return out


# ----------------------------------------------------------------------------- elastic vesicles

def shape_aspect(st: State3D) -> float:
    """Height over width of the (deformed) particle of an elastic state (> 1 prolate-like,
    < 1 oblate-like); the rigid particle's label otherwise."""
    r = getattr(st, "particle_r", None)
    if r is None:
        return st.particle.aspect_ratio
    return float(st.height / (2.0 * np.max(r)))


def crosses(st: State3D) -> bool:
    """True if an elastic state's deformed particle section (meridian and mirror image)
    crosses itself: a crumpled particle, which the profile does not test (rigid: False)."""
    if not isinstance(st.particle, ElasticVesicle3D):
        return False
    xy = section(st)["particle"]
    return self_intersects(np.vstack([xy, (xy * [-1.0, 1.0])[-2::-1]]))


def continue_in_v(k: float, sigma: float, start: State3D, vs: Sequence[float],
                  family: str, numerics: Numerics3D) -> list[State3D]:
    """Continue an elastic state at its f in the reduced volume (each solve from the last
    converged state's vector; a failed step is retried from the midpoint once): the states
    at ``vs`` that converged (the continuation stops at the first failure)."""
    out, prev, v_prev = [], start, start.particle.reduced_volume
    for v in vs:
        st = solve_any3d(ElasticVesicle3D(float(v), k, family), sigma, start.f,
                         numerics=numerics, x0=prev.x)
        if not st.converged:
            mid = solve_any3d(ElasticVesicle3D(0.5 * (v + v_prev), k, family), sigma,
                              start.f, numerics=numerics, x0=prev.x)
            if not mid.converged:
                break
            st = solve_any3d(ElasticVesicle3D(float(v), k, family), sigma, start.f,
                             numerics=numerics, x0=mid.x)
            if not st.converged:
                break
        out.append(st)
        prev, v_prev = st, v
    return out


ELASTIC_HEADER = ("| v | k | sigma | f | profile | profile lowest whole (aspect) | lowest "
                  "prolate-like found | lowest oblate-like found | same-shape gap | distinct "
                  "whole (aspect; crosses: the particle's section crosses itself) | same shape "
                  "| any shape |\n"
                  "|---|---|---|---|---|---|---|---|---|---|---|---|")


def lowest_state(profile: Profile3D, f: float) -> State3D | None:
    """The profile's lowest state at f (None if it has none there)."""
    here = [st for states in profile.states.values() for g, st in states.items()
            if abs(g - f) < 1e-9]
    return min(here, key=lambda s: s.dE_el) if here else None


def by_shape(a: Audit, prolate_like: bool) -> Start | None:
    """The audit's lowest accepted start whose particle is prolate-like (aspect > 1) or
    oblate-like (aspect < 1)."""
    for s in a.accepted:
        if (shape_aspect(s.state) > 1.0) == prolate_like:
            return s
    return None


def elastic_row(particle: ElasticVesicle3D, sigma: float, a: Audit,
                profile: Profile3D) -> dict:
    """One audit of an elastic profile in whole energies (:func:`whole_energy`): the
    profile's lowest, the lowest prolate-like and oblate-like accepted starts, and the gap of
    the lowest start of the profile's own shape (same side of aspect 1)."""
    low = lowest_state(profile, a.f)
    out = {"v": particle.reduced_volume, "k": particle.stiffness_ratio, "sigma": sigma,
           "f": a.f, "family": particle.family,
           "profile": whole_energy(low) if low else math.nan,
           "profile_aspect": shape_aspect(low) if low else math.nan}
    for name, flag in (("prolate_like", True), ("oblate_like", False)):
        s = by_shape(a, flag)
        out[name] = whole_energy(s.state) if s else math.nan
        out[name + "_aspect"] = shape_aspect(s.state) if s else math.nan
        out[name + "_seed"] = s.seed if s else ""
    own = out["prolate_like" if out["profile_aspect"] > 1.0 else "oblate_like"]
    out["same_gap"] = own - out["profile"]
    out["distinct"] = [(whole_energy(d.state), shape_aspect(d.state), crosses(d.state))
                       for d in a.distinct()]
    out["missed_same"] = bool(out["same_gap"] < -MISSED or (math.isnan(out["profile"])
                                                            and not math.isnan(own)))
    out["missed_any"] = a.missed
    return out


def print_elastic(particle: ElasticVesicle3D, sigma: float, audits: Sequence[Audit],
                  profile: Profile3D) -> None:
    """Markdown rows of an elastic audit (:func:`elastic_row`)."""
    for a in audits:
        r = elastic_row(particle, sigma, a, profile)
        text = "; ".join(f"{e:.5f} ({q:.2f}{', crosses' if x else ''})"
                         for e, q, x in r["distinct"][:5])
        print(f"| {r['v']:g} | {r['k']:g} | {sigma:g} | {a.f:.4f} | {r['family']} | "
              f"{r['profile']:.6f} ({r['profile_aspect']:.2f}) | {r['prolate_like']:.6f} | "
              f"{r['oblate_like']:.6f} | {r['same_gap']:+.1e} | {text} | "
              f"{'MISSED' if r['missed_same'] else 'ok'} | "
              f"{'MISSED' if r['missed_any'] else 'ok'} |", flush=True)


# ----------------------------------------------------------------------------- CLI

def _rigid(args) -> None:
    print(HEADER)
    points = [(Particle3D(), 2.0), (Particle3D(), 10.0), (Particle3D(2.0), 1.0),
              (Particle3D(0.5), 1.0)]
    profiles = {}
    for p, sigma in points:
        profiles[(label(p), sigma)] = energy_profile3d(
            p, sigma, f_start=args.f_start, f_step=args.f_step,
            numerics=Numerics3D(modes=args.modes))
    for p, sigma in points:
        others = [pr for (n, s), pr in profiles.items() if (n, s) != (label(p), sigma)]
        t0 = time.perf_counter()
        _, audits = run_point(p, sigma, modes=args.modes, f_step=args.f_step,
                              f_start=args.f_start, every=args.every, foreign=others,
                              profile=profiles[(label(p), sigma)])
        print_audits(label(p), sigma, audits)
        print(f"<!-- {label(p)} sigma {sigma:g}: {time.perf_counter() - t0:.0f} s -->",
              flush=True)


def _shooting(args) -> None:
    print("| sigma | f | profile lowest | f_contact | shooting solutions: dE_el (gamma_eq, "
          "neck, depth inside the sphere) | lowest shot - profile |")
    print("|---|---|---|---|---|---|")
    for sigma in args.sigma or [2.0, 10.0]:
        prof = energy_profile3d(Particle3D(), sigma, f_start=args.f_start, f_step=args.f_step,
                                numerics=Numerics3D(modes=args.modes))
        grid = grid_of(prof, args.f_start, args.f_step)
        fs = [float(g) for g in grid if g > 0.2][::4] + [float(grid[-1])]
        for row in shooting_check(prof, sigma, sorted(set(fs))):
            shots = sorted(row["shots"], key=lambda s: s.energy)
            text = "; ".join(f"{s.energy:.6f} ({s.gamma_eq:.3f}, {s.neck:.3f}, {s.inside:.0e})"
                             for s in shots)
            d = shots[0].energy - row["profile"] if shots else math.nan
            print(f"| {sigma:g} | {row['f']:.4f} | {row['profile']:.6f} | "
                  f"{row['f_contact']:.4f} | {text} | {d:+.1e} |", flush=True)


def _elastic(args) -> None:
    """The elastic audit points: the profiles of every (k, family) at one v, then an audit of
    each profile of ``--audit`` families with the others as foreign starts."""
    sigma = args.sigma[0] if args.sigma else 1.0
    num = Numerics3D(modes=args.modes)
    families = args.families or (["prolate", "oblate"] if args.v > 0.88 else ["prolate"])
    profiles = {}
    for k in args.k:
        for fam in families:
            t0 = time.perf_counter()
            p = ElasticVesicle3D(args.v, k, fam)
            profiles[(k, fam)] = energy_profile3d(p, sigma, f_start=args.f_start,
                                                  f_step=args.f_step, numerics=num)
            print(f"<!-- profile v={args.v:g} k={k:g} {fam}: "
                  f"{time.perf_counter() - t0:.0f} s; stops {profiles[(k, fam)].stops}; "
                  f"unresolved {profiles[(k, fam)].unresolved} -->", flush=True)
    print(ELASTIC_HEADER)
    for (k, fam), prof in profiles.items():
        if fam not in (args.audit or ["prolate"]):
            continue
        p = ElasticVesicle3D(args.v, k, fam)
        others = [pr for key, pr in profiles.items() if key != (k, fam)]
        t0 = time.perf_counter()
        _, audits = run_point(p, sigma, modes=args.modes, f_step=args.f_step,
                              f_start=args.f_start, every=args.every, foreign=others,
                              profile=prof)
        print_elastic(p, sigma, audits, prof)
        print(f"<!-- audit v={args.v:g} k={k:g} {fam}: {time.perf_counter() - t0:.0f} s -->",
              flush=True)


def continue_in_f(particle, sigma: float, seeds: dict[float, State3D], grid: np.ndarray,
                  numerics: Numerics3D) -> dict[float, State3D]:
    """An oblate-like branch on ``grid``: from each seed state, steps up and down the grid
    (warm starts), each direction ended by the first start that fails :func:`rejects` or is no
    longer oblate-like (aspect >= 1); the lowest state at each f."""
    out: dict[float, State3D] = {}
    for f0, seed in sorted(seeds.items()):
        for side in (grid[grid > f0 + 1e-9], grid[grid < f0 - 1e-9][::-1]):
            prev = seed
            for g in side:
                st = solve_any3d(particle, sigma, float(g), numerics=numerics, guess=prev)
                if rejects(st) is not None or shape_aspect(st) >= 1.0:
                    break
                prev = st
                if float(g) not in out or st.dE_el < out[float(g)].dE_el:
                    out[float(g)] = st
        if f0 not in out or seed.dE_el < out[f0].dE_el:
            out[f0] = seed
    return out


def _cross_rows(k: float, v: float, sigma: float, prof_o: Profile3D, prof_p: Profile3D,
                grid: np.ndarray, num: Numerics3D) -> dict[float, State3D]:
    """Table rows of :func:`_cross` at f = 0.1 ... 0.9; returns the accepted oblate-like
    states reached at v (by f)."""
    vs = [float(x) for x in np.round(np.arange(0.925, v - 1e-9, -0.025), 6)]
    if vs[-1] != v:
        vs.append(v)
    found = {}
    for f in np.round(np.arange(0.1, 0.95, 0.1), 6):
        g = float(grid[np.argmin(np.abs(grid - f))])
        start, low = lowest_state(prof_o, g), lowest_state(prof_p, g)
        chain = continue_in_v(k, sigma, start, vs, "oblate", num) if start else []
        st = chain[-1] if chain and chain[-1].particle.reduced_volume == v else None
        again = (solve_any3d(ElasticVesicle3D(v, k, "prolate"), sigma, g, numerics=num,
                             x0=st.x) if st else None)
        w_low = whole_energy(low) if low else math.nan
        w_st = whole_energy(st) if st else math.nan
        text = (f"{whole_energy(again):.6f} ({shape_aspect(again):.2f})"
                if again and again.converged else "-")
        why = (rejects(st) or "yes") if st else (
            f"continuation stopped at v = {chain[-1].particle.reduced_volume:g}"
            if chain else "no start")
        if st is not None and rejects(st) is None and shape_aspect(st) < 1.0:
            found[g] = st
        print(f"| {v:g} | {k:g} | {sigma:g} | {g:.4f} | {w_low:.6f} "
              f"({shape_aspect(low) if low else math.nan:.2f}) | {w_st:.6f} "
              f"({shape_aspect(st) if st else math.nan:.2f}) | {w_st - w_low:+.4f} | "
              f"{text} | {why} |", flush=True)
    return found


def _cross(args) -> None:
    """Oblate-like states at v = --v: the lowest states of the v = 0.95 oblate profile at
    f = 0.1 ... 0.9, continued in v (family oblate) down to --v, against the prolate profile
    at --v, in whole energies; each also solved again with the prolate label (the same NLP up
    to the constant k (B_oblate - B_prolate) and R_out). Then the oblate-like branch they give
    on the whole grid (:func:`continue_in_f`) against the prolate profile, and the multi-start
    audit of that branch (the prolate profile's states as foreign starts)."""
    sigma = args.sigma[0] if args.sigma else 1.0
    num = Numerics3D(modes=args.modes)
    head = ("| v | k | sigma | f | prolate profile lowest whole (aspect) | oblate-like whole "
            "(aspect) | oblate-like - prolate | prolate label, same start: whole (aspect) | "
            "accepted |\n|---|---|---|---|---|---|---|---|---|")
    print(head)
    branches = {}
    for k in args.k:
        prof_o = energy_profile3d(ElasticVesicle3D(0.95, k, "oblate"), sigma,
                                  f_start=args.f_start, f_step=args.f_step, numerics=num)
        prof_p = energy_profile3d(ElasticVesicle3D(args.v, k, "prolate"), sigma,
                                  f_start=args.f_start, f_step=args.f_step, numerics=num)
        grid = grid_of(prof_p, args.f_start, args.f_step)
        found = _cross_rows(k, args.v, sigma, prof_o, prof_p, grid, num)
        obl = ElasticVesicle3D(args.v, k, "oblate")
        branches[k] = (obl, continue_in_f(obl, sigma, found, grid, num), prof_p, grid)
    print("\n| v | k | sigma | f | prolate profile lowest whole | oblate-like branch whole "
          "(aspect) | difference | oblate-like gamma_eq |\n|---|---|---|---|---|---|---|---|")
    for k, (_, states, prof_p, grid) in branches.items():
        for g in grid:
            low, st = lowest_state(prof_p, float(g)), states.get(float(g))
            w_low = whole_energy(low) if low else math.nan
            w_st = whole_energy(st) if st else math.nan
            print(f"| {args.v:g} | {k:g} | {sigma:g} | {g:.4f} | {w_low:.6f} | {w_st:.6f} "
                  f"({shape_aspect(st) if st else math.nan:.2f}) | {w_st - w_low:+.4f} | "
                  f"{st.gamma_eq if st else math.nan:.4f} |", flush=True)
    print("\n" + ELASTIC_HEADER)
    for obl, states, prof_p, _ in branches.values():
        branch = Profile3D(None, {"oblate-like": states}, {})
        fs = sorted(states)[::args.every]
        audits = audit(obl, sigma, fs, profile=branch, numerics=num, width=args.f_step,
                       foreign=[prof_p])
        print_elastic(obl, sigma, audits, branch)


def main(argv: list[str] | None = None) -> None:
    """CLI (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["rigid", "shooting", "elastic", "cross"])
    ap.add_argument("--modes", type=int, default=40)
    ap.add_argument("--f-step", type=float, default=0.05)
    ap.add_argument("--f-start", type=float, default=0.01)
    ap.add_argument("--every", type=int, default=2, help="audit every n-th grid f")
    ap.add_argument("--sigma", type=float, nargs="+", default=None)
    ap.add_argument("--v", type=float, default=0.95, help="elastic: reduced volume")
    ap.add_argument("--k", type=float, nargs="+", default=[1.0, 5.0])
    ap.add_argument("--families", nargs="+", default=None,
                    help="elastic: the profiles run (default prolate, and oblate if v > 0.88)")
    ap.add_argument("--audit", nargs="+", default=None, help="elastic: families audited")
    args = ap.parse_args(argv)
    {"rigid": _rigid, "shooting": _shooting, "elastic": _elastic,
     "cross": _cross}[args.what](args)


if __name__ == "__main__":
    main()
