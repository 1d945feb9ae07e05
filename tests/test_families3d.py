"""The lowest state over the free-shape families of an elastic vesicle (nlp/families3d.py)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from nlp.case import CaseError, parse_case
from nlp.families3d import SEP, lowest_over_families

CASE = {"name": "t", "geometry": "axisymmetric",
        "particle": {"reduced_volume": [0.95], "stiffness_ratio": [1], "family": "lowest"},
        "membrane": {"tension": [1.0]}, "adhesion": [4],
        "wrapping": {"f_step": 0.1}, "numerics": {"modes": 16}}


def _table(fs, energies, slopes, branch="axisymmetric", full=None):
    rows = [{"f": f, "branch": branch, "lowest": True, "dE_el": e, "gamma_eq": g, "converged": True,
             "full_wrap": False, "stop": "", "geometry": "axisymmetric"}
            for f, e, g in zip(fs, energies, slopes, strict=True)]
    if full is not None:
        rows.append({"f": 1.0, "branch": branch, "lowest": True, "dE_el": full, "converged": True,
                     "gamma_eq": 0.0, "full_wrap": True, "stop": "", "geometry": "axisymmetric"})
    return pd.DataFrame(rows)


def test_flags_follow_the_lower_family_and_its_interpolated_curve():
    fs = np.array([0.0, 0.25, 0.5, 0.75])
    a = _table(fs, 4.0 * fs, np.full(4, 2.0), full=5.0)               # dE = 4 f
    b = _table([0.0, 0.25, 0.5, 0.6, 0.75], [1.0, 1.4, 1.9, 2.1, 2.4], [1.0] * 5, full=3.0)
    out = lowest_over_families({"a": a, "b": b}, {"a": 0.0, "b": 0.0})
    low = out[out["lowest"] & ~out["full_wrap"]]
    # a = 4 f is lower below the crossing near f = 0.4, b = 1 + 1.8 f (about) above it; b's
    # off-grid row at 0.6 (2.1) lies below a's curve interpolated there (2.4)
    assert dict(zip(low["f"], low["branch"], strict=True)) == {
        0.0: f"a{SEP}axisymmetric", 0.25: f"a{SEP}axisymmetric", 0.5: f"b{SEP}axisymmetric",
        0.6: f"b{SEP}axisymmetric", 0.75: f"b{SEP}axisymmetric"}
    full = out[out["full_wrap"]]
    assert len(full) == 1 and float(full["dE_el"].iloc[0]) == 3.0
    assert float(full["gamma_eq"].iloc[0]) == pytest.approx((3.0 - 2.4) / (2 * 0.25))


def test_a_tie_goes_to_the_family_of_least_free_bending():
    fs = np.array([0.0, 0.5])
    a = _table(fs, [0.0, 1.0 + 5e-7], [1.0, 1.0], full=2.0)
    b = _table(fs, [0.0, 1.0], [1.0, 1.0], full=2.0)
    out = lowest_over_families({"a": a, "b": b}, {"a": 0.0, "b": 0.1})
    at = out[(out["f"] == 0.5)]
    assert list(at.loc[at["lowest"], "branch"]) == [f"a{SEP}axisymmetric"]
    b2 = _table(fs, [0.0, 1.0 - 2e-6], [1.0, 1.0], full=2.0)      # clearly lower: b wins
    out = lowest_over_families({"a": a, "b": b2}, {"a": 0.0, "b": 0.0})
    at = out[(out["f"] == 0.5)]
    assert list(at.loc[at["lowest"], "branch"]) == [f"b{SEP}axisymmetric"]


def test_the_enveloped_row_is_that_of_the_family_whose_neck_closes():
    """The last lowest state is a's: its enveloped state is kept, even where b's is lower (b's
    neck does not close on a's state); b's curve ends below a's, which is reported."""
    fs = np.array([0.0, 0.2, 0.4, 0.6, 0.8])
    a = _table(fs, 2.0 * fs, [1.0] * 5, full=2.5)
    b = _table(fs[:3], [0.0, 0.1, 0.2], [0.25] * 3, full=2.0)
    out = lowest_over_families({"a": a, "b": b}, {"a": 0.0, "b": 0.0})
    full = out[out["full_wrap"]]
    assert len(full) == 1 and float(full["dE_el"].iloc[0]) == 2.5
    assert float(full["gamma_eq"].iloc[0]) == pytest.approx((2.5 - 1.6) / (2 * 0.2))
    assert out.loc[out["branch"] == f"b{SEP}axisymmetric", "stop"].str.contains(
        "unresolved: lowest curve rises", regex=False).all()


def test_shift_moves_a_family_above_the_other():
    fs = np.array([0.0, 0.5])
    a = _table(fs, [0.0, 1.0], [1.0, 1.0], full=2.0)
    b = _table(fs, [0.0, 0.9], [1.0, 1.0], full=1.9)
    out = lowest_over_families({"a": a, "b": b}, {"a": 0.0, "b": 0.2})
    low = out[out["lowest"]]
    assert set(low["branch"]) == {f"a{SEP}axisymmetric"}
    assert float(low.loc[low["full_wrap"], "dE_el"].iloc[0]) == 2.0


def test_shift_is_k_times_the_difference_of_free_bending():
    from nlp.families3d import reference_shift

    one = reference_shift(0.95, 1.0, ("prolate", "oblate"), 16)
    five = reference_shift(0.95, 5.0, ("prolate", "oblate"), 16)
    assert one["prolate"] == five["prolate"] == 0.0
    assert five["oblate"] == pytest.approx(5.0 * one["oblate"], rel=1e-12)
    assert 0.08 < one["oblate"] < 0.09          # B_free 8.85 oblate against 8.76 prolate
    assert reference_shift(0.95, math.inf, ("prolate", "oblate"), 16) == {"prolate": 0.0}


def test_family_lowest_is_a_case_value_and_others_are_refused():
    case = parse_case(CASE)
    assert [p.family for p in case.sweep()] == ["lowest"]
    bad = {**CASE, "particle": {**CASE["particle"], "family": "biconcave"}}
    with pytest.raises(CaseError, match="particle.family.*lowest"):
        parse_case(bad)


@pytest.fixture(scope="module")
def soft():
    """v = 0.95, k = 1, sigma-bar 1, 16 modes, f_step 0.1: both families, one reference."""
    from nlp.execute3d import compute_profile3d

    case = parse_case(CASE)
    table, _ = compute_profile3d(case, case.sweep()[0])
    return table


def test_a_state_reached_from_both_families_has_one_energy(soft):
    """A vesicle that soft forgets its free family once partly wrapped (docs/findings.md): the
    same state (same gamma_eq) reached from the prolate and from the oblate free shape has the
    same dE_el on the common reference. Without the shift k (B_oblate - B_prolate) = 0.084
    they would differ by that. (Grid rows only: the approach rows beyond f = 0.9 close the
    neck, where the two continuations differ by ~4e-6.)"""
    rows = soft[~soft["full_wrap"] & (soft["f"] > 0) & (soft["f"] <= 0.9 + 1e-9)]
    fam = rows["branch"].str.split(SEP).str[0]
    same = 0
    for _, g in rows.groupby("f"):
        pro, obl = g[fam[g.index] == "prolate"], g[fam[g.index] == "oblate"]
        for _, p in pro.iterrows():
            for _, o in obl.iterrows():
                if abs(p["gamma_eq"] - o["gamma_eq"]) < 1e-4:
                    assert p["dE_el"] == pytest.approx(o["dE_el"], abs=1e-6)
                    same += 1
    assert same >= 5


def test_the_lowest_over_families_is_sound(soft):
    from nlp.elastic3d import ElasticVesicle3D, enveloped_energy
    from nlp.lowest import violations

    assert violations(soft) == []
    assert set(soft["branch"].str.split(SEP).str[0]) == {"prolate", "oblate"}
    assert soft.loc[soft["f"] == 0.0, "lowest"].sum() == 1
    for _, g in soft[~soft["full_wrap"]].groupby("f"):      # ties (SAME) go to the prolate
        assert g.loc[g["lowest"], "dE_el"].min() == pytest.approx(g["dE_el"].min(), abs=1e-6)
        assert g["lowest"].sum() == 1
    full = soft[soft["full_wrap"]]
    assert len(full) == 1
    # the enveloped state is the reference (prolate) free shape: B_free + 2 sigma-bar
    e_full = enveloped_energy(ElasticVesicle3D(0.95, 1.0, "prolate"), 1.0)
    assert float(full["dE_el"].iloc[0]) == pytest.approx(e_full, abs=1e-12)
    last = soft[soft["lowest"] & ~soft["full_wrap"]].sort_values("f").iloc[-1]
    join = (e_full - last["dE_el"]) / (2.0 * (1.0 - last["f"]))
    assert float(full["gamma_eq"].iloc[0]) == pytest.approx(join, rel=1e-12)
    assert math.isfinite(join)


def test_a_state_seeded_in_v_is_the_state_wrapped_from_the_pole():
    """v = 0.9, where the oblate free shape is still convex at its pole: the oblate state at
    f = 0.3 reached by continuation in v from v = 0.95 (seed_by_volume) is the one reached by
    continuation in f from the pole at v = 0.9 (two independent paths, one state)."""
    from nlp.axisym import Numerics3D
    from nlp.elastic3d import ElasticVesicle3D, solve_elastic3d
    from nlp.families3d import seed_by_volume

    numerics = Numerics3D(modes=16)
    seeded = seed_by_volume(0.9, 1.0, 1.0, "oblate", 0.3, numerics)
    st = None
    for f in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3):
        st = solve_elastic3d(ElasticVesicle3D(0.9, 1.0, "oblate"), 1.0, f, numerics=numerics,
                             guess=st)
    assert seeded is not None and seeded.converged and st.converged
    assert seeded.dE_el == pytest.approx(st.dE_el, abs=1e-7)
    assert seeded.gamma_eq == pytest.approx(st.gamma_eq, abs=1e-5)


def test_a_biconcave_family_is_seeded_and_lowest_where_it_is_lower():
    """v = 0.8, k = 1: the oblate free shape is biconcave (not wrapped from its pole), and its
    wrapped states, seeded in v, are part of the profile; the lowest curve over both families
    obeys the invariant of nlp.lowest, and every seeded state has dE_el' = 2 gamma_eq (by a
    central difference of two independent solves)."""
    from nlp.axisym import Numerics3D
    from nlp.elastic3d import ElasticVesicle3D, solve_elastic3d
    from nlp.execute3d import compute_profile3d
    from nlp.families3d import seeded_families, wrapped_families
    from nlp.lowest import violations

    assert wrapped_families(0.8) == ("prolate",) and seeded_families(0.8, 1.0) == ("oblate",)
    assert seeded_families(0.8, math.inf) == ()
    case = parse_case({**CASE, "particle": {**CASE["particle"], "reduced_volume": [0.8]}})
    table, _ = compute_profile3d(case, case.sweep()[0])
    assert violations(table) == []
    seeded = table[table["branch"] == f"oblate{SEP}seeded"]
    assert len(seeded) >= 4 and seeded["converged"].all()
    row = seeded.iloc[len(seeded) // 2]
    part, h = ElasticVesicle3D(0.8, 1.0, "oblate"), 1e-4
    numerics = Numerics3D(modes=16)
    mid = solve_elastic3d(part, 1.0, float(row["f"]), numerics=numerics)
    if not (mid.converged and abs(mid.gamma_eq - row["gamma_eq"]) < 1e-6):
        from nlp.families3d import seed_by_volume

        mid = seed_by_volume(0.8, 1.0, 1.0, "oblate", float(row["f"]), numerics)
    from nlp.families3d import reference_shift

    shift = reference_shift(0.8, 1.0, ("prolate", "oblate"), 16, reference=("prolate",))
    assert mid.dE_el + shift["oblate"] == pytest.approx(row["dE_el"], abs=1e-7)
    up, down = (solve_elastic3d(part, 1.0, float(row["f"]) + d, numerics=numerics, guess=mid)
                for d in (h, -h))
    assert (up.dE_el - down.dE_el) / (2 * h) == pytest.approx(2 * mid.gamma_eq, rel=1e-4,
                                                              abs=1e-5)


@pytest.mark.slow
def test_a_soft_stomatocyte_relaxes_into_the_seeded_face_first_state():
    """v = 0.65, k = 1, sigma-bar 1, 24 modes, f = 0.31: wrapped from its convex pole, the soft
    stomatocyte gives up its invagination (tests/test_stomatocyte.py) and lands on the state
    that seed_by_volume reaches from the v = 0.95 oblate: one whole energy k B_free + dE_el
    (to 1e-7) by two unrelated paths, so the stomatocyte family adds no state of its own
    there (docs/findings.md)."""
    from nlp.axisym import Numerics3D
    from nlp.elastic3d import ElasticVesicle3D, solve_elastic3d
    from nlp.families3d import seed_by_volume

    num = Numerics3D(modes=24)
    seeded = seed_by_volume(0.65, 1.0, 1.0, "oblate", 0.31, num)
    whole = seeded.dE_el + ElasticVesicle3D(0.65, 1.0, "oblate").free_bending(24)
    sto, st = ElasticVesicle3D(0.65, 1.0, "stomatocyte"), None
    for f in (0.06, 0.11, 0.16, 0.21, 0.26, 0.31):
        st = solve_elastic3d(sto, 1.0, f, numerics=num, guess=st)
        assert st.converged
    assert st.dE_el + sto.free_bending(24) == pytest.approx(whole, abs=1e-7)
    assert st.gamma_eq == pytest.approx(seeded.gamma_eq, abs=1e-6)


def test_a_family_that_cannot_be_seeded_is_reported_in_every_stop(monkeypatch):
    """If the continuation in v fails, the table says that the oblate family is not followed
    (its lowest curve may then miss that family's states), instead of dropping it silently."""
    from nlp.execute3d import compute_profile3d

    monkeypatch.setattr("nlp.execute3d.seed_by_volume", lambda *args: None)
    case = parse_case({**CASE, "particle": {**CASE["particle"], "reduced_volume": [0.8]}})
    table, _ = compute_profile3d(case, case.sweep()[0])
    assert set(table["branch"].str.split(SEP).str[0]) == {"prolate"}
    assert table["stop"].str.contains("family oblate not followed: no seeded state",
                                      regex=False).all()
