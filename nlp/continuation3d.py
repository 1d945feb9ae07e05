"""Axisymmetric (3D) energy profiles and phase transitions of a particle of revolution:
continuation in f of :func:`nlp.axisym.solve_state3d` (rigid) and
:func:`nlp.elastic3d.solve_elastic3d` (elastic) states, the profile table, and the
adhesion strengths where the phases change (units pi kappa2, gamma_eq = (1/2) d dE_el/df).

Public: :func:`energy_profile3d` (:class:`Profile3D`, ``TABLE_COLUMNS``, its cost
:class:`nlp.cost.ProfileStats`), :func:`transitions3d`, :func:`for_phases`,
:func:`landing_branch`, the branches' continuation rules (:class:`SweepRules`,
``BRANCH_RULES``).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .axisym import (
    GEOMETRY,
    Numerics3D,
    Particle3D,
    State3D,
    check_sigma,
    pole_curvature,
)
from .cost import ProfileStats, Solve
from .elastic3d import ElasticVesicle3D, enveloped_energy, solve_any3d
from .lowest import violations
from .ring_branch3d import ring_branch3d
from .stops import ProfileWarning
from .tables import COLUMNS, TIMING_COLUMNS
from .validation import check_modes

#: Columns of an axisymmetric profile table: those of a planar profile in memory
#: (nlp.tables.COLUMNS, TIMING_COLUMNS, ``stop``: why the branch ended) plus ``geometry``.
TABLE_COLUMNS = [*COLUMNS, *TIMING_COLUMNS, "stop", "geometry"]
#: Smallest internal continuation step in f.
MIN_STEP = 1.0 / 4096
#: Two states at the same f on different sweeps are distinct solutions above this (pi kappa2).
DISTINCT = 1e-6
#: A state is resolved only while the largest of its top quarter of sine amplitudes stays below
#: this fraction of its largest (the a-posteriori spectral indicator, :func:`spectral_tail`):
#: resolved states have 1e-6 - 3e-4 (the sphere to f = 0.98 at sigma-bar = 2); an oblate q = 1/3
#: past f = 0.86 at sigma-bar = 1 has 6e-4 - 1e-3 and gamma_eq off by 0.04 - 0.1 (80 modes).
TAIL_TOL = 5e-4
#: The jump test's tolerance on the narrow-neck branch (pi kappa2): its states are under-resolved
#: (their energies scatter by ~0.005 at 40 modes), so the default 1e-3 would end it at noise.
NARROW_NECK_JUMP = 0.02
#: Rounds of local search at violations of the lowest curve's invariant (nlp.lowest).
AUDIT_ROUNDS = 3
#: A fold's landing state is named ``narrow-neck`` when its outer membrane narrows beyond the
#: contact edge to below this fraction of the edge's radius (it closes over the particle's
#: top); otherwise ``flattened`` (:func:`landing_branch`).
NECK_NARROWING = 0.9


#: gamma_eq may change by GAMMA_JUMP + GAMMA_JUMP_PER_F * df in one step of the continuation
#: (kappa2 / a^2). It sets where a fold is first seen: the sphere's free membrane has three
#: solutions from sigma-bar 9.4424 (f = 0.93144, bench/shooting_sphere.py), but across that
#: fold gamma_eq jumps by only 0.49 (sigma-bar 9.5) to 0.96 (9.8) and dE_el by 4e-5 to 1e-3,
#: so folds are reported from sigma-bar 9.75-9.80. A bound of 0.2 sees them at 9.6 but also
#: reports one at 9.4, below the cusp, where gamma_eq is merely steep (measured, modes 40).
GAMMA_JUMP = 2.0
GAMMA_JUMP_PER_F = 100.0


@dataclass(frozen=True)
class SweepRules:
    """How :func:`_sweep` continues a branch: ``strict``: the sine tail (``TAIL_TOL``) ends it
    besides the neck; ``cover``: the membrane may lie on the particle beyond f
    (:func:`nlp.axisym.solve_state3d`); ``jump``: the tolerance of :func:`_jumped` (pi kappa2)."""

    strict: bool = True
    cover: bool = False
    jump: float = 1e-3


#: A free membrane's branch: ended by the neck or the sine tail, never lying beyond f.
FREE = SweepRules()
#: A branch lying on the particle beyond f (a fold's landing): its neck over the particle's top
#: closes towards the node spacing at every resolution, so the sine tail does not end it, and
#: its energies scatter (``NARROW_NECK_JUMP``).
LYING = SweepRules(strict=False, cover=True, jump=NARROW_NECK_JUMP)


@dataclass(frozen=True)
class BranchRules:
    """The rules a kind of branch is continued with: over the grid (``grid``) and from the
    lowest curve's last state towards f = 1 (``approach``, :func:`_approach_full`)."""

    grid: SweepRules
    approach: SweepRules


#: The rules of each branch of a profile, by name. ``searched`` (the audit's lower states) may
#: lie beyond f but keeps only resolved states on the grid, and approaches f = 1 as lying.
BRANCH_RULES = {
    "axisymmetric": BranchRules(FREE, FREE),
    "axisymmetric-2": BranchRules(FREE, FREE),
    "narrow-neck": BranchRules(LYING, LYING),
    "flattened": BranchRules(LYING, LYING),
    "searched": BranchRules(SweepRules(cover=True), LYING),
    "seeded": BranchRules(FREE, FREE),
    "ring": BranchRules(FREE, FREE),
}


class _Solver3D:
    """Solves the states of one profile (particle, sigma-bar, numerics:
    :func:`nlp.elastic3d.solve_any3d`), keeping the count of what it did (``stats``)."""

    def __init__(self, particle: Particle3D | ElasticVesicle3D, sigma: float,
                 numerics: Numerics3D) -> None:
        self.particle, self.sigma, self.numerics = particle, sigma, numerics
        self.states = self.failed = 0
        self.build_s = 0.0
        self.solves: list[Solve] = []

    def __call__(self, f: float, *, guess: State3D | None = None,
                 x0: np.ndarray | None = None, cover: bool = False) -> State3D:
        st = solve_any3d(self.particle, self.sigma, f, numerics=self.numerics, guess=guess,
                         x0=x0, cover=cover)
        self.states += 1
        self.failed += int(not st.converged)
        self.build_s += st.build_s
        self.solves.extend(st.solves)
        return st

    def stats(self, wall_s: float) -> ProfileStats:
        """What the solves so far cost (``wall_s``: the whole profile's time; no stability
        tests in 3D)."""
        return ProfileStats(self.states, self.failed, tuple(self.solves), self.build_s, wall_s)


def _jumped(a: State3D, b: State3D, tol: float = 1e-3) -> bool:
    """The solve from a fell onto another solution of the free membrane: the energy change
    disagrees with its slope (trapezoid rule on gamma_eq, dE_el' = 2 gamma_eq) by more than
    ``tol`` (pi kappa2) plus 5 %, or gamma_eq changes by more than ``GAMMA_JUMP`` +
    ``GAMMA_JUMP_PER_F`` df (a smooth branch's change vanishes with the step, a jump's does
    not)."""
    expected = (a.gamma_eq + b.gamma_eq) * (b.f - a.f)
    return (abs(b.dE_el - a.dE_el - expected) > tol + 0.05 * abs(expected)
            or abs(b.gamma_eq - a.gamma_eq) > GAMMA_JUMP + GAMMA_JUMP_PER_F * abs(b.f - a.f))


def spectral_tail(st: State3D) -> float:
    """The resolution indicator of a state: the largest of the top quarter of its outer sine
    amplitudes over the largest amplitude (or the angle's linear part, if larger)."""
    sines, beta = st.outer_sines()
    amps = np.abs(sines)
    n = len(amps)
    scale = max(float(amps.max()), abs(beta - st.psi_edge), 1e-12)
    return float(amps[-max(1, n // 4):].max()) / scale


def _unresolved_why(st: State3D, strict: bool) -> str | None:
    """Why ``st`` ends a sweep as unresolved (the neck, or with ``strict`` the sine tail)."""
    if not st.resolved:
        return f"neck unresolved at f = {st.f:.5f} (neck {st.neck:.4f} a)"
    if strict and spectral_tail(st) > TAIL_TOL:
        return (f"unresolved at f = {st.f:.5f} (sine tail {spectral_tail(st):.1e} > "
                f"{TAIL_TOL:g}; neck {st.neck:.4f} a)")
    return None


def _sweep(solve: _Solver3D, grid: np.ndarray, start: State3D, rules: SweepRules = FREE,
           ) -> tuple[dict[float, State3D], str, State3D | None]:
    """Continue ``start`` over ``grid`` (increasing or decreasing f; grid[0] = start.f), secant
    predictor, step halving on failure or jump. Returns the states by grid f, why the sweep
    ended, and at a fold (the smallest step still jumps) the converged state it jumped to.
    The sweep ends at the first unresolved state (:func:`_unresolved_why`; ``rules.strict``
    adds the sine tail); ``rules.cover`` lets the membrane lie on the particle beyond f
    (solve_state3d); ``rules.jump`` is the tolerance of :func:`_jumped`."""
    out = {float(grid[0]): start}
    hist = [start]
    for f_to in grid[1:]:
        f_to = float(f_to)
        f_at = hist[-1].f
        h = f_to - f_at
        while True:
            f_new = f_at + h if abs(f_to - f_at - h) > 1e-12 else f_to
            last = hist[-1]
            x0 = last.x
            if len(hist) >= 2 and hist[-2].f != last.f and last.contact == hist[-2].contact:
                x0 = last.x + (last.x - hist[-2].x) * (f_new - last.f) / (last.f - hist[-2].f)
            st = solve(f_new, x0=x0, cover=rules.cover)
            if st.converged and not _jumped(last, st, rules.jump):
                hist = (hist + [st])[-2:]
                if f_new == f_to:
                    break
                f_at, h = f_new, f_to - f_new
                continue
            h /= 2.0
            if abs(h) < MIN_STEP:
                landing = st if st.converged and st.resolved else None
                why = ("fold" if landing is not None else "neck unresolved" if st.converged
                       else f"no solution ({st.status})")
                return out, f"{why} beyond f = {last.f:.5f}", landing
        why = _unresolved_why(st, rules.strict)
        if why is not None:
            return out, why, None
        out[f_to] = st
    return out, "end of grid", None


def _row(st: State3D, branch: str, full: bool = False) -> dict:
    q = st.particle.aspect_ratio
    row = {name: math.nan for name in (*COLUMNS, *TIMING_COLUMNS)}
    row.update({"v": st.particle.reduced_volume, "k": st.particle.stiffness_ratio,
                "sigma": st.sigma, "f": st.f, "branch": branch, "lowest": False,
                "dE_el": st.dE_el, "gamma_eq": st.gamma_eq,
                "asymmetry": 0.0, "tilt_deg": 90.0 if q > 1.0 else 0.0,
                "psi_left": -st.psi_edge, "psi_right": st.psi_edge, "full_wrap": full,
                "converged": st.converged, "residual": st.residual,
                "iterations": st.iterations, "solve_s": st.solve_s, "geometry": GEOMETRY})
    if "piece" in row:
        row["piece"] = 0
    return row


@dataclass
class Profile3D:
    """An axisymmetric energy profile: ``table`` (``TABLE_COLUMNS``), the solved ``states``
    per branch (by f), ``stops`` (why each branch ended), ``unresolved`` (violations of the
    lowest curve's invariant, :mod:`nlp.lowest`, that the local search could not remove; also
    in the ``stop`` of every branch that is lowest somewhere; empty for a sound profile) and
    ``stats`` (its cost, :class:`nlp.cost.ProfileStats`, as a planar profile's: every state
    solved while building it, each Ipopt solve, NLP build and wall seconds; None for a profile
    not made by :func:`energy_profile3d`)."""

    table: pd.DataFrame
    states: dict[str, dict[float, State3D]]
    stops: dict[str, str]
    unresolved: tuple[str, ...] = ()
    stats: ProfileStats | None = None


def energy_profile3d(particle: Particle3D, sigma: float, *, f_start: float = 0.01,
                     f_step: float = 0.01, modes: int = 40,
                     numerics: Numerics3D | None = None, both_ways: bool = True,
                     seed: State3D | None = None) -> Profile3D:
    """Energy profile dE_el(f) (units pi kappa2) of a rigid particle of revolution at tension
    sigma-bar, from f_start to full wrapping.

    A rigid particle concave at its lower pole (a biconcave shape) first touches along a ring:
    branch ``ring`` (:func:`_ring_then_cap`), then the cap state from where the ring closes.
    With ``seed`` (a converged state of this particle at a grid f) the profile is instead branch
    ``seeded``, continued both ways from it (:func:`_seeded`; a particle concave at its pole is
    then allowed: the seed shows that its states exist there), then audited and approached to
    f = 1 as below.

    Branch ``axisymmetric``: forward from f_start (cold start) on the grid f_start + j f_step,
    until a state is no longer resolved (the neck, ``State3D.resolved``, or the sine tail,
    ``TAIL_TOL``) or the branch folds. At a fold (large tension: the free membrane has a
    second solution at the same f, whose membrane closes over the particle's top with a narrow
    neck) the state it snaps to starts branch ``narrow-neck`` (``flattened`` if it has no neck:
    :func:`landing_branch`), continued both ways with the
    membrane free to lie on the particle beyond f (``cover``, :func:`solve_state3d`). Without
    a fold (``both_ways``) a backward sweep from the last state checks for a second solution;
    distinct states (``DISTINCT``) are branch ``axisymmetric-2``. Then the lowest curve is
    checked (:func:`nlp.lowest.violations`, dE_el' = 2 gamma_eq) and each violation searched
    locally (:func:`_audit`; lower states found are branch ``searched``); what stays is in
    ``Profile3D.unresolved``, the stops and a warning. ``lowest`` marks the lowest state at
    each f. The last row (``full_wrap``, on the lowest branch at its last f) is the enveloped
    state at f = 1: dE_el is the whole particle's cap energy (:func:`cap_energy`; the closed
    neck adds nothing), exact, residual 0; its gamma_eq is that of the last resolved state.

    ``Profile3D.stats`` counts every state solved on the way (sweeps, narrow-neck, backward
    sweep, local search, approach to full wrapping) and its Ipopt solves.

    Table: ``TABLE_COLUMNS``, i.e. those of a planar profile table (nlp.tables.COLUMNS, the
    timing ``solve_s``, ``stop``) plus ``geometry`` (``"axisymmetric"``); v is the particle's
    reduced volume (1 for the sphere), k = inf, asymmetry 0, tilt_deg 90 for a prolate
    particle (long axis along the membrane normal) and 0 otherwise, psi_left = -psi_right the
    membrane angle at the contact edge of the meridian
    section. Energies in pi kappa2 (use :func:`for_phases` before :mod:`nlp.phases`).
    """
    t0 = time.perf_counter()
    sigma = check_sigma(sigma)
    if not 0.0 < f_step <= 0.2:
        raise ValueError(f"f_step must be in (0, 0.2], got {f_step!r}")
    if not 0.0 < f_start < 0.5:
        raise ValueError(f"f_start must be in (0, 0.5), got {f_start!r}")
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    ring = seed is None and particle.general and pole_curvature(particle) < 0.0
    if ring and isinstance(particle, ElasticVesicle3D):
        raise ValueError("particle: an elastic vesicle concave at its lower pole first touches "
                         "the membrane along a ring, which is modelled for rigid particles "
                         "only (family: lowest seeds its wrapped states instead)")
    grid = f_start + f_step * np.arange(int(math.floor((1.0 - 1e-9 - f_start) / f_step)) + 1)
    solve = _Solver3D(particle, sigma, numerics)
    branches, stops = (_ring_then_cap(solve, grid) if ring
                       else _branches(solve, grid, both_ways) if seed is None
                       else _seeded(solve, grid, seed))
    unresolved = _audit(solve, grid, branches, stops)
    _approach_full(solve, branches)
    if unresolved:
        warnings.warn(f"v={particle.reduced_volume:.6g}, sigma={sigma}: lowest curve "
                      f"unresolved: {'; '.join(unresolved)}", ProfileWarning, stacklevel=2)
    return Profile3D(_assemble(particle, sigma, branches, stops, unresolved), branches, stops,
                     unresolved, solve.stats(time.perf_counter() - t0))


def _branches(solve: _Solver3D, grid: np.ndarray, both_ways: bool,
              ) -> tuple[dict[str, dict[float, State3D]], dict[str, str]]:
    """The continued branches (forward, narrow-neck or backward) and why each ended."""
    first = solve(float(grid[0]))
    if not first.converged:
        raise RuntimeError(f"no converged axisymmetric state at f = {grid[0]:.4f}")
    fwd, why, landing = _sweep(solve, grid, first, BRANCH_RULES["axisymmetric"].grid)
    branches, stops = {"axisymmetric": fwd}, {"axisymmetric": why}
    if landing is not None:
        name = landing_branch(landing)
        branches[name], stops[name] = _narrow_neck(solve, grid, landing,
                                                   BRANCH_RULES[name].grid)
    elif both_ways and len(fwd) > 1:
        back = np.array(sorted(fwd, reverse=True))
        bwd, why_b, _ = _sweep(solve, back, fwd[max(fwd)], BRANCH_RULES["axisymmetric-2"].grid)
        other = {f: st for f, st in bwd.items() if abs(st.dE_el - fwd[f].dE_el) > DISTINCT}
        if other:
            branches["axisymmetric-2"] = other
            stops["axisymmetric-2"] = why_b
    return branches, stops


def _seeded(solve: _Solver3D, grid: np.ndarray, seed: State3D,
            ) -> tuple[dict[str, dict[float, State3D]], dict[str, str]]:
    """Branch ``seeded``: both ways over the grid from a converged state ``seed`` of this
    particle (at a grid f; e.g. continued in v from another particle,
    :func:`nlp.families3d.seed_by_volume`), re-solved first."""
    st = solve(seed.f, guess=seed)
    if not (st.converged and _unresolved_why(st, True) is None):
        raise RuntimeError(f"seed at f = {seed.f:.4f} does not re-solve ({st.status})")
    states, stop = _both_ways(solve, grid, st, BRANCH_RULES["seeded"].grid)
    return {"seeded": states}, {"seeded": stop}


def _both_ways(solve: _Solver3D, grid: np.ndarray, start: State3D, rules: SweepRules,
               ) -> tuple[dict[float, State3D], str]:
    """:func:`_sweep` from ``start`` up and down the grid: the states by f (``start``'s own f
    included) and the stop ``up: ...; down: ...``."""
    up = np.r_[start.f, grid[grid > start.f]]
    down = np.r_[start.f, grid[grid < start.f][::-1]]
    s_up, why_up, _ = _sweep(solve, up, start, rules)
    s_down, why_down, _ = _sweep(solve, down, start, rules)
    return {**s_down, **s_up}, f"up: {why_up}; down: {why_down}"


def _ring_then_cap(solve: _Solver3D, grid: np.ndarray,
                   ) -> tuple[dict[str, dict[float, State3D]], dict[str, str]]:
    """A rigid particle concave at its lower pole: branch ``ring`` (the ring contact from the
    first touch at the meridian's lowest point until the ring closes at the pole,
    :func:`nlp.ring_branch3d.ring_branch3d`), then branch ``axisymmetric``, the cap state
    continued both ways over the grid from the closure (below it the cap state enters the
    particle and is refused)."""
    ring = ring_branch3d(solve.particle, solve.sigma, numerics=solve.numerics)
    if ring.cap_state is None:
        raise RuntimeError(f"ring contact does not close at the pole: {ring.stop.text()}")
    above = grid[grid > ring.f_close]
    st = solve(float(above[0]), guess=ring.cap_state)
    if not (st.converged and _unresolved_why(st, True) is None):
        raise RuntimeError(f"no cap state at f = {above[0]:.4f} after the ring closed")
    cap, stop = _both_ways(solve, grid, st, BRANCH_RULES["axisymmetric"].grid)
    return ({"ring": {s.f: s for s in ring.states}, "axisymmetric": cap},
            {"ring": ring.stop.text(), "axisymmetric": stop})


def landing_branch(landing: State3D) -> str:
    """The name of the branch a fold lands on, from the landing state's geometry:
    ``narrow-neck`` if its outer membrane narrows beyond the contact edge to less than
    ``NECK_NARROWING`` of the edge's radius (``State3D.neck`` against ``edge[0]``, a), else
    ``flattened`` (the membrane leaves the edge without a neck: e.g. a soft vesicle that
    flattened its contact)."""
    return "narrow-neck" if landing.neck < NECK_NARROWING * landing.edge[0] else "flattened"


def _narrow_neck(solve: _Solver3D, grid: np.ndarray, landing: State3D, rules: SweepRules,
                 ) -> tuple[dict[float, State3D], str]:
    """The branch a fold snaps to, both ways from ``landing``, with its ``rules`` (``LYING``:
    the membrane free to lie on the particle beyond f, ``cover``: the lying stretch costs
    exactly the cap energy, so its neck is solved where the nodes are dense, and dE_el is
    flat, gamma_eq 0, while it lies beyond f; not ended by the sine tail: its neck over the
    particle's top closes towards the node spacing at every resolution, which the stop
    reports, ``TAIL_TOL``)."""
    st = solve(landing.f, guess=landing, cover=rules.cover)
    start = st if st.converged and st.dE_el <= landing.dE_el + DISTINCT else landing
    both, stop = _both_ways(solve, grid, start, rules)
    on_grid = set(map(float, grid))
    states = {f: s for f, s in both.items() if f in on_grid}
    tail = max((spectral_tail(s) for s in states.values()), default=0.0)
    if tail > TAIL_TOL:
        stop += (f"; under-resolved: sine tail up to {tail:.1e} > {TAIL_TOL:g} (the neck over "
                 f"the top closes towards the node spacing)")
    return states, stop


#: Extra states between the lowest curve's last f and full wrapping: f = 1 - (1 - f_last)
#: / 2^j, j = 1 ... APPROACH_STEPS, while resolved (the closing neck's steep last segment).
APPROACH_STEPS = 6


def _approach_full(solve: _Solver3D, branches: dict[str, dict[float, State3D]]) -> None:
    """Continue the lowest state at the largest f towards f = 1 (the enveloped row the table
    joins to it is no state the NLP solves): ``APPROACH_STEPS`` halvings of the gap, added to
    its branch while resolved (:func:`_sweep`, with that branch's ``approach`` rules,
    ``BRANCH_RULES``)."""
    f_last = max(f for states in branches.values() for f in states)
    at_end = [(name, states[f_last]) for name, states in branches.items() if f_last in states]
    name, last = min(at_end, key=lambda item: item[1].dE_el)
    fs = np.r_[f_last, 1.0 - (1.0 - f_last) / 2.0 ** np.arange(1, APPROACH_STEPS + 1)]
    ahead, _, _ = _sweep(solve, fs, last, BRANCH_RULES[name].approach)
    branches[name].update({f: st for f, st in ahead.items() if f > f_last})


def _rows(branches: dict[str, dict[float, State3D]], stops: dict[str, str]) -> pd.DataFrame:
    """The table rows of every state (no full-wrapping row yet), ``lowest`` unset."""
    rows = [{**_row(st, name), "stop": stops.get(name, "")} for name, states in branches.items()
            for st in states.values()]
    return pd.DataFrame(rows, columns=TABLE_COLUMNS)


def _audit(solve: _Solver3D, grid: np.ndarray, branches: dict[str, dict[float, State3D]],
           stops: dict[str, str]) -> tuple[str, ...]:
    """Check the lowest curve (:func:`nlp.lowest.violations`, and whether it ends at a fold
    before the grid does: a state cannot end at a fold while it is the lowest); at each
    violation search both grid points locally (:func:`_search_at`), lower states joining
    branch ``searched``; up to ``AUDIT_ROUNDS`` rounds. Returns what stays (described)."""
    found = _problems(grid, branches, stops)
    for _ in range(AUDIT_ROUNDS):
        if not found:
            break
        new = [_search_at(solve, grid, branches, stops, f)
               for _, f_lo, f_hi in found for f in (f_lo, f_hi)]
        if not any(new):
            break
        found = _problems(grid, branches, stops)
    return tuple(text for text, _, _ in found)


def _problems(grid: np.ndarray, branches: dict[str, dict[float, State3D]],
              stops: dict[str, str]) -> list[tuple[str, float, float]]:
    """The violations of the lowest curve as (description, f_lo, f_hi), plus its end at a
    fold below the grid's end (f_hi: the next grid point)."""
    table = _rows(branches, {})
    out = [(v.describe(), v.f_lo, v.f_hi) for v in violations(table)]
    low = table.sort_values(["f", "dE_el"]).drop_duplicates("f")
    if not len(low):
        return out
    end = low.iloc[-1]
    upward = stops.get(str(end["branch"]), "").split(";")[0].removeprefix("up: ")
    above = grid[grid > float(end["f"]) + 1e-9]
    if upward.startswith("fold") and len(above):
        out.append((f"lowest curve ends at a fold at f = {float(end['f']):.4f}",
                    float(end["f"]), float(above[0])))
    return out


def _search_at(solve: _Solver3D, grid: np.ndarray, branches: dict[str, dict[float, State3D]],
               stops: dict[str, str], f: float) -> bool:
    """Cold solves and warm starts from the states of every branch at f and its neighbouring
    grid points, each with and without ``cover``; the lowest converged, resolved state (neck
    and sine tail) below every known one at f (by ``DISTINCT``) joins branch ``searched`` and
    is continued upwards (``BRANCH_RULES["searched"]``; why that ended is the stop of
    ``searched``). True if one did."""
    k = int(np.argmin(np.abs(grid - f)))
    f = float(grid[k])
    near = {float(grid[j]) for j in (k - 1, k, k + 1) if 0 <= j < len(grid)}
    known = [st for states in branches.values() for g, st in states.items() if g in near]
    best = min((st.dE_el for states in branches.values() for g, st in states.items()
                if g == f), default=math.inf)
    covers = (False,) if isinstance(solve.particle, ElasticVesicle3D) else (False, True)
    tries = [solve(f, guess=g, cover=c) for g in [None, *known] for c in covers]
    good = [st for st in tries if st.converged and _unresolved_why(st, True) is None
            and st.dE_el < best - DISTINCT]
    if not good:
        return False
    start = min(good, key=lambda st: st.dE_el)
    ahead, why, _ = _sweep(solve, np.r_[f, grid[grid > f]], start,
                           BRANCH_RULES["searched"].grid)
    mine = branches.setdefault("searched", {})
    for g, st in ahead.items():
        if st.dE_el < min((s.dE_el for b in branches.values() for h, s in b.items() if h == g),
                          default=math.inf) - DISTINCT or g == f:
            mine[g] = st
    if max(mine) == max(ahead):
        stops["searched"] = why
    return True


def _assemble(particle: Particle3D, sigma: float, branches: dict[str, dict[float, State3D]],
              stops: dict[str, str], unresolved: tuple[str, ...]) -> pd.DataFrame:
    """The profile table: every state, ``lowest`` flags, the unresolved violations appended
    to the stop of each branch that is lowest somewhere, and the full-wrapping row."""
    if "searched" in branches:
        stops = {**stops, "searched": "local search at a violation of the lowest curve: "
                 + stops.get("searched", "")}
    table = _rows(branches, stops)
    best = table.groupby("f")["dE_el"].transform("min")
    table["lowest"] = table["dE_el"] <= best + 1e-12
    if unresolved:
        note = "; unresolved: " + "; ".join(unresolved)
        low = table["branch"].isin(set(table.loc[table["lowest"], "branch"]))
        table.loc[low, "stop"] = table.loc[low, "stop"] + note
    top = table[table["lowest"]].sort_values("f").iloc[-1]
    last = branches[top["branch"]][float(top["f"])]
    full = {**_row(last, str(top["branch"]), full=True), "stop": str(top["stop"])}
    e_full = enveloped_energy(particle, sigma)
    # no state is solved at f = 1: its gamma_eq is the slope of the straight join from the
    # last resolved state (dE_el' = 2 gamma_eq), not that state's own slope
    full.update(f=1.0, dE_el=e_full, gamma_eq=(e_full - last.dE_el) / (2.0 * (1.0 - last.f)),
                psi_left=-math.pi, psi_right=math.pi, residual=0.0, iterations=0, solve_s=0.0,
                lowest=True)
    table = pd.concat([table, pd.DataFrame([full], columns=table.columns)], ignore_index=True)
    return table.sort_values(["f", "branch"], kind="stable").reset_index(drop=True)


# ----------------------------------------------------------------------------- transitions

def _golden(fun, lo: float, hi: float, tol: float = 1e-4) -> tuple[float, float]:
    """Maximum of a unimodal ``fun`` on [lo, hi] by golden-section search: (x, fun(x))."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = fun(c), fun(d)
    while b - a > tol:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = fun(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = fun(d)
    x = 0.5 * (a + b)
    return x, fun(x)


def transitions3d(particle: Particle3D, sigma: float, *, modes: int = 40,
                  numerics: Numerics3D | None = None,
                  window: tuple[float, float, float] = (0.3, 0.75, 0.99)) -> dict[str, float]:
    """The adhesion strengths gamma-bar where the wrapping phases of a single-branch profile
    change, from solves at chosen f (no profile table needed):

    * ``fw_only``: max of gamma_eq over the partial branch (f in window[0:2], golden section):
      above it dE decreases all the way, full wrapping is the only state;
    * ``fw_metastable``: min of gamma_eq over the upper part (f in window[1:3]): below it the
      (nearly) enveloped state has no barrier left against unwrapping;
    * ``fw_stable``: full wrapping (f = 1, :func:`cap_energy`) as low as the partial minimum f*:
      the root of dE_el(f*) + 2 gamma_eq(f*) (1 - f*) = dE_el(1) with gamma-bar = gamma_eq(f*)
      (secant iteration on f* below the maximum of gamma_eq);
    and the f where each is attained (``f_fw_only``, ``f_fw_metastable``, ``f_fw_stable``).
    """
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    cache: dict[float, State3D] = {}

    def state(f: float) -> State3D:
        if f not in cache:
            near = min(cache, key=lambda g: abs(g - f)) if cache else None
            st = solve_any3d(particle, sigma, f, numerics=numerics,
                             guess=cache[near] if near is not None else None)
            if not st.converged:
                raise RuntimeError(f"no converged state at f = {f:.6f} ({st.status})")
            cache[f] = st
        return cache[f]

    f_max, g_max = _golden(lambda f: state(f).gamma_eq, window[0], window[1])
    f_min, g_min = _golden(lambda f: -state(f).gamma_eq, window[1], window[2])
    e_full = enveloped_energy(particle, sigma)

    def excess(f: float) -> float:
        st = state(f)
        return st.dE_el + 2.0 * st.gamma_eq * (1.0 - f) - e_full

    a, b = 0.02, f_max
    fa, fb = excess(a), excess(b)
    if fa * fb > 0:
        raise RuntimeError("full wrapping never as low as the partial state below the maximum "
                           "of gamma_eq")
    for _ in range(60):                      # regula falsi (Illinois) on the bracket
        c = b - fb * (b - a) / (fb - fa)
        fc = excess(c)
        if abs(fc) < 1e-10 or abs(b - a) < 1e-10:
            break
        if fc * fb < 0:
            a, fa = b, fb
        else:
            fa *= 0.5
        b, fb = c, fc
    f_star = c
    return {"fw_only": g_max, "f_fw_only": f_max, "fw_metastable": -g_min,
            "f_fw_metastable": f_min, "fw_stable": state(f_star).gamma_eq,
            "f_fw_stable": f_star}


#: The branch name :func:`for_phases` gives the enveloped (f = 1) rows.
ENVELOPED = "enveloped"


def for_phases(table: pd.DataFrame) -> pd.DataFrame:
    """A copy of an axisymmetric profile table in the energy convention of :mod:`nlp.phases`
    (which reads g = dE_el / pi with g' = gamma_eq): dE_el (units pi kappa2, dE_el' =
    2 gamma_eq) times pi / 2, and the full_wrap rows on a branch of their own
    (:data:`ENVELOPED`). gamma_eq and everything else unchanged."""
    out = table.copy()
    out["dE_el"] = out["dE_el"] * (math.pi / 2.0)
    # the enveloped state (f = 1, no solved state: its gamma_eq is the straight join's slope)
    # is not on a branch the rows resolve: nlp.phases joins it to them by a straight line
    out.loc[out["full_wrap"].astype(bool), "branch"] = ENVELOPED
    return out
