"""Energy profiles: closed forms of the circle, branches of rods, the Fig. 3 gap."""

import math

import numpy as np
import pytest

from nlp import Numerics, Particle
from nlp.continuation import energy_profile
from nlp.geometry import distance_to_polyline, outer_pieces


def circle_energy(f, s):
    return (8 * math.sqrt(2 * s) * np.sin(np.pi * f / 4) ** 2 + np.pi * f
            + s * (np.pi * f - np.sin(np.pi * f)))


@pytest.mark.parametrize("sigma, f_full", [(1.0, 0.855025), (2.0, 0.884622)])
def test_circle_profile_matches_closed_form_and_full_wrapping(sigma, f_full):
    prof = energy_profile(Particle(1.0, 1.0), sigma, f_step=0.05, modes=80)
    t = prof.table
    assert t["converged"].all() and (t["residual"] < 1e-8).all()
    assert np.max(np.abs(t["dE_el"] - circle_energy(t["f"], sigma))) < 1e-4
    assert prof.f_full["symmetric"] == pytest.approx(f_full, abs=2e-4)
    assert t["full_wrap"].sum() == 1 and t.loc[t["full_wrap"], "f"].item() <= f_full + 1e-6


@pytest.fixture(scope="module")
def rod_k1():
    return energy_profile(Particle(0.8, 1.0), 1.0, f_step=0.02, numerics=Numerics(modes=20))


def test_rod_breaks_symmetry_just_above_half(rod_k1):
    t = rod_k1.table
    asym = t[(t["branch"] == "asymmetric") & (t["asymmetry"] > 0.01)]
    assert len(asym) >= 2
    assert 0.5 < asym["f"].min() < 0.62
    # strictly below the flat-side symmetric state at the same f
    sym = t[t["branch"] == "symmetric"].set_index("f")["dE_el"]
    for f, e in zip(asym["f"], asym["dE_el"], strict=True):
        assert e < sym[f] - 1e-6


def test_rod_ends_tip_down_and_fully_wrapped(rod_k1):
    t = rod_k1.table
    late = t[t["lowest"] & (t["f"] > 0.7)]
    assert (late["branch"] == "symmetric-tip").all()
    assert (late["tilt_deg"] > 89).all()
    full = t[t["lowest"] & t["full_wrap"]]
    assert len(full) == 1 and full["branch"].item() == "symmetric-tip"
    assert rod_k1.stops["symmetric-tip"] == "full wrapping"


def test_every_row_satisfies_its_constraints(rod_k1):
    t = rod_k1.table
    assert t["converged"].all() and (t["residual"] < 1e-8).all()


def test_soft_nearly_round_particle_stays_symmetric():
    prof = energy_profile(Particle(0.95, 0.1), 1.0, f_step=0.04, numerics=Numerics(modes=20))
    t = prof.table
    assert (t.loc[t["lowest"], "asymmetry"] < 1e-3).all()
    assert prof.symmetry_window is None


def test_no_area_constraint_stays_symmetric():
    prof = energy_profile(Particle(None, 1.0), 1.0, f_step=0.04, numerics=Numerics(modes=20))
    t = prof.table
    assert (t["asymmetry"] < 1e-6).all() and set(t["branch"]) == {"symmetric"}
    assert prof.stops["asymmetric"] == "no asymmetric state found"


def _gap(state):
    """Width of the gap beside the left contact edge: the first local maximum of the
    membrane-particle distance, if the membrane touches the particle again after it (its next
    local minimum is under a tenth of it); else 0."""
    left, _ = outer_pieces(state.membrane_parts, edge_gap=0.0)
    d = distance_to_polyline(left[5:300], state.particle_xy)
    top = int(np.argmax(np.diff(d) < 0))
    low = top + int(np.argmax(np.diff(d[top:]) > 0))
    return float(d[top]) if d[low] < 0.1 * d[top] else 0.0


def test_concave_particle_has_a_gap_at_first_contact_that_closes():
    from nlp import solve_state

    p = Particle(0.6, 1.0)
    gaps = [_gap(solve_state(p, 1.0, f, modes=80, symmetric=True)) for f in (0.03, 0.06, 0.15)]
    assert gaps[0] > 2e-4                 # a narrow gap beside the contact region, then a touch
    assert gaps[1] < 0.7 * gaps[0]        # narrowing
    assert gaps[2] < 2e-5                 # closed by f ~ 0.1 (the paper's Fig. 3)


@pytest.mark.slow
def test_symmetry_breaking_moves_towards_half_as_k_grows():
    starts = []
    for k in (0.1, 1.0, 10.0):
        t = energy_profile(Particle(0.8, k), 1.0, f_step=0.01,
                           numerics=Numerics(modes=20)).table
        asym = t[t["lowest"] & (t["branch"] == "asymmetric") & (t["f"] > 0.3)]
        starts.append(asym["f"].min())
    assert all(s > 0.5 for s in starts)
    assert starts[0] > starts[1] >= starts[2]
