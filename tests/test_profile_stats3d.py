"""The cost of an axisymmetric (3D) profile, ``Profile3D.stats`` (nlp.cost.ProfileStats, as a
planar profile's), against an independent count: every state solve seen at the door of
nlp.continuation3d and every Ipopt call seen at the CasADi solvers of nlp.axisym and
nlp.elastic3d, wrapped here (and only here) by counting stand-ins."""

from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np
import pytest

from nlp import axisym as ax
from nlp import continuation, cost
from nlp import continuation3d as c3
from nlp import elastic3d as e3

#: Unused elsewhere (far = 4.25), so the profile builds its NLPs: build_s > 0.
NUM = ax.Numerics3D(modes=16, far=4.25)


class CountingSolver:
    """A CasADi solver that notes each call: (non-penetration rows on, iterations, seconds)."""

    def __init__(self, solver, contact: bool, calls: list) -> None:
        self.solver, self.contact, self.calls = solver, contact, calls

    def __call__(self, **kwargs):
        t0 = time.perf_counter()
        out = self.solver(**kwargs)
        seconds = time.perf_counter() - t0
        self.calls.append((self.contact, int(self.solver.stats().get("iter_count", 0)),
                           seconds))
        return out

    def stats(self) -> dict:
        return self.solver.stats()


@pytest.fixture
def counted(monkeypatch):
    """Count the Ipopt calls (``ipopt``) and the state solves of the profile (``states``:
    converged or not), by wrapping the NLP builders' solvers and continuation3d's solver."""
    seen = {"ipopt": [], "states": []}
    rigid, elastic, solve_any = ax.problem3d, e3.problem_elastic3d, c3.solve_any3d

    def rigid_problem(*args, **kwargs):
        prob = rigid(*args, **kwargs)
        return dataclasses.replace(prob, solver=CountingSolver(prob.solver, prob.contact,
                                                               seen["ipopt"]))

    def elastic_problem(*args, **kwargs):
        prob = elastic(*args, **kwargs)
        return dataclasses.replace(prob, solver=CountingSolver(
            prob.solver, prob.n_g > prob.n_eq, seen["ipopt"]))

    def state(*args, **kwargs):
        st = solve_any(*args, **kwargs)
        seen["states"].append(st.converged)
        return st

    monkeypatch.setattr(ax, "problem3d", rigid_problem)
    monkeypatch.setattr(e3, "problem_elastic3d", elastic_problem)
    monkeypatch.setattr(c3, "solve_any3d", state)
    return seen


def check(stats: cost.ProfileStats, seen: dict, wall: float) -> None:
    """``stats`` says what the counters saw, and its times fit inside the measured wall."""
    assert stats.states == len(seen["states"]) > 0
    assert stats.failed == seen["states"].count(False)
    assert [s.iterations for s in stats.solves] == [c[1] for c in seen["ipopt"]]
    assert [s.variant.contact for s in stats.solves] == [c[0] for c in seen["ipopt"]]
    assert stats.count() == len(seen["ipopt"])
    assert stats.count(contact=True) == sum(c[0] for c in seen["ipopt"])
    assert stats.iterations() == sum(c[1] for c in seen["ipopt"])
    # each record times the call the stand-in timed from inside
    assert all(s.ipopt_s >= c[2] for s, c in zip(stats.solves, seen["ipopt"], strict=True))
    busy = stats.seconds("ipopt_s") + stats.seconds("decode_s")
    assert busy + stats.build_s <= stats.wall_s <= wall
    assert stats.stability_tests == 0 and stats.stability_s == 0.0


def test_rigid_sphere_profile_counts_every_solve(counted):
    """sigma-bar = 20: forward sweep, a fold, the narrow-neck branch both ways (cover), the
    non-penetration re-solves, the approach to f = 1: all counted, with the same class as a
    planar profile's stats."""
    t0 = time.perf_counter()
    prof = c3.energy_profile3d(ax.Particle3D(), 20.0, f_step=0.05, numerics=NUM)
    wall = time.perf_counter() - t0
    assert type(prof.stats) is continuation.ProfileStats
    assert "narrow-neck" in prof.states
    assert prof.stats.count(contact=True) > 0
    check(prof.stats, counted, wall)
    assert prof.stats.build_s > 0.0                  # NUM's NLPs were built here
    kept = sum(len(states) for states in prof.states.values())
    assert kept <= prof.stats.states - prof.stats.failed


def test_local_search_solves_are_counted(counted):
    """The audit's cold and warm solves and the continuation of ``searched`` go through the
    profile's solver too (the state at one f replaced by a higher one, as in test_lowest3d)."""
    solve = c3._Solver3D(ax.Particle3D(), 2.0, NUM)
    grid = 0.05 + 0.1 * np.arange(9)
    t0 = time.perf_counter()
    branches, stops = c3._branches(solve, grid, False)
    f = float(grid[4])
    true = branches["axisymmetric"][f]
    branches["axisymmetric"][f] = dataclasses.replace(true, dE_el=true.dE_el + 0.05)
    before = solve.states
    assert c3._audit(solve, grid, branches, stops) == ()
    wall = time.perf_counter() - t0
    assert "searched" in branches and solve.states > before
    check(solve.stats(wall), counted, wall)


def test_elastic_vesicle_profile_counts_every_solve(counted):
    """An elastic vesicle (v = 1, soft, sigma-bar = 2): the rigid cold starts of its states
    are Ipopt solves of the state too; failed solves are counted."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prof = c3.energy_profile3d(e3.ElasticVesicle3D(1.0, 0.1), 2.0, f_step=0.2,
                                   numerics=ax.Numerics3D(modes=12))
    wall = time.perf_counter() - t0
    check(prof.stats, counted, wall)
    kinds = [s.variant.kind for s in prof.stats.solves]
    assert "rigid" in kinds and "elastic" in kinds
    assert prof.stats.failed > 0                     # so that failures are counted at all
