"""The ring branch of the rigid biconcave oblate v = 0.8 at sigma-bar = 1, continued in f
(nlp/ring_branch3d.py): it starts at the onset (c1 + c2)^2 of the ring point, gamma_eq falls
along it, it closes at the pole where the cap branch's gamma_eq has its double zero (the
vanishing disc's contact-curvature condition gives gamma_eq = 0 there), its energy joins the cap
state's there, and Simpson's rule on 2 gamma_eq reproduces its energy steps."""

from functools import cache

import numpy as np
import pytest

from nlp.axisym import Particle3D, solve_state3d
from nlp.ring3d import onset_ring3d
from nlp.ring_branch3d import closure_estimate, ring_branch3d

MODES = 16
SIGMA = 1.0
STEP = 5e-3
F_FIRST = 2e-3


@cache
def biconcave() -> Particle3D:
    return Particle3D.rigid_vesicle(0.8, "oblate")


@cache
def branch():
    return ring_branch3d(biconcave(), SIGMA, f_first=F_FIRST, f_step=STEP, modes=MODES)


def test_branch_starts_at_the_onset_and_falls():
    br = branch()
    gammas = np.array([st.gamma_eq for st in br.states])
    assert all(st.converged for st in br.states)
    assert br.onset == pytest.approx(onset_ring3d(biconcave()))
    # gamma_eq(f) = onset - 16 f + ...: within the linear term at f = 2e-3
    assert 0.0 < br.onset - gammas[0] < 20.0 * F_FIRST
    assert np.all(np.diff(gammas) < 0.0)
    assert gammas[-1] < 1e-3 < gammas[0]
    s_in = np.array([st.s_in for st in br.states])
    assert np.all(np.diff(s_in) < 0.0)


def test_branch_closes_where_the_cap_gamma_has_its_double_zero():
    br = branch()
    assert br.stop.reason == "merged" and br.stop.f == br.f_close
    assert 0.045 < br.f_close < 0.05
    cap = br.cap_state
    assert cap.converged and abs(cap.gamma_eq) < 1e-5
    for shift in (-2e-3, 2e-3):
        assert solve_state3d(biconcave(), SIGMA, br.f_close + shift,
                             modes=MODES).gamma_eq > 5e-4
    last = br.states[-1]
    joined = last.dE_el + (last.gamma_eq + cap.gamma_eq) * (br.f_close - last.f)
    assert joined == pytest.approx(cap.dE_el, abs=1e-8)


def test_simpson_on_two_gamma_eq_gives_the_energy_steps():
    grid = [st for st in branch().states
            if abs((st.f - F_FIRST) / STEP - round((st.f - F_FIRST) / STEP)) < 1e-6]
    assert len(grid) >= 9
    for a, m, b in zip(grid[0:-2:2], grid[1:-1:2], grid[2::2], strict=False):
        simpson = (b.f - a.f) / 6.0 * 2.0 * (a.gamma_eq + 4.0 * m.gamma_eq + b.gamma_eq)
        assert b.dE_el - a.dE_el == pytest.approx(simpson, abs=1e-6)


def test_closure_estimate_recovers_a_linear_law():
    """s_in^2 = 3 (0.05 - f) is extrapolated to 0.05."""

    class Fake:
        def __init__(self, f):
            self.f, self.s_in = f, float(np.sqrt(3.0 * (0.05 - f)))

    states = [Fake(f) for f in (0.04, 0.045, 0.048, 0.049)]
    assert closure_estimate(states) == pytest.approx(0.05, abs=1e-12)


def test_profile_of_a_biconcave_particle_is_the_ring_then_the_cap():
    """energy_profile3d of the rigid biconcave oblate (formerly refused): branch ``ring`` up to
    the closure, then the cap state ``axisymmetric`` over the grid; the table's f = 0 row has
    the ring's closed-form onset; the lowest curve obeys nlp.lowest's invariant across the
    join; the case pipeline accepts the particle."""
    from nlp.case import parse_case
    from nlp.execute3d import compute_profile3d
    from nlp.lowest import violations

    case = parse_case({"name": "t", "geometry": "axisymmetric",
                       "particle": {"reduced_volume": [0.8], "stiffness_ratio": ["rigid"],
                                    "family": "oblate"},
                       "membrane": {"tension": [SIGMA]}, "adhesion": [4],
                       "wrapping": {"f_step": 0.05}, "numerics": {"modes": MODES}})
    table, _ = compute_profile3d(case, case.sweep()[0])
    ring, cap = (table[table["branch"] == b] for b in ("ring", "axisymmetric"))
    assert len(ring) >= 5 and len(cap) >= 5
    f_close = branch().f_close
    assert ring["f"].max() < f_close < cap.loc[~cap["full_wrap"], "f"].min()
    start = table[table["f"] == 0.0]
    assert float(start["gamma_eq"].iloc[0]) == pytest.approx(onset_ring3d(biconcave()))
    assert violations(table) == []
    assert table.loc[~table["full_wrap"], "lowest"].all()      # one state at every f
