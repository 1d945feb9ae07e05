"""The lowest curve's invariant: continuous, and dΔE_el/df = π gamma_eq along each curve."""

import glob
import math

import numpy as np
import pandas as pd
import pytest

from nlp.lowest import check_table, violations


def circle_energy(f, s):
    """ΔE_el of the rigid circle in closed form (docs/model.md §4) and gamma_eq = its slope/π."""
    e = 8 * math.sqrt(2 * s) * np.sin(np.pi * f / 4) ** 2 + np.pi * f + s * (np.pi * f
                                                                             - np.sin(np.pi * f))
    de = (8 * math.sqrt(2 * s) * 2 * np.sin(np.pi * f / 4) * np.cos(np.pi * f / 4) * np.pi / 4
          + np.pi + s * np.pi * (1 - np.cos(np.pi * f)))
    return e, de / np.pi


def _table(f, e, gamma, branch="symmetric", piece=0):
    return pd.DataFrame({"v": 0.8, "k": 1.0, "sigma": 1.0, "f": f, "branch": branch,
                         "piece": piece, "dE_el": e, "gamma_eq": gamma, "converged": True,
                         "full_wrap": False})


@pytest.fixture()
def circle():
    f = 0.01 + 0.02 * np.arange(40)
    return _table(f, *circle_energy(f, 1.0))


def test_a_smooth_curve_has_no_violation(circle):
    assert violations(circle) == []


def test_two_crossing_curves_have_no_violation():
    f = 0.01 + 0.02 * np.arange(40)
    e1, g1 = circle_energy(f, 1.0)
    e2, g2 = e1 - 0.5 + 1.0 * f * np.pi, g1 + 1.0        # crosses e1 at f ~ 0.16
    t = pd.concat([_table(f, e1, g1), _table(f, e2, g2, "symmetric-tip")])
    assert violations(t) == []


def test_a_drop_is_found_where_a_lower_curve_starts(circle):
    """A lower curve that appears only at f = 0.51 means it was missed before."""
    f = circle["f"].to_numpy()
    late = f > 0.5
    lower = _table(f[late], circle["dE_el"][late] - 0.3, circle["gamma_eq"][late], "tip")
    found = violations(pd.concat([circle, lower]))
    assert [v.kind for v in found] == ["drop"]
    assert found[0].f_lo == pytest.approx(0.49) and found[0].excess < -0.29


def test_a_rise_is_found_where_the_lowest_curve_ends(circle):
    """A curve that ends while it is the lowest, with only a higher one beyond."""
    f = circle["f"].to_numpy()
    low = circle[f < 0.5].assign(dE_el=lambda d: d["dE_el"] - 0.3, branch="tip")
    found = violations(pd.concat([circle, low]))
    assert [v.kind for v in found] == ["rise"]


def test_a_gap_is_found(circle):
    found = violations(circle.drop(index=[10, 11, 12]))
    assert [v.kind for v in found] == ["gap"]


def test_one_curve_that_jumps_is_a_violation(circle):
    """Within one curve a jump is no crossing: it must be reported too."""
    t = circle.copy()
    t.loc[t["f"] > 0.5, "dE_el"] -= 0.05
    assert [v.kind for v in violations(t)] == ["drop"]


#: The largest step violation a committed profile may keep (kappa2/a), and only when its run
#: reported it as unresolved: the lost tip-down state left drops of 0.26-1.97.
COMMITTED_EXCESS_MAX = 0.01


@pytest.mark.parametrize("path", sorted(glob.glob("results/*/profiles.csv")))
def test_committed_results_have_sound_lowest_curves(path):
    """Every committed profile: no drop, rise or gap in its lowest curve, except small ones
    that the run itself reported (``unresolved`` in the stops of summary.csv): nothing silent.
    A larger rise is allowed only where the lowest branch ended because it was no longer
    resolved (its neck or its sine tail: a resolution limit the run reports, not a state it
    lost; the closing neck of the oblate-like vesicle at v = 0.65, docs/axisymmetric.md)."""
    found = check_table(pd.read_csv(path))
    summary = pd.read_csv(path.replace("profiles.csv", "summary.csv"))
    for (v, k, sigma), viol in found:
        stops = summary[np.isclose(summary["k"], k) & np.isclose(summary["sigma"], sigma)
                        & (np.isclose(summary["v"], v) | (summary["v"].isna() & np.isnan(v)))]
        assert stops["stop"].str.contains(viol.describe(), regex=False).any(), \
            f"v={v} k={k} sigma={sigma}: {viol.describe()} not reported"
        ended = stops[np.isclose(stops["f_max"], viol.f_lo)
                      & stops["stop"].str.contains(r"unresolved (?:at|beyond) f =")]
        if viol.kind == "rise" and len(ended):
            continue
        assert abs(viol.excess) < COMMITTED_EXCESS_MAX, viol.describe()


@pytest.mark.parametrize("path", sorted(glob.glob("results/*/phases.csv")))
def test_committed_phases_at_zero_adhesion_are_no_wrapping(path):
    """Without adhesion nothing is wrapped; and no onset of wrapping is negative."""
    ph = pd.read_csv(path)
    assert (ph.loc[ph["gamma"] == 0, "phase"] == "no").all()
    b = pd.read_csv(path.replace("phases.csv", "boundaries.csv"))
    assert (b["gamma_pw_onset"].dropna() >= 0).all()


@pytest.mark.parametrize("path", sorted(glob.glob("results/*/boundaries.csv")))
def test_committed_boundaries_are_ordered(path):
    """Full wrapping the only minimum implies it is the lowest, which implies it is a local
    minimum: gamma_fw_metastable <= gamma_fw_stable <= gamma_fw_only in every complete row."""
    b = pd.read_csv(path)
    b = b[b["complete"].astype(bool)]
    tol = 1e-9 * np.maximum(1.0, b["gamma_fw_only"].abs())
    bad = b[(b["gamma_fw_stable"] > b["gamma_fw_only"] + tol)
            | (b["gamma_fw_metastable"] > b["gamma_fw_stable"] + tol)]
    assert bad.empty, bad[["v", "k", "sigma", "gamma_fw_metastable", "gamma_fw_stable",
                           "gamma_fw_only"]].to_string()


def test_a_spurious_partial_minimum_at_zero_adhesion_is_no_state():
    """A profile whose energy dips by noise below its start (slope < 0 at small f) has an
    interior minimum of dE_el; at gamma = 0 that is no wrapped state."""
    from nlp.phases import phase_map

    f = np.r_[0.0, 0.02 * np.arange(1, 30)]
    e = 1e-4 * np.sin(8 * f) ** 2 + 5 * f**3
    gamma = np.gradient(e, f) / np.pi
    t = _table(f, e, gamma).assign(lowest=True, full_wrap=lambda d: d["f"] == f[-1])
    ph = phase_map(t, [0.0, 1e-3])
    assert ph["phase"].iloc[0] == "no"
