"""The ring-contact branch of a rigid particle concave at its lower pole, continued in f.

It starts at the first contact (a small annulus at the ring point, :func:`nlp.ring3d.ring_point`)
and follows :func:`nlp.ring3d.solve_ring3d` upwards in f by warm starts until the inner disc
vanishes (the inner edge reaches the pole: from there on the state is the cap state of
:func:`nlp.axisym.solve_state3d`), a state fails, or f reaches ``f_max``. The closure is
bracketed by bisection and extrapolated, and the cap state is solved there for the
comparison (at the closure the contact-curvature condition of the vanishing disc gives
gamma_eq = 0). Units as in nlp.ring3d: energies pi kappa2, gamma_eq = (1/2) d dE_el / df.

Public: :func:`ring_branch3d` (:class:`RingBranch3D`), :func:`closure_estimate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .axisym import Numerics3D, Particle3D, State3D, solve_state3d
from .ring3d import RingState3D, onset_ring3d, solve_ring3d
from .stops import Stop
from .validation import check_f_step, check_modes, check_wrapping_degree

#: Smallest continuation step after halvings (a failed solve halves the step).
MIN_STEP = 1e-4
#: The closure f is bracketed to this tolerance before it is extrapolated.
CLOSE_TOL = 1e-5
#: A state counts as open while its inner edge is beyond this fraction of the meridian. Closer
#: to the pole the disc nearly lies on the particle, dE_el depends on s_in by less than ~1e-9,
#: and the solver leaves the edge wherever its tolerance stops it (on the v = 0.8 oblate at
#: sigma-bar = 1: s_in = 0.017 a at f = 0.0484 and 0.002 a at 0.049, past the closure at
#: 0.04837, where the cap state's gamma_eq has its double zero).
OPEN_FRACTION = 2e-2
#: The closure is extrapolated from the open states with s_in up to this multiple of the last's.
CLOSE_SPAN = 3.0


@dataclass(frozen=True)
class RingBranch3D:
    """A ring branch: its open states in increasing f (inner disc present), why it ended
    (``stop``: ``merged`` at f_close when the ring closed at the pole, ``failed``, ``end``,
    ``no-start``), the cap state of nlp.axisym at f_close (None if it did not close) and the
    closed-form onset gamma_eq(0+) (:func:`nlp.ring3d.onset_ring3d`). f_close is extrapolated
    to s_in = 0 (:func:`closure_estimate`)."""

    particle: Particle3D
    sigma: float
    states: tuple[RingState3D, ...]
    stop: Stop
    f_close: float = math.nan
    cap_state: State3D | None = None
    onset: float = math.nan

    def rows(self) -> list[dict[str, float]]:
        """One dict per open state: f, dE_el, gamma_eq (pi kappa2), s_in, s_out (a), the
        edge angles psi_in, psi_out (rad) and the inner disc's height on the axis z_axis."""
        return [{"f": st.f, "dE_el": st.dE_el, "gamma_eq": st.gamma_eq, "s_in": st.s_in,
                 "s_out": st.s_out, "psi_in": st.psi_inner, "psi_out": st.psi_edge,
                 "z_axis": st.z_axis} for st in self.states]


def _is_open(st: RingState3D) -> bool:
    return st.s_in > OPEN_FRACTION * st.particle.meridian[0]


def _bracket_closure(particle: Particle3D, sigma: float, states: list[RingState3D],
                     f_hi: float, numerics: Numerics3D) -> None:
    """Bisect between the last open state and f_hi (not open) until they are CLOSE_TOL apart;
    the open states found on the way are appended to ``states``."""
    while f_hi - states[-1].f > CLOSE_TOL:
        mid = 0.5 * (states[-1].f + f_hi)
        st = solve_ring3d(particle, sigma, mid, numerics=numerics, guess=states[-1])
        if not st.converged:
            break
        if _is_open(st):
            states.append(st)
        else:
            f_hi = mid


def closure_estimate(states: list[RingState3D] | tuple[RingState3D, ...]) -> float:
    """The f where the inner disc vanishes: f is a smooth function of s_in^2 near the closure
    (the disc's area shrinks like f_close - f), fitted by least squares (quadratic from three
    states on, else linear) over the open states with s_in up to CLOSE_SPAN times the last's,
    and taken at s_in = 0."""
    last = states[-1].s_in
    near = [st for st in states if st.s_in <= CLOSE_SPAN * last]
    if len(near) < 2:
        near = list(states[-2:])
    coef = np.polyfit([st.s_in ** 2 for st in near], [st.f for st in near],
                      min(2, len(near) - 1))
    return float(coef[-1])


def ring_branch3d(particle: Particle3D, sigma: float, *, f_first: float = 2e-3,
                  f_step: float = 5e-3, f_max: float = 0.5, modes: int = 40,
                  numerics: Numerics3D | None = None) -> RingBranch3D:
    """Continue the ring-contact state in f from ``f_first`` by steps ``f_step`` (halved on a
    failed solve down to MIN_STEP) until the ring closes at the pole, a solve fails, or
    f_max. Arguments as :func:`nlp.ring3d.solve_ring3d`."""
    f_first, f_max = check_wrapping_degree(f_first), check_wrapping_degree(f_max)
    step = check_f_step(f_step)
    numerics = numerics or Numerics3D(modes=check_modes(modes))
    onset = onset_ring3d(particle)
    first = solve_ring3d(particle, sigma, f_first, numerics=numerics)
    if not (first.converged and _is_open(first)):
        return RingBranch3D(particle, sigma, (), Stop("no-start", f_first), onset=onset)
    states = [first]
    while states[-1].f < f_max:
        f = min(states[-1].f + step, f_max)
        st = solve_ring3d(particle, sigma, f, numerics=numerics, guess=states[-1])
        if not st.converged:
            step /= 2.0
            if step < MIN_STEP:
                return RingBranch3D(particle, sigma, tuple(states),
                                    Stop("failed", states[-1].f), onset=onset)
            continue
        if not _is_open(st):
            _bracket_closure(particle, sigma, states, f, numerics)
            f_close = closure_estimate(states)
            cap = solve_state3d(particle, sigma, f_close, numerics=numerics)
            return RingBranch3D(particle, sigma, tuple(states), Stop("merged", f_close),
                                f_close, cap, onset)
        states.append(st)
    return RingBranch3D(particle, sigma, tuple(states), Stop("end"), onset=onset)
