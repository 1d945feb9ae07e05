"""A profile carries its own cost (``Profile.stats``): counted independently here, by wrapping
the solver entry point the continuation calls."""

from __future__ import annotations

import math

import pytest

import nlp.continuation as cont
from nlp import Numerics, Particle
from nlp.state import problem


@pytest.fixture
def counted(monkeypatch):
    """Every state nlp.continuation asks for, as solve_state returned it."""
    seen = []
    real = cont.solve_state

    def solve_state(*args, **kw):
        st = real(*args, **kw)
        seen.append(st)
        return st

    monkeypatch.setattr(cont, "solve_state", solve_state)
    return seen


def test_stats_count_every_state_and_solve(counted):
    num = Numerics(modes=10)
    problem.cache_clear()
    prof = cont.energy_profile(Particle(0.8, math.inf), 1.0, f_step=0.1, numerics=num)
    stats = prof.stats
    assert stats.states == len(counted) > 10
    assert stats.failed == sum(not st.converged for st in counted)
    assert stats.count() == sum(len(st.solves) for st in counted)
    assert stats.iterations() == sum(st.iterations for st in counted)
    assert stats.count(contact=True) + stats.count(contact=False) == stats.count()
    assert stats.seconds("ipopt_s") <= stats.wall_s
    assert stats.build_s > 0                  # the NLPs were built in this run
    again = cont.energy_profile(Particle(0.8, math.inf), 1.0, f_step=0.1, numerics=num).stats
    assert again.build_s == 0 and again.states == stats.states
    with pytest.raises(ValueError, match="part must be"):
        stats.seconds("total")


def test_stats_count_the_stability_tests(monkeypatch):
    calls = []
    real = cont.symmetric_state_unstable

    def unstable(st):
        calls.append(st.f)
        return real(st)

    monkeypatch.setattr(cont, "symmetric_state_unstable", unstable)
    prof = cont.energy_profile(Particle(0.8, 1.0), 1.0, f_step=0.1, numerics=Numerics(modes=10))
    assert prof.stats.stability_tests == len(calls) > 0
    assert 0 < prof.stats.stability_s < prof.stats.wall_s
