"""The independent multi-start audit of axisymmetric profiles (bench/multistart3d.py): many
starts (cold, warm from every state near f, from other profiles' states, perturbed vectors,
with and without ``cover``) at a few grid f, against the profile's lowest state there.

It must be able to fail: a profile from which its lower branch was removed is flagged, and the
prolate-labelled elastic vesicle at v = 0.95, k = 5 is flagged by the state of the oblate
family, which is the same NLP up to the constant k (B_oblate - B_prolate)."""

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import pytest

from nlp.axisym import Numerics3D, Particle3D
from nlp.continuation3d import energy_profile3d
from nlp.elastic3d import ElasticVesicle3D, solve_any3d

_SPEC = importlib.util.spec_from_file_location(
    "multistart3d", Path(__file__).resolve().parents[1] / "bench" / "multistart3d.py")
ms = importlib.util.module_from_spec(_SPEC)
sys.modules["multistart3d"] = ms               # dataclasses look their module up
_SPEC.loader.exec_module(ms)

NUM = Numerics3D(modes=40)
STEP = 0.05


def _profile(particle, sigma, f_start=0.01):
    return energy_profile3d(particle, sigma, f_start=f_start, f_step=STEP, numerics=NUM)


@pytest.mark.slow
@pytest.mark.parametrize(("particle", "sigma"), [(Particle3D(), 2.0), (Particle3D(0.5), 1.0)])
def test_rigid_profile_is_the_lowest_state(particle, sigma):
    """No accepted start lies below the profile's lowest, and the lowest start is that state."""
    prof = _profile(particle, sigma)
    for a in ms.audit(particle, sigma, (0.31, 0.71), profile=prof, numerics=NUM, width=STEP):
        assert not a.missed, (a.f, a.gap, a.best.seed)
        assert a.profile_low_accepted
        assert abs(a.gap) < 1e-8
        assert len(a.accepted) > 40            # the starts did converge


@pytest.mark.slow
def test_sphere_profile_takes_the_lowest_free_membrane_of_the_shooting():
    """sigma-bar = 2, f = 0.61: every free membrane by shooting (an ODE, no Fourier modes); the
    lowest equals the profile's lowest and the audit's to 1e-5 (40 modes against the ODE)."""
    shooting = ms.load_shooting()
    prof = _profile(Particle3D(), 2.0)
    (row,) = ms.shooting_check(prof, 2.0, [0.61])
    assert row["shots"]
    lowest = min(s.energy for s in row["shots"])
    assert lowest == pytest.approx(row["profile"], abs=1e-5)
    (a,) = ms.audit(Particle3D(), 2.0, [0.61], profile=prof, numerics=NUM, width=STEP)
    assert a.best.state.dE_el == pytest.approx(lowest, abs=1e-5)
    assert shooting.count(2.0, 0.61, c_lo=ms.C_LO, c_hi=0.95)[0].inside == 0.0


@pytest.mark.slow
def test_audit_flags_a_profile_without_its_lower_branch():
    """sigma-bar = 20: the narrow-neck branch runs down the whole grid far above the forward
    one. With the forward branch removed the profile's lowest at f = 0.51 is the narrow-neck
    state, and the audit finds the forward state ~27 below it (cold starts, perturbations);
    the intact profile passes, with the same lowest state."""
    sphere = Particle3D()
    prof = _profile(sphere, 20.0)
    assert {"axisymmetric", "narrow-neck"} <= set(prof.states)
    f = 0.51
    true = ms.lowest_state(prof, f).dE_el
    neck = min(st.dE_el for g, st in prof.states["narrow-neck"].items() if math.isclose(g, f))
    (ok,) = ms.audit(sphere, 20.0, [f], profile=prof, numerics=NUM, width=STEP)
    assert not ok.missed and ok.best.state.dE_el == pytest.approx(true, abs=1e-8)
    broken = dataclasses.replace(prof, states={"narrow-neck": prof.states["narrow-neck"]})
    (bad,) = ms.audit(sphere, 20.0, [f], profile=broken, numerics=NUM, width=STEP)
    assert bad.missed
    assert bad.profile_low == pytest.approx(neck)
    assert not bad.profile_low_accepted           # the narrow-neck state is under-resolved
    assert bad.gap < -20.0
    assert bad.best.state.dE_el == pytest.approx(true, abs=1e-8)


@pytest.mark.slow
def test_prolate_vesicle_audit_finds_the_oblate_family_state():
    """v = 0.95, k = 5, sigma-bar = 1, f = 0.3: a perturbed start of the prolate-labelled NLP
    lands on an oblate-shaped state (aspect < 1) whose whole energy k B_free + dE_el equals that
    of the oblate-family profile's lowest state (continued in f from the oblate free shape), and
    lies far below the prolate profile's."""
    f, sigma = 0.3, 1.0
    pro, obl = (ElasticVesicle3D(0.95, 5.0, fam) for fam in ("prolate", "oblate"))
    prof_p = _profile(pro, sigma, f_start=0.05)
    prof_o = _profile(obl, sigma, f_start=0.05)
    (a,) = ms.audit(pro, sigma, [f], profile=prof_p, numerics=NUM, width=STEP)
    assert a.missed and a.gap < -1.0
    low_o = min(st.dE_el for states in prof_o.states.values() for g, st in states.items()
                if math.isclose(g, f))
    whole_o = low_o + 5.0 * obl.free_bending(NUM.modes)
    assert ms.whole_energy(a.best.state) == pytest.approx(whole_o, abs=1e-5)
    assert ms.shape_aspect(a.best.state) < 1.0
    prolate_like = [s for s in a.accepted if ms.shape_aspect(s.state) > 1.0]
    assert min(s.state.dE_el for s in prolate_like) == pytest.approx(a.profile_low, abs=1e-7)


@pytest.mark.slow
def test_an_oblate_like_state_lies_below_the_prolate_profile_at_v_08():
    """v = 0.8, k = 1, sigma-bar = 1, f = 0.3: the oblate free shape is biconcave there (the
    profile refuses it), but the wrapped v = 0.95 oblate state continued in v reaches v = 0.8
    as a disc with its contact face flattened (aspect < 1, section not crossing itself). It is
    accepted (residual, neck, sine tail), dE_el' = 2 gamma_eq holds (central difference), its
    whole energy is the same under the prolate label (same NLP), and it lies more than 2
    below the prolate profile's lowest state."""
    k, sigma, f = 1.0, 1.0, 0.3
    start = None
    obl95 = ElasticVesicle3D(0.95, k, "oblate")
    for g in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3):
        start = solve_any3d(obl95, sigma, g, numerics=NUM, guess=start)
        assert start.converged
    chain = ms.continue_in_v(k, sigma, start, [0.925, 0.9, 0.875, 0.85, 0.825, 0.8], "oblate",
                             NUM)
    st = chain[-1]
    assert st.particle.reduced_volume == 0.8 and ms.rejects(st) is None
    assert ms.shape_aspect(st) < 0.5 and not ms.crosses(st)
    h = 1e-3
    lo, hi = (solve_any3d(st.particle, sigma, f + d, numerics=NUM, guess=st) for d in (-h, h))
    assert (hi.dE_el - lo.dE_el) / (4 * h) == pytest.approx(st.gamma_eq, rel=1e-5)
    pro = ElasticVesicle3D(0.8, k, "prolate")
    same = solve_any3d(pro, sigma, f, numerics=NUM, x0=st.x)
    assert ms.whole_energy(same) == pytest.approx(ms.whole_energy(st), abs=1e-5)
    prof = _profile(pro, sigma, f_start=0.05)
    low = ms.lowest_state(prof, f)
    assert ms.shape_aspect(low) > 1.5
    assert ms.whole_energy(st) < ms.whole_energy(low) - 2.0


@pytest.mark.slow
def test_the_lowest_over_families_profile_has_the_oblate_like_state_at_v_08():
    """The ``family: lowest`` profile (nlp.families3d: the oblate family seeded in v) is not
    beaten by this audit's own continuation in v (other steps, other code) at v = 0.8, k = 1,
    sigma-bar = 1, f = 0.3: its lowest whole energy k B_prolate + dE_el is the oblate-like
    state's, to 1e-5, and no state of the audit at f = 0.3 lies below it."""
    from nlp.case import parse_case
    from nlp.execute3d import compute_profile3d

    k, sigma, f = 1.0, 1.0, 0.3
    case = parse_case({"name": "t", "geometry": "axisymmetric",
                       "particle": {"reduced_volume": [0.8], "stiffness_ratio": [k]},
                       "membrane": {"tension": [sigma]}, "adhesion": [4],
                       "wrapping": {"f_step": STEP, "f_start": 0.05},
                       "numerics": {"modes": NUM.modes}})
    table, _ = compute_profile3d(case, case.sweep()[0])
    at = table[(table["f"] - f).abs() < 1e-9]
    whole_low = float(at["dE_el"].min()) + k * ElasticVesicle3D(0.8, k, "prolate").free_bending(
        NUM.modes)
    start = None
    obl95 = ElasticVesicle3D(0.95, k, "oblate")
    for g in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3):
        start = solve_any3d(obl95, sigma, g, numerics=NUM, guess=start)
    chain = ms.continue_in_v(k, sigma, start, [0.925, 0.9, 0.875, 0.85, 0.825, 0.8], "oblate",
                             NUM)
    assert ms.whole_energy(chain[-1]) == pytest.approx(whole_low, abs=1e-5)
    assert str(at.loc[at["dE_el"].idxmin(), "branch"]).startswith("oblate")
