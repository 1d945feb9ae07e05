"""A nearly mirror-symmetric state of the full problem that no symmetric state reaches.

A solve of the full (asymmetric) problem can land on a state whose asymmetry |psi_L + psi_R|/pi
lies below ``ASYM_TOL`` and which is still not mirror-symmetric: one outer membrane touches the
particle, the other does not. The symmetric NLP, warm from it or cold, reaches only higher
states; such a state must stay in the profile (as a piece of the asymmetric branch) whenever
it is the lowest. Both cases are the ones the slow multi-start test
(tests/test_multistart.py) found below the old profiles' lowest curves, on its grid (20 modes,
f_step = 0.05): v = 0.6, k = 1, sigma-bar = 1 at f = 0.16 (5.5e-5 below the symmetric state)
and v = 0.8, k = 0.1, sigma-bar = 0.5 at f = 0.01 (3e-6 below).
"""

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from nlp import Numerics, Particle, solve_state
from nlp.continuation import ASYM_TOL, energy_profile, symmetry_window
from nlp.lowest import violations

NUM = Numerics(modes=20)


def _cold_full(p, sigma, f):
    """The lowest converged cold solve of the full problem, contact centred off the middle of
    the flat side (the multi-start test's centres), at f."""
    tries = [solve_state(p, sigma, f, symmetric=False, contact_center=c, numerics=NUM)
             for c in (math.pi / 6, -math.pi / 6, math.pi / 3, -math.pi / 3)]
    return min((s for s in tries if s.converged), key=lambda s: s.dE_el)


def _symmetric_reach(p, sigma, st):
    """The lowest energy the symmetric NLP reaches at st.f, warm from st and cold (both
    orientations)."""
    tries = [solve_state(p, sigma, st.f, guess=g, symmetric=True, contact_center=c,
                         numerics=NUM) for g in (st, None) for c in (0.0, math.pi / 2)]
    return min(s.dE_el for s in tries if s.converged)


@pytest.mark.parametrize("v, k, sigma, f", [
    pytest.param(0.6, 1.0, 1.0, 0.16, marks=pytest.mark.slow), (0.8, 0.1, 0.5, 0.01)])
def test_the_nearly_symmetric_lower_state_is_the_lowest(v, k, sigma, f):
    p = Particle(v, k)
    below = _cold_full(p, sigma, f)
    # the premise: nearly symmetric, and beyond the reach of the symmetric NLP
    assert 1e-6 < below.asymmetry < ASYM_TOL
    assert below.dE_el < _symmetric_reach(p, sigma, below) - 1e-6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prof = energy_profile(p, sigma, f_start=0.01, f_step=0.05, numerics=NUM)
    t = prof.table
    at = t[np.isclose(t["f"], f) & ~t["full_wrap"]]
    low = at[at["lowest"]].iloc[0]
    assert low["dE_el"] <= below.dE_el + 1e-6
    assert low["branch"] == "asymmetric" and low["asymmetry"] < ASYM_TOL
    # no copies: one row per distinct state at every f (mirror images have equal energies)
    for _, rows in t[~t["full_wrap"] & (t["f"] > 0)].groupby("f"):
        e = np.sort(rows["dE_el"].to_numpy())
        assert np.all(np.diff(e) > 1e-7), rows
    assert not violations(t)
    assert not prof.unresolved


def test_a_nearly_symmetric_lowest_state_opens_no_symmetry_window():
    """Lowest rows of the asymmetric branch count for the window only beyond ASYM_TOL."""
    rows = [(0.05, "asymmetric", 0.3 * ASYM_TOL), (0.05, "symmetric", 0.0),
            (0.3, "symmetric", 0.0), (0.55, "asymmetric", 0.11), (0.59, "asymmetric", 0.15)]
    t = pd.DataFrame([{"f": f, "branch": b, "asymmetry": a, "lowest": b != "symmetric" or f == 0.3}
                      for f, b, a in rows])
    assert symmetry_window(t) == (0.55, 0.59)
    t.loc[0, "asymmetry"] = 3.0 * ASYM_TOL
    assert symmetry_window(t) == (0.05, 0.59)


@pytest.mark.slow
def test_a_nearly_symmetric_piece_does_not_block_a_lower_asymmetric_seed():
    """fig5a, v = 0.6, k = 5, sigma-bar = 0.5 (32 modes, f_step 0.02): a nearly symmetric
    piece (asymmetry 9.7e-4) runs over f = 0.16, where seeding from the unstable symmetric
    state finds a clearly asymmetric state 1.5e-5 lower. Independent check: that state is
    reached from the symmetric state at 0.16 by the full NLP with an antisymmetric seed."""
    num = Numerics(modes=32)
    p = Particle(0.6, 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prof = energy_profile(p, 0.5, f_start=0.02, f_step=0.02, numerics=num)
    t = prof.table
    at = t[np.isclose(t["f"], 0.16)]
    low = at.loc[at["lowest"], "dE_el"].min()
    full = [solve_state(p, 0.5, 0.16, symmetric=False, contact_center=c, numerics=num)
            for c in (math.pi / 3, -math.pi / 3, math.pi / 2 + 0.3, math.pi / 2 - 0.3)]
    best = min(s.dE_el for s in full if s.converged)
    assert low <= best + 1e-7, (low, best)
    assert at.loc[at["lowest"], "asymmetry"].max() > ASYM_TOL
