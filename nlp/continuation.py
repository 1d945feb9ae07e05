"""Continuation in the wrapping degree f: energy profiles with their branches.

Every branch is followed on the common output grid f_k = f_start + k f_step (so branches can be
compared row by row); between grid points the step adapts: a quadratic predictor from the last
three states, and halving of the step (down to ``MIN_STEP``) when a solve fails or the state
jumps (:func:`_jumped`, which includes dE_el/df = pi gamma_eq failing between the two states).
A branch ends at full wrapping, located by bisection on "the left and right outer membranes
touch" to ``F_TOL`` (docs/model.md §6), or where it ceases to exist: it merges into another branch,
it ends at a fold (the smallest step still jumps), or the solver fails at the smallest step. A
jump down to a lower state at a fold is a snap-through: the branch goes on from the lower state
(``Branch.snaps``, reported in the stops), unless that state belongs to another branch.

Branches (docs/model.md §8): the two mirror-symmetric states of a rod, with its flat side (contact
centred at s = pi/2 of the free contour) or its tip (s = 0) on the membrane, and the asymmetric
state: for a concave particle from first contact at one of the two lobes of its flat side
(where it touches a flat membrane), and seeded from the flat-side state plus a small
antisymmetric perturbation (its mirror image has the same energy, so one sign suffices) where
that state is a saddle of the full problem (:func:`nlp.stability.symmetric_state_unstable`), until
a seed falls into another symmetric state (the branch has merged into it), then continued
forward and backward in f: backward continuation recovers a subcritical branch below the
point where the symmetric state loses stability. Round particles (v = 1, no area
constraint) have one symmetric branch; the asymmetric search is still made for a deformable
particle without area constraint (the paper finds none).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from . import geometry
from .cost import ProfileStats, Solve
from .free_shape import lobe_point
from .lowest import Violation, violations
from .onset import onset_gamma
from .particle import Particle
from .stability import symmetric_state_unstable
from .state import (
    Numerics,
    State,
    Variant,
    asymmetric_perturbation,
    mirrored_assignment,
    problem,
    shape_of,
    solve_state,
)
from .stops import PieceStop, ProfileWarning, Stop, describe_stops, no_piece, stop_text

# re-exported: the column lists live in tables.py
from .tables import COLUMNS, SHAPE_COLUMNS, TIMING_COLUMNS
from .validation import check_f_start, check_f_step, check_tension

#: Full wrapping is located to this accuracy in f.
F_TOL = 1e-5
#: Smallest internal continuation step.
MIN_STEP = 1.0 / 1024
#: A state is asymmetric when |psi_L + psi_R| / pi exceeds this; below it, a state of the
#: full problem is asymmetric only if the symmetric NLP cannot reach its energy
#: (:meth:`_Search.asymmetric`).
ASYM_TOL = 1e-3
#: A state of the full problem with asymmetry below this is mirror-symmetric (the solver's
#: accuracy: symmetric states solved by the full NLP come out with ~1e-12).
MIRROR_TOL = 1e-6
#: Size of the antisymmetric seed perturbation (rad).
SEED = 0.05
#: Degree of the polynomial predictor along a branch (1 = secant).
PREDICTOR_ORDER = 2
#: A jump of the energy below the continued branch by more than this is a snap-through.
SNAP_DROP = 0.01
#: Two converged states of the same symmetry at one f are the same state if their energies
#: differ by less than this (kappa2/a; Ipopt's tolerance gives ~1e-9).
SAME_STATE = 1e-6
SAME_STATE_LOOSE = 1e-4
#: Cold seeds of every symmetric family are tried at the grid points nearest to these f: every
#: 0.02 (a symmetric state of concave v = 0.6 exists only over f = 0.17-0.19 at sigma-bar = 0.5,
#: 6.4e-4 below the piece the continuation follows; seeds every 0.1 missed it). A seed that
#: lands on a known piece costs one cold solve; the whole search ~10 % of a profile.
SEED_F = tuple(round(0.02 * j, 2) for j in range(1, 50))
#: Cold seeds of the full (asymmetric) problem: at these f, contact centred off the flat side's
#: middle towards either lobe, where concave particles have several asymmetric states close
#: together (measured: v = 0.6, 0.7 at f <= 0.16; an independent multi-start found them). Not
#: at smaller f: there a cold start with non-penetration rows takes seconds and fails; but at
#: the first grid point of a concave particle, after the seed at its lobe
#: (:func:`_asymmetric_branch`: soft v = 0.8, k = 0.1, sigma-bar = 0.5 has a nearly symmetric
#: state at f = 0.01, asymmetry 3e-4, 3e-6 below the symmetric one at 20 modes, 6.5e-6 at 80,
#: that no other seed reaches; there these solves took 0.02-0.3 s and converged for the
#: seven cases of tests/test_multistart.py at 40 and 80 modes).
ASYM_SEED_F = (0.06, 0.1, 0.15)
ASYM_SEED_CENTERS = (math.pi / 3.0, -math.pi / 3.0)
#: A piece starts from the unwrapped state if its first state's dE_el lies between pi f times
#: the onset and its own slope, to this (kappa2/a) plus 5 %: a concave flat side spans its dip
#: with dE_el -> 1e-4 as f -> 0 (v = 0.8), which must not pass.
ONSET_TOL = 2e-6
#: Rounds of local search at violations of the lowest curve's invariant.
AUDIT_ROUNDS = 2
#: Neighbouring states (the lowest ones) tried as guesses at each point of a violation.
AUDIT_SEEDS = 4


@dataclass(frozen=True)
class SearchOptions:
    """The ways a profile looks for pieces besides the forward continuation from f_start
    (docs/numerics.md, "Finding the lowest state"); all on by default. ``seed_f``: cold seeds
    of every symmetric family at the grid points nearest to these f (empty: none; the cold
    seeds of the full problem at ``ASYM_SEED_F`` stay); ``snap_seeds``: the lower states that
    folds snap through to start pieces; ``audit``: the lowest curve is checked
    (:func:`nlp.lowest.violations`) and what stays reported; ``local_search``: the search at
    each violation. Switched off, they price the search (bench/search_cost.py) or isolate one
    part of it."""

    seed_f: tuple[float, ...] = SEED_F
    snap_seeds: bool = True
    audit: bool = True
    local_search: bool = True

    def __post_init__(self) -> None:
        seeds = tuple(float(f) for f in self.seed_f)
        if not all(0.0 < f < 1.0 for f in seeds):
            raise ValueError(f"SearchOptions.seed_f must lie in (0, 1), got {self.seed_f!r}")
        object.__setattr__(self, "seed_f", seeds)


def branch_labels(particle: Particle) -> dict[str, str]:
    """Output names of the internal branches ``flat``, ``tip``, ``asym``."""
    if particle.rigid:
        return {"flat": "parallel", "tip": "perpendicular", "asym": "tilted"}
    return {"flat": "symmetric", "tip": "symmetric-tip", "asym": "asymmetric"}


@dataclass
class Branch:
    """One piece of a branch: a continuous curve of states of one family (``flat``, ``tip``,
    ``asym``) on the grid (by grid index), and how it ended. A family may have several pieces
    (a fold ends one, a state found elsewhere starts another); they are never joined."""

    name: str
    states: dict[int, State] = field(default_factory=dict)
    full: State | None = None          # the state at full wrapping (f within F_TOL below it)
    stop: Stop | None = None
    snap: State | None = None          # the lower state a fold snapped through to
    onset: float | None = None         # gamma_eq as f -> 0+ if the piece starts unwrapped

    def f_range(self) -> tuple[float, float]:
        """Smallest and largest f of the piece (full wrapping included)."""
        fs = [s.f for s in self.states.values()] + ([self.full.f] if self.full else []) + \
            ([0.0] if self.onset is not None else [])
        return (min(fs), max(fs)) if fs else (math.nan, math.nan)


@dataclass(frozen=True)
class Profile:
    """An energy profile: ``table`` (one row per f and piece of a branch, columns ``COLUMNS``
    plus ``stop``, why the piece ended, as text: :func:`nlp.stops.describe_stops`), ``shapes``
    (long format, ``SHAPE_COLUMNS``), ``f_full`` per branch (of its lowest piece that wraps
    fully), ``stops`` (per branch, how each of its pieces ended: :class:`nlp.stops.PieceStop`),
    ``symmetry_window`` (first and last f where the lowest branch is asymmetric, or None),
    ``unresolved`` (violations of the lowest curve's invariant that the local search could not
    remove, :mod:`nlp.lowest`; empty for a sound profile), ``stats`` (its cost,
    :class:`ProfileStats`; None for a profile not made by :func:`energy_profile`)."""

    table: pd.DataFrame
    shapes: pd.DataFrame
    f_full: dict[str, float]
    stops: dict[str, tuple[PieceStop, ...]]
    symmetry_window: tuple[float, float] | None
    unresolved: tuple[str, ...] = ()
    stats: ProfileStats | None = None
    #: the solved states behind the table's rows: (branch, piece) -> {f: State} (the f = 0
    #: rows of pieces that start unwrapped have none)
    states: dict[tuple[str, int], dict[float, State]] = field(default_factory=dict, repr=False)

    def stop_lines(self) -> dict[str, str]:
        """``stops`` written out: one line per branch (:func:`nlp.stops.describe_stops`)."""
        return {name: describe_stops(ends) for name, ends in self.stops.items()}


def _touching(state: State) -> bool:
    return geometry.membranes_touch(geometry.Geometry(
        state.particle_xy, state.membrane_xy, state.psi_left, state.psi_right,
        state.membrane_parts))


@dataclass(frozen=True)
class JumpLimits:
    """How much one continuation step may change a state before :func:`_jumped` calls it a
    different state (a fold): gamma_eq by ``slope_abs + slope_per_f * df + slope_rel *
    max|gamma_eq|`` (kappa2/a^2), the asymmetry by ``asymmetry``, and dE_el may differ from
    the trapezoid rule on gamma_eq by ``energy_abs + energy_rel * |expected|`` (kappa2/a; the
    rule's error on a smooth branch is a few per cent of the change at the steps used)."""

    slope_abs: float = 5.0
    slope_per_f: float = 200.0
    slope_rel: float = 0.2
    asymmetry: float = 0.2
    energy_abs: float = 0.01
    energy_rel: float = 0.1


JUMP = JumpLimits()


def _jumped(a: State, b: State, limits: JumpLimits = JUMP) -> bool:
    """A discontinuous change from state a to state b: the energy slope or the shape moves too
    much, or the energy change disagrees with its slope (:class:`JumpLimits`)."""
    df = abs(b.f - a.f)
    expected = math.pi * 0.5 * (a.gamma_eq + b.gamma_eq) * (b.f - a.f)
    slope = limits.slope_abs + limits.slope_per_f * df \
        + limits.slope_rel * max(abs(a.gamma_eq), abs(b.gamma_eq))
    return (abs(b.gamma_eq - a.gamma_eq) > slope
            or abs(b.asymmetry - a.asymmetry) > limits.asymmetry
            or abs(b.dE_el - a.dE_el - expected) > limits.energy_abs
            + limits.energy_rel * abs(expected))


def _predict(history: tuple[State, ...], f_new: float) -> State:
    """Polynomial predictor: extrapolate the variables of the last (up to) ``PREDICTOR_ORDER``
    + 1 states of the same kind (symmetric or not) to f_new (Lagrange form)."""
    prev = history[-1]
    pts = [prev]
    for st in reversed(history[:-1]):
        if st.symmetric != prev.symmetric or any(abs(st.f - q.f) < 1e-12 for q in pts):
            break
        pts.append(st)
        if len(pts) > PREDICTOR_ORDER:
            break
    if len(pts) == 1:
        return prev
    x = np.zeros_like(prev.x_full)
    for i, a in enumerate(pts):
        weight = math.prod((f_new - b.f) / (a.f - b.f) for j, b in enumerate(pts) if j != i)
        x += weight * a.x_full
    return _copy_with(prev, x)


def _copy_with(state: State, x_full: np.ndarray) -> State:
    return replace(state, x_full=x_full)


class _Solver:
    """Solves states of one (particle, sigma, numerics), keeping the count of what it did."""

    def __init__(self, particle: Particle, sigma: float, numerics: Numerics) -> None:
        self.particle, self.sigma, self.numerics = particle, sigma, numerics
        self.states = self.failed = self.tests = 0
        self.build_s = self.test_s = 0.0
        self.solves: list[Solve] = []

    def __call__(self, f: float, guess: State | None = None, *, symmetric: bool,
                 center: float = math.pi / 2.0) -> State:
        st = solve_state(self.particle, self.sigma, f, guess=guess, symmetric=symmetric,
                         contact_center=center, numerics=self.numerics)
        self.states += 1
        self.failed += int(not st.converged)
        self.build_s += st.build_s
        self.solves.extend(st.solves)
        return st

    def unstable(self, st: State) -> bool | None:
        """:func:`nlp.stability.symmetric_state_unstable`, counted and timed."""
        t0 = time.perf_counter()
        out = symmetric_state_unstable(st)
        self.tests += 1
        self.test_s += time.perf_counter() - t0
        return out

    def stats(self, wall_s: float) -> ProfileStats:
        """What the solves so far cost (``wall_s``: the whole profile's time)."""
        return ProfileStats(self.states, self.failed, tuple(self.solves), self.build_s, wall_s,
                            self.tests, self.test_s)


def _step(solve: _Solver, history: tuple[State, ...], f_to: float, symmetric: bool,
          accept: Callable[[State], bool]) -> tuple[State | None, tuple[State, ...], str]:
    """Advance from ``history[-1]`` to ``f_to`` with adaptive sub-steps.

    Returns (state, the recent accepted states, why it stopped short). On success the state is
    the one at f_to (and ``why`` is ``""``); else it is None and ``why`` is ``"merged"`` when a
    converged state fails ``accept`` (the branch has merged into another one), or
    ``"failed"`` when the solver did not converge at the smallest step; or ``why`` is
    ``"jumped"`` and the state is the converged but different state (:func:`_jumped`) that
    even the smallest step leads to: the branch ends there (a fold)."""
    f0 = history[-1].f
    h = f_to - f0
    last_jump = None        # a converged, different state that a larger sub-step led to
    while abs(f_to - history[-1].f) > 1e-12:
        cur = history[-1]
        target = cur.f + h if abs(h) < abs(f_to - cur.f) else f_to
        st = solve(target, _predict(history, target), symmetric=symmetric,
                   center=cur.contact_center)
        if st.converged and not accept(st):
            return None, history, "merged"
        jumped = st.converged and _jumped(cur, st)
        if st.converged and not jumped:
            history = (*history[-PREDICTOR_ORDER:], st)
            h = math.copysign(min(abs(h) * 2.0, abs(f_to - f0)), h)
            continue
        h /= 2.0
        if jumped:
            last_jump = st
        if abs(h) < MIN_STEP:
            return (last_jump, history, "jumped") if last_jump is not None else \
                (None, history, "failed")
    return history[-1], history, ""


def _bisect_full(solve: _Solver, lo: State, hi_f: float, symmetric: bool) -> State:
    """The last state before full wrapping: bisect on membranes touching between lo.f and hi_f."""
    while hi_f - lo.f > F_TOL:
        mid = 0.5 * (lo.f + hi_f)
        st = solve(mid, lo, symmetric=symmetric, center=lo.contact_center)
        if st.converged and not _touching(st):
            lo = st
        else:
            hi_f = mid
    return lo


def _follow(solve: _Solver, branch: Branch, grid: np.ndarray, k0: int, start: State,
            direction: int, symmetric: bool,
            accept: Callable[[State], bool] = lambda s: True,
            others: Callable[[], list[Branch]] = list) -> None:
    """Continue ``branch`` from grid index k0 (state ``start``, at or just past grid[k0])
    forward (+1) or backward (-1), until full wrapping, the end of the grid, a grid point
    already on the branch, or its end: it merges into another piece (``others()``), or ends at
    a fold. Forward, at a fold where the state snaps through to a lower one the piece ends and
    keeps that state in ``branch.snap`` (it seeds a piece of its own)."""
    history: tuple[State, ...] = (start,)
    k = k0 + direction
    while 0 <= k < len(grid) and k not in branch.states:
        prev = history[-1]
        st, history, why = _step(solve, history, float(grid[k]), symmetric, accept)
        stop = _step_end(solve, branch, prev, st, history[-1], why, float(grid[k]),
                         direction, symmetric)
        if stop is None and _on_other_branch(st, [b for b in others() if b is not branch], k):
            stop = Stop("merged", st.f, direction)
        if stop is not None:
            branch.stop = stop
            return
        branch.states[k] = st
        k += direction
    if not 0 <= k < len(grid) and direction > 0:
        if branch.full is None:
            _beyond_grid(solve, branch, history, symmetric)
        branch.stop = branch.stop or Stop("end")


def _step_end(solve: _Solver, branch: Branch, prev: State, st: State | None, last: State,
              why: str, f_grid: float, direction: int, symmetric: bool) -> Stop | None:
    """Whether the step of :func:`_follow` from ``prev`` to grid point ``f_grid`` (:func:`_step`
    gave ``st``, ``why`` and the last accepted state ``last``) ends the piece, and why (None:
    ``st`` is its next state). At full wrapping it sets ``branch.full``, at a snap-through
    ``branch.snap``."""
    forward = direction > 0
    if why == "jumped":
        stop = _jump_end(solve, branch, last, st, forward, symmetric)
        if stop is not None:
            return stop
        st = None
    if st is not None:
        if not (forward and _touching(st)):
            return None
        branch.full = _bisect_full(solve, prev, f_grid, symmetric)
        return Stop("full")
    if forward and last.f > prev.f and _touching(last):
        branch.full = _bisect_full(solve, prev, last.f, symmetric)
        return Stop("full")
    return Stop({"merged": "merged", "jumped": "fold"}.get(why, "failed"), last.f, direction)


def _jump_end(solve: _Solver, branch: Branch, last: State, jump: State, forward: bool,
              symmetric: bool) -> Stop | None:
    """Forward, a jump from ``last`` to ``jump`` ends the piece at full wrapping (the membrane
    closes round the particle: ``branch.full``) or snapping through to a lower state
    (``branch.snap``); else None (a plain fold)."""
    if forward and _touching(jump):
        # what jumps is the membrane closing round the particle: full wrapping
        branch.full = _bisect_full(solve, last, jump.f, symmetric)
        return Stop("full")
    if forward and _snaps_down(last, jump):
        branch.snap = jump
        return Stop("snap", last.f, 1)
    return None


def _beyond_grid(solve: _Solver, branch: Branch, history: tuple[State, ...], symmetric: bool,
                 f_end: float = 1.0 - 1e-4, pieces: int = 8) -> None:
    """Full wrapping past the last grid point (the grid ends below f = 1): continue in
    ``pieces`` steps to ``f_end`` (no rows) and bisect where the membranes first touch."""
    start = history[-1].f
    for i in range(1, pieces + 1):
        prev = history[-1]
        st, history, why = _step(solve, history, start + (f_end - start) * i / pieces,
                                 symmetric, lambda s: True)
        if st is not None and _touching(st):
            branch.full = _bisect_full(solve, prev, st.f, symmetric)
            branch.stop = Stop("full")
            return
        if st is None or why:
            return


def _snaps_down(last: State, jump: State) -> bool:
    """True if ``jump`` lies well below the continuation of ``last`` (by its slope)."""
    expected = last.dE_el + math.pi * last.gamma_eq * (jump.f - last.f)
    return jump.dE_el < expected - SNAP_DROP


def _on_other_branch(st: State, others: list[Branch], k: int, tol: float = SAME_STATE) -> bool:
    """True if ``st`` is the state of one of ``others`` at grid index k (:func:`_same`) and
    not lower than it (a lower copy goes on: it may be the better-converged minimum)."""
    return any(_same(st, br.states[k], tol) and br.states[k].dE_el <= st.dE_el + tol
               for br in others if k in br.states)


def _same(a: State, b: State, tol: float = SAME_STATE) -> bool:
    """Two converged states at one f are the same: same symmetry and energy to ``tol``, or, on
    the flat energy landscape of soft particles at small f, where Ipopt's tolerance leaves
    energies 1e-5 apart, energy to ``SAME_STATE_LOOSE`` with the same contact angles and tilt."""
    if a.symmetric != b.symmetric:
        return False
    de = abs(a.dE_el - b.dE_el)
    return de < tol or (de < SAME_STATE_LOOSE
                        and abs(a.psi_left - b.psi_left) + abs(a.psi_right - b.psi_right) < 1e-3
                        and abs(a.tilt_deg - b.tilt_deg) < 0.5)


def _seed_asymmetric(solve: _Solver, sym: State) -> tuple[State | None, bool]:
    """(the asymmetric state near a symmetric one if there is a distinct lower one, whether
    the seed went to another symmetric state well below it instead)."""
    guess = _copy_with(sym, asymmetric_perturbation(sym, SEED))
    if sym.assignment:
        # start with the non-penetration rows of the symmetric state on both sides: without
        # them the seed crosses the particle and the contact solve restarts from far away
        prob = problem(Variant.of(sym.particle, contact=True), sym.numerics)
        guess = replace(guess, symmetric=False, lam_g=None,
                        assignment=mirrored_assignment(prob, sym.assignment))
    st = solve(sym.f, guess, symmetric=False, center=sym.contact_center)
    # below the symmetric state: clearly asymmetric, or (nearly symmetric) distinct from it
    drop = 1e-9 if st.asymmetry > ASYM_TOL else SAME_STATE
    if st.converged and st.asymmetry > MIRROR_TOL and st.dE_el < sym.dE_el - drop:
        return st, False
    return None, bool(st.converged and st.dE_el < sym.dE_el - 1e-3)


def energy_profile(particle: Particle, sigma: float, *, f_start: float = 0.01,
                   f_step: float = 0.01, modes: int = 80, numerics: Numerics | None = None,
                   branches: str = "auto", shapes_at: tuple[float, ...] = (),
                   progress: Callable[[float], None] | None = None,
                   search: SearchOptions | None = None) -> Profile:
    """Energy profile dE_el(f) of ``particle`` at tension ``sigma``, from f_start to full wrapping.

    Every branch is looked for wherever it may exist (docs/numerics.md, "Finding the lowest
    state"): the symmetric families are continued forward from f_start; cold seeds of each
    family at the f of ``SEED_F`` and the lower states that folds snap through to start pieces
    of their own, continued both ways; the asymmetric branch is seeded where a symmetric state
    is unstable. Then the lowest curve is checked (:func:`nlp.lowest.violations`) and every
    violation searched locally from the neighbouring states of every piece; what stays is
    reported in ``Profile.unresolved`` and the ``stop`` of the lowest piece there.

    Args:
        particle, sigma: as for :func:`nlp.solve_state`.
        f_start, f_step: the output grid f_start, f_start + f_step, ... (f_step in (0, 0.2]).
        modes / numerics: the discretisation.
        branches: ``"auto"`` (all branches of docs/model.md §8) or ``"symmetric"`` (the
            flat side, forward from f_start only).
        shapes_at: f values whose shapes are written (nearest grid point), besides full wrapping.
        progress: called with the largest f reached so far (for progress bars).
        search: which parts of the search for pieces run (:class:`SearchOptions`; default
            all).

    Returns:
        A :class:`Profile` with its cost (``stats``). Rows of failed states never appear; a
        branch that could not reach full wrapping says where and why it stopped in ``stops``
        (and a warning is issued).
    """
    t0 = time.perf_counter()
    sigma = check_tension(sigma)
    f_step, f_start = check_f_step(f_step), check_f_start(f_start)
    if branches not in ("auto", "symmetric"):
        raise ValueError(f"branches must be 'auto' or 'symmetric', got {branches!r}")
    numerics = numerics or Numerics(modes=modes)
    solve = _Solver(particle, sigma, numerics)
    grid = f_start + f_step * np.arange(int(math.floor((1.0 - 1e-3 - f_start) / f_step)) + 1)
    round_circle = particle.circular or particle.reduced_area is None
    centers = {"flat": math.pi / 2.0} if round_circle or branches == "symmetric" \
        else {"flat": math.pi / 2.0, "tip": 0.0}
    can_break = _can_break(particle)
    pieces: list[Branch] = []
    finder = _Search(solve, grid, pieces, centers, not round_circle,
                     search or SearchOptions())
    for name, center in centers.items():
        first = solve(float(grid[0]), symmetric=True, center=center)
        if first.converged:
            br = Branch(name, {0: first})
            pieces.append(br)
            _follow(solve, br, grid, 0, first, +1, True, others=finder.all)
            finder.snapped(br)
        else:
            pieces.append(Branch(name, stop=Stop("no-start", float(grid[0]))))
        if progress:
            progress(max([s.f for s in pieces[-1].states.values()], default=0.0))
    unresolved: tuple[str, ...] = ()
    # the lobe beside a concave flat side, where a flat membrane first touches it
    lobe = None if round_circle else lobe_point(shape_of(particle), min_concavity=0.0)
    if branches == "auto":
        finder.cold_seeds(can_break)
        if can_break:
            _asymmetric_branch(finder, lobe)
        unresolved = finder.audit()
    for br in pieces:
        br.onset = _onset_of(solve, br)
    _first_contact(solve, pieces, grid, concave=lobe is not None)
    prof = _assemble(particle, sigma, grid, pieces, shapes_at, unresolved)
    return replace(prof, stats=solve.stats(time.perf_counter() - t0))


def _first_contact(solve: _Solver, pieces: list[Branch], grid: np.ndarray,
                   concave: bool) -> None:
    """Make sure the smallest onset, that of the first contact point (where the lowest state
    leaves the unwrapped one, :func:`nlp.onset.onset_gamma` with ``center=None``), is a row at
    f = 0. When no piece carries it, the state it starts crosses below the first grid point
    into another (the lobe state of a soft concave rod: below f ~ 0.01): it is added as a piece
    of the f = 0 row alone (the lobe's family for a concave particle, else the flat side's)."""
    onset = onset_gamma(solve.particle, solve.sigma, center=None, numerics=solve.numerics)
    if not math.isfinite(onset) or any(b.onset is not None and b.onset <= onset + 1e-9
                                       for b in pieces):
        return
    pieces.append(Branch("asym" if concave else "flat", onset=onset,
                         stop=Stop("crosses", float(grid[0]))))


def _onset_of(solve: _Solver, br: Branch) -> float | None:
    """The exact slope gamma_eq(0+) of a piece that starts from the unwrapped state (its state
    at the first grid point is the continuation of f = 0, dE_el = 0: the energy there lies
    between pi f times the onset and times its own slope, as for a monotone slope); None for
    any other piece."""
    first = br.states.get(0)
    if first is None:
        return None
    onset = onset_gamma(solve.particle, solve.sigma, center=first.contact_center,
                        numerics=solve.numerics, symmetric=first.symmetric)
    if not math.isfinite(onset):
        return None
    lo, hi = sorted((math.pi * onset * first.f, math.pi * first.gamma_eq * first.f))
    slack = ONSET_TOL + 0.05 * max(abs(lo), abs(hi))
    if not lo - slack <= first.dE_el <= hi + slack:
        return None
    return onset


class _Search:
    """The pieces of one profile and the ways of finding more: adopt a state as a new piece
    (continued both ways), cold seeds of every symmetric family, the local search at
    violations of the lowest curve."""

    def __init__(self, solve: _Solver, grid: np.ndarray, pieces: list[Branch],
                 centers: dict[str, float], oriented: bool, options: SearchOptions) -> None:
        self.solve, self.grid, self.pieces, self.centers = solve, grid, pieces, centers
        self.oriented = oriented      # a rod: a symmetric state is flat side or tip down
        self.options = options

    def all(self) -> list[Branch]:
        return self.pieces

    def index(self, f: float) -> int:
        """The grid index nearest to f."""
        return int(np.argmin(np.abs(self.grid - f)))

    def family(self, st: State) -> str:
        """The family of a state found by a seed: asymmetric, or by its orientation."""
        if not st.symmetric:
            return "asym"
        if not self.oriented:
            return "flat"
        return "tip" if st.tilt_deg > 45.0 else "flat"

    def known(self, st: State, k: int) -> bool:
        """``st`` is a state of a known piece at grid index k (strictly: same energy to
        ``SAME_STATE``; a state that the loose test of :func:`_same` would merge may still be
        lower, and a new piece costs less than a missed state)."""
        return any(k in b.states and b.states[k].symmetric == st.symmetric
                   and abs(b.states[k].dE_el - st.dE_el) < SAME_STATE for b in self.pieces)

    def adopt(self, st: State, accept: Callable[[State], bool] | None = None) -> Branch | None:
        """Make the converged state ``st`` (not past full wrapping, not on a known piece at its
        grid point) a new piece and continue it both ways; None if it is not new."""
        if not st.converged or _touching(st):
            return None
        if not st.symmetric and st.asymmetry <= ASYM_TOL:
            st = self._nearly_symmetric(st, accept)
            if st is None:
                return None
        lo = int(np.searchsorted(self.grid, st.f - 1e-12))     # first grid index >= f
        on_grid = lo < len(self.grid) and abs(self.grid[lo] - st.f) < 1e-12
        if on_grid and self.known(st, lo):
            return None
        if accept is not None and not accept(st):
            return None
        br = Branch(self.family(st))
        self.pieces.append(br)
        sym = st.symmetric
        # a piece of the asymmetric family ends where it turns mirror-symmetric (it merges
        # into a symmetric state, which the symmetric NLP continues): never copies of them
        keep = accept or (self.asymmetric if not st.symmetric else (lambda s: True))
        if on_grid:
            br.states[lo] = st
        # the forward continuation's stop replaces the backward one's, except at the end of
        # the f range (``_follow`` keeps a stop already set there)
        _follow(self.solve, br, self.grid, lo, st, -1, sym, keep, self.all)
        _follow(self.solve, br, self.grid, lo if on_grid else lo - 1, st, +1, sym, keep,
                self.all)
        if not br.states and br.full is None:
            self.pieces.remove(br)
            return None
        self.snapped(br)
        return br

    def asymmetric(self, st: State) -> bool:
        """``st`` is a state of the asymmetric family: mirror symmetry broken beyond
        ``ASYM_TOL``, or a state of the full problem not mirror-symmetric to ``MIRROR_TOL``
        that lies more than ``SAME_STATE`` below every symmetric piece at its grid point
        (off the grid, between sub-steps, the grid points decide)."""
        if st.symmetric or st.asymmetry <= MIRROR_TOL:
            return False
        k = self.index(st.f)
        if st.asymmetry > ASYM_TOL or abs(self.grid[k] - st.f) > 1e-12:
            return True
        return all(st.dE_el < b.states[k].dE_el - SAME_STATE for b in self.pieces
                   if k in b.states and b.states[k].symmetric)

    def _nearly_symmetric(self, st: State, accept: Callable[[State], bool] | None
                          ) -> State | None:
        """A state of the full problem with asymmetry up to ``ASYM_TOL``, as what it is: the
        symmetric state the symmetric NLP reproduces (to ``SAME_STATE``; None if ``accept``
        is given: the asymmetric family takes no symmetric states), else ``st`` itself if it
        lies more than ``SAME_STATE`` below every symmetric state found at its f (a
        genuinely asymmetric state: v = 0.6, k = 1, sigma-bar = 1 at f = 0.16 has one with
        its outer membrane touching the particle on one side only, asymmetry 4e-4, 5.5e-5
        below the symmetric state), else None (a higher or unconverged state)."""
        sym, lowest = self._as_symmetric(st)
        if sym is not None:
            return sym if accept is None else None
        distinct = st.asymmetry > MIRROR_TOL and st.dE_el < lowest - SAME_STATE
        return st if distinct and self.asymmetric(st) else None

    def _as_symmetric(self, st: State) -> tuple[State | None, float]:
        """The mirror-symmetric state that a solve of the full problem landed on, solved by the
        symmetric NLP (warm from it, else cold, centred by its orientation), or None if that
        finds other states; and the lowest energy the symmetric solves reached (kappa2/a)."""
        center = 0.0 if self.oriented and st.tilt_deg > 45.0 else math.pi / 2.0
        lowest = math.inf
        for guess in (st, None):       # warm from the full problem's variables, then cold
            sym = self.solve(st.f, guess, symmetric=True, center=center)
            if sym.converged and abs(sym.dE_el - st.dE_el) < SAME_STATE:
                return sym, sym.dE_el
            if sym.converged:
                lowest = min(lowest, sym.dE_el)
        return None, lowest

    def snapped(self, br: Branch) -> None:
        """A piece that ended at a fold snapping down: its lower state seeds a new piece
        (if ``options.snap_seeds``)."""
        if br.snap is not None and self.options.snap_seeds:
            jump, br.snap = br.snap, None
            self.adopt(jump)

    def cold_seeds(self, asymmetric: bool) -> None:
        """Cold solves of every symmetric family at the grid points nearest to ``seed_f`` and,
        if ``asymmetric``, of the full problem at ``ASYM_SEED_F`` (up to the largest f
        reached), each new state continued both ways."""
        reach = max([b.f_range()[1] for b in self.pieces if b.states], default=1.0)
        for k in sorted({self.index(f) for f in self.options.seed_f if f <= reach + 0.05}):
            f = float(self.grid[k])
            for center in self.centers.values():
                self.adopt(self.solve(f, symmetric=True, center=center))
        if not asymmetric:
            return
        for k in sorted({self.index(f) for f in ASYM_SEED_F if f <= reach + 0.05}):
            for center in ASYM_SEED_CENTERS:
                self.adopt(self.solve(float(self.grid[k]), symmetric=False, center=center))

    def audit(self) -> tuple[str, ...]:
        """Check the lowest curve; at each violation seed from the neighbouring states of every
        piece (and cold) at the two grid points, adopting lower states; return what stays
        (nothing if not ``options.audit``; no search if not ``options.local_search``)."""
        found: list[Violation] = []
        if not self.options.audit:
            return ()
        for _ in range(AUDIT_ROUNDS):
            found = violations(_rows_of(self.pieces))
            if not found or not any(self._search_at(v) for v in found):
                break
            found = violations(_rows_of(self.pieces))
        return tuple(v.describe() for v in found)

    def _search_at(self, viol: Violation) -> bool:
        """Seed at the two grid points of ``viol``; True if a new lower piece was adopted."""
        new = False
        if not self.options.local_search:
            return False
        for f in (viol.f_lo, viol.f_hi):
            k = self.index(f)
            best = min([b.states[k].dE_el for b in self.pieces if k in b.states],
                       default=math.inf)
            guesses = sorted((b.states[j] for b in list(self.pieces) for j in (k - 1, k + 1)
                              if j in b.states), key=lambda g: g.dE_el)[:AUDIT_SEEDS]
            tries = [self.solve(float(self.grid[k]), g, symmetric=g.symmetric,
                                center=g.contact_center) for g in guesses]
            tries += [self.solve(float(self.grid[k]), symmetric=True, center=c)
                      for c in self.centers.values()]
            for st in sorted(tries, key=lambda s: s.dE_el if s.converged else math.inf):
                if st.converged and st.dE_el < best - SAME_STATE and self.adopt(st):
                    new = True
                    break
        return new


def _asymmetric_branch(search: _Search, lobe: float | None) -> None:
    """Pieces of the asymmetric branch: from first contact at a lobe of a concave particle
    (``lobe``, the arclength of the lobe on the free contour) and cold starts centred off the
    flat side's middle (``ASYM_SEED_CENTERS``) at the first grid point, and seeded from the
    symmetric states where they are unstable; each continued both ways until it merges into
    another piece."""
    solve, grid = search.solve, search.grid
    stays = search.asymmetric
    if lobe is not None:
        # the lobe first: its piece keeps the lobe as its contact centre (its onset)
        for center in (lobe, *ASYM_SEED_CENTERS):
            search.adopt(solve(float(grid[0]), symmetric=False, center=center), stays)
    for sym in [b for b in list(search.pieces) if b.name == "flat"]:
        stretch_done = False   # an unstable stretch already seeded in vain
        for k in sorted(sym.states):
            # seeded already where a clearly asymmetric piece lies below the symmetric state; a
            # nearly symmetric piece there, or a higher one, may hide a lower asymmetric state
            # (v = 0.6, k = 5, sigma-bar = 0.5, f = 0.16: 1.5e-5 lower)
            if any(k in b.states and b.states[k].asymmetry > ASYM_TOL
                   and b.states[k].dE_el < sym.states[k].dE_el - SAME_STATE
                   for b in search.pieces if b.name == "asym"):
                continue
            unstable = solve.unstable(sym.states[k])
            if unstable is False:
                stretch_done = False
                continue
            if unstable and stretch_done:
                continue
            st, elsewhere = _seed_asymmetric(solve, sym.states[k])
            if st is None:
                # the seed fell into another (symmetric) state: the asymmetric branch has
                # merged into it, and later seeds in this unstable stretch would fall there too
                stretch_done = bool(unstable) and elsewhere
                continue
            search.adopt(st, stays)


def _rows_of(pieces: list[Branch]) -> pd.DataFrame:
    """The minimal table of :func:`nlp.lowest.violations` for the pieces found so far."""
    rows = [{"f": st.f, "branch": b.name, "piece": i, "dE_el": st.dE_el,
             "gamma_eq": st.gamma_eq, "converged": True, "full_wrap": False}
            for i, b in enumerate(pieces) for st in b.states.values()]
    return pd.DataFrame(rows, columns=["f", "branch", "piece", "dE_el", "gamma_eq",
                                       "converged", "full_wrap"])


def _assemble(particle: Particle, sigma: float, grid: np.ndarray, pieces: list[Branch],
              shapes_at: tuple[float, ...], unresolved: tuple[str, ...]) -> Profile:
    """The :class:`Profile` of the pieces found (warns if the lowest curve stays unresolved or
    no branch reaches full wrapping)."""
    labels = branch_labels(particle)
    numbered = _numbered(pieces)
    where = f"v={_v(particle)}, k={particle.stiffness_ratio}, sigma={sigma}"
    if unresolved:
        warnings.warn(f"{where}: lowest curve unresolved: {'; '.join(unresolved)}",
                      ProfileWarning, stacklevel=3)
    want = {int(np.argmin(np.abs(grid - f))) for f in shapes_at}
    rows = [row for br, p in numbered for row in _piece_rows(particle, sigma, br, labels, p)]
    shape_rows = [row for br, p in numbered
                  for row in _piece_shapes(particle, br, labels, p, want)]
    table = _profile_table(rows, unresolved)
    f_full, stops = _branch_ends(particle, pieces, numbered)
    if not any(b.full is not None for b in pieces):
        warnings.warn(f"{where}: no branch reached full wrapping "
                      f"({describe_stops(stops.get(labels['flat'], ()))})", ProfileWarning,
                      stacklevel=3)
    states = {(labels[br.name], p): {st.f: st for st in (*br.states.values(), br.full)
                                     if st is not None} for br, p in numbered}
    return Profile(table, pd.DataFrame(shape_rows, columns=SHAPE_COLUMNS), f_full, stops,
                   symmetry_window(table), unresolved, states=states)


def _v(particle: Particle) -> float:
    """The reduced area of the rows (NaN for a particle without area constraint)."""
    return particle.reduced_area if particle.reduced_area is not None else math.nan


def _piece_rows(particle: Particle, sigma: float, br: Branch, labels: dict[str, str],
                piece: int) -> list[dict]:
    """The table rows of one piece: its f = 0 row if it starts unwrapped, its grid states and
    its full wrapping; ``stop`` the text of its :class:`Stop`."""
    label, v, stop = labels[br.name], _v(particle), stop_text(br.stop)
    rows = [] if br.onset is None else \
        [_unwrapped_row(particle, sigma, br.onset, label, piece, v, stop)]
    rows += [_row(br.states[k], label, piece, v, False, stop) for k in sorted(br.states)]
    if br.full is not None:
        rows.append(_row(br.full, label, piece, v, True, stop))
    return rows


def _piece_shapes(particle: Particle, br: Branch, labels: dict[str, str], piece: int,
                  want: set[int]) -> list[dict]:
    """The shape rows of one piece: at the grid indices ``want`` it has, and full wrapping."""
    picks = [br.states[k] for k in sorted(want) if k in br.states]
    if br.full is not None:
        picks.append(br.full)
    v = _v(particle)
    return [row for st in picks for row in _shape_rows(st, labels[br.name], piece, v)]


def _profile_table(rows: list[dict], unresolved: tuple[str, ...]) -> pd.DataFrame:
    """The profile table of the rows: sorted by f, branch and piece, with the ``lowest``
    flags and the unresolved violations noted in the stops of the lowest pieces."""
    table = pd.DataFrame(rows, columns=[*COLUMNS, *TIMING_COLUMNS, "stop"])
    if table.empty:
        return table
    table = table.sort_values(["f", "branch", "piece"], kind="stable").reset_index(drop=True)
    table["lowest"] = _lowest_flags(table)
    if unresolved:
        _mark_unresolved(table, unresolved)
    return table


def _branch_ends(particle: Particle, pieces: list[Branch], numbered: list[tuple[Branch, int]]
                 ) -> tuple[dict[str, float], dict[str, tuple[PieceStop, ...]]]:
    """Per branch (output name, in order of first appearance, the flat side first only if it
    has pieces): f of full wrapping of its lowest piece that wraps (NaN if none), and how each
    of its pieces ended."""
    labels = branch_labels(particle)
    f_full: dict[str, float] = {}
    stops: dict[str, tuple[PieceStop, ...]] = {}
    for name in dict.fromkeys([*[b.name for b in pieces], "flat"]):
        mine = [(b, p) for b, p in numbered if b.name == name]
        if not mine:
            continue
        f_full[labels[name]] = min((b.full.f for b, _ in mine if b.full is not None),
                                   default=math.nan)
        stops[labels[name]] = tuple(PieceStop(p, b.f_range(), b.stop) for b, p in mine)
    if labels["asym"] not in stops and _can_break(particle):
        stops[labels["asym"]] = no_piece("none")
        f_full[labels["asym"]] = math.nan
    return f_full, stops


def _can_break(particle: Particle) -> bool:
    """A rigid circle has no asymmetric state; a deformable one without area constraint might."""
    return not (particle.circular or (particle.rigid and particle.reduced_area is None))


def _numbered(pieces: list[Branch]) -> list[tuple[Branch, int]]:
    """Pieces with their number within the family (0, 1, ... in order of their first f)."""
    out = []
    for name in dict.fromkeys(b.name for b in pieces):
        kept = [b for b in pieces if b.name == name and (b.states or b.full or b.onset)]
        mine = sorted(kept, key=lambda b: b.f_range()[0])
        out += [(b, i) for i, b in enumerate(mine)]
        out += [(b, len(mine)) for b in pieces if b.name == name and b not in kept]
    return out


def _mark_unresolved(table: pd.DataFrame, unresolved: tuple[str, ...]) -> None:
    """Append the unresolved violations to the stop of every piece that is lowest somewhere."""
    note = "; unresolved: " + "; ".join(unresolved)
    low = table.loc[table["lowest"], ["branch", "piece"]].drop_duplicates()
    for b, p in low.itertuples(index=False):
        sel = (table["branch"] == b) & (table["piece"] == p)
        table.loc[sel, "stop"] = table.loc[sel, "stop"] + note


def _row(st: State, label: str, piece: int, v: float, full: bool, stop: str) -> dict:
    return {"v": v, "k": st.particle.stiffness_ratio, "sigma": st.sigma, "f": st.f,
            "branch": label, "piece": piece, "lowest": False, "stop": stop,
            "dE_el": st.dE_el, "gamma_eq": st.gamma_eq,
            "asymmetry": st.asymmetry, "tilt_deg": st.tilt_deg, "psi_left": st.psi_left,
            "psi_right": st.psi_right, "full_wrap": full, "converged": st.converged,
            "residual": st.residual, "iterations": st.iterations, "solve_s": st.solve_s}


def _unwrapped_row(particle: Particle, sigma: float, onset: float, label: str, piece: int,
                   v: float, stop: str) -> dict:
    """The row at f = 0 of a piece that starts unwrapped: dE_el = 0, gamma_eq its onset."""
    return {"v": v, "k": particle.stiffness_ratio, "sigma": sigma, "f": 0.0, "branch": label,
            "piece": piece, "lowest": False, "stop": stop, "dE_el": 0.0, "gamma_eq": onset,
            "asymmetry": 0.0, "tilt_deg": 0.0, "psi_left": 0.0, "psi_right": 0.0,
            "full_wrap": False, "converged": True, "residual": 0.0, "iterations": 0,
            "solve_s": 0.0}


def _lowest_flags(table: pd.DataFrame) -> np.ndarray:
    """True where a row has the lowest dE_el among the pieces at its f (at f = 0, where every
    piece has dE_el = 0, the one of smallest onset: it is the lowest just after); a
    full-wrapping row (off the grid) inherits the flag of its piece's previous row, and only
    the first full wrapping along the lowest curve keeps it."""
    flags = np.zeros(len(table), dtype=bool)
    grid_rows = table[~table["full_wrap"]]
    best = grid_rows.groupby("f")["dE_el"].transform("min")
    flags[grid_rows.index] = (grid_rows["dE_el"] <= best + 1e-12).to_numpy()
    start = grid_rows.index[grid_rows["f"] == 0]
    if len(start):
        flags[start] = False
        flags[table.loc[start, "gamma_eq"].idxmin()] = True
    for i in table.index[table["full_wrap"]]:
        br, piece = table.at[i, "branch"], table.at[i, "piece"]
        before = grid_rows[(grid_rows["branch"] == br) & (grid_rows["piece"] == piece)
                           & (grid_rows["f"] < table.at[i, "f"])]
        flags[i] = bool(flags[before.index[-1]]) if len(before) else True
        # a branch that wraps fully while no other branch is still present is lowest
        later = grid_rows[grid_rows["f"] >= table.at[i, "f"]]
        if flags[i] and len(later):
            flags[i] = bool(later["dE_el"].min() >= table.at[i, "dE_el"] - 1e-12)
    full = table.index[table["full_wrap"] & flags]
    if len(full) > 1:       # the lowest curve ends at the first full wrapping along it
        flags[full] = False
        flags[table.loc[full, "f"].idxmin()] = True
    return flags


def symmetry_window(table: pd.DataFrame) -> tuple[float, float] | None:
    """First and last f where the lowest branch of a profile table is asymmetric (elastic) or
    tilted (rigid) beyond ``ASYM_TOL``, or None. A nearly symmetric lowest state (one outer
    membrane touching the particle) does not count: its energy lies within ~1e-5 of the
    symmetric state's, below the discretisation error (v = 0.6, k = 1, sigma-bar = 1, f = 0.16:
    5.5e-5 below at 20 modes, above it at 40 and 80)."""
    if table.empty:
        return None
    rows = table[table["lowest"] & table["branch"].isin(["asymmetric", "tilted"])
                 & (table["f"] > 0) & (table["asymmetry"] > ASYM_TOL)]
    if rows.empty:
        return None
    return float(rows["f"].min()), float(rows["f"].max())


def _shape_rows(st: State, label: str, piece: int, v: float,
                window: float = 6.0) -> list[dict]:
    out = []
    cx = float(np.mean(st.particle_xy[:, 0]))
    mem = st.membrane_xy[np.abs(st.membrane_xy[:, 0] - cx) < window]
    for part, xy in (("particle", st.particle_xy[::2]), ("membrane", mem[::2])):
        for x, z in xy:
            out.append({"v": v, "k": st.particle.stiffness_ratio, "sigma": st.sigma, "f": st.f,
                        "branch": label, "piece": piece, "part": part,
                        "x": float(x), "z": float(z)})
    return out
