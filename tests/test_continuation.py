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


def _energy_slope_mismatch(t):
    """Per branch, |dE_el(f_{i+1}) - dE_el(f_i) - pi * trapezoid(gamma_eq)| between grid rows:
    dE_el/df = pi gamma_eq holds along any smooth branch (gamma_eq is Ipopt's multiplier of f,
    independent of the energies)."""
    out = {}
    for branch, g in t[~t["full_wrap"]].groupby("branch"):
        g = g.sort_values("f")
        f, e, gam = (g[c].to_numpy() for c in ("f", "dE_el", "gamma_eq"))
        out[branch] = (f[1:], np.abs(np.diff(e) - math.pi * 0.5 * (gam[1:] + gam[:-1])
                                     * np.diff(f)))
    return out


@pytest.fixture(scope="module")
def soft_rod():
    """v = 0.8, k = 0.1, sigma-bar = 0.5 (Fig. 5b's softest rod, its default discretisation)."""
    return energy_profile(Particle(0.8, 0.1), 0.5, f_start=0.005, f_step=0.02,
                          numerics=Numerics(modes=24))


def test_soft_rod_tip_state_snaps_into_the_flat_one(soft_rod):
    """The tip-down state of a soft rod ceases near f = 0.2: the continuation lands on the
    flat-side state; the branch must end there, not go on as copies of the flat branch (or
    as the non-physical states a solver finds beyond it)."""
    t, stops = soft_rod.table, soft_rod.stops
    assert stops["symmetric-tip"].startswith("snaps through into another branch near f = 0.2")
    tip = t[t["branch"] == "symmetric-tip"]
    assert tip["f"].max() < 0.2
    assert (tip["dE_el"] < 1.0).all()


def test_soft_rod_branches_are_smooth_between_recorded_snaps(soft_rod):
    """Every grid step of every branch obeys dE/df = pi gamma_eq (to the trapezoid error),
    except where the flat branch snaps through to a lower state (recorded in stops); the flat
    branch still reaches full wrapping."""
    stops = soft_rod.stops
    assert stops["symmetric"].startswith("full wrapping; snaps through to a lower state near")
    snaps = [float(x) for x in stops["symmetric"].split("near f = ")[1].split(", ")]
    for branch, (f, mismatch) in _energy_slope_mismatch(soft_rod.table).items():
        bad = f[mismatch > 0.01]
        allowed = [x for x in bad if any(s < x <= s + 0.02 + 1e-9 for s in snaps)]
        assert len(bad) == len(allowed), (branch, bad)
    assert 0.9 < soft_rod.f_full["symmetric"] < 1.0
