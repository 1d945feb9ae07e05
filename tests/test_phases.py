"""Tests of nlp.phases on synthetic profile tables with hand-derived answers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from nlp.phases import boundaries, phase_map, same_area, total_energy

PI = math.pi


def grid(f_end: float, h: float = 0.01) -> np.ndarray:
    """Rows h, 2h, ... below f_end, then f_end itself."""
    n = int(math.floor(f_end / h + 1e-9))
    f = np.round(np.arange(1, n + 1) * h, 12)
    f = f[f < f_end - 1e-12]
    return np.r_[f, f_end]


def table(f, g, s, *, branch="symmetric", full=True, lowest=True, converged=True,
          v=0.9, k=1.0, sigma=1.0) -> pd.DataFrame:
    """A profile table with dE_el = pi g and gamma_eq = s; full_wrap on the last row if full."""
    f = np.asarray(f, dtype=float)
    flags = np.zeros(len(f), dtype=bool)
    flags[-1] = full
    return pd.DataFrame({
        "v": v, "k": k, "sigma": sigma, "f": f, "branch": branch, "lowest": lowest,
        "dE_el": PI * np.asarray(g, dtype=float), "gamma_eq": np.asarray(s, dtype=float),
        "asymmetry": 0.0, "tilt_deg": 0.0, "psi_left": 0.0, "psi_right": 0.0,
        "full_wrap": flags, "converged": converged, "residual": 1e-10, "iterations": 5,
        "solve_s": 0.01,
    })


def only(df: pd.DataFrame) -> pd.Series:
    assert len(df) == 1
    return df.iloc[0]


# g = f + 4 f^2 on [0, 0.8]: convex, g' = 1 + 8 f.
def convex(**kw) -> pd.DataFrame:
    f = grid(0.8)
    return table(f, f + 4 * f**2, 1 + 8 * f, **kw)


# g = f + 6 f^2 - 4 f^3 on [0, 0.9]: g' = 1 + 12 f (1 - f) rises to 4 at f = 0.5, then falls to
# g'(0.9) = 2.08. g(0.9) = 2.844; secant to 0.9 from x: 3.16 + 2.4 x - 4 x^2, max 3.52 at x = 0.3.
def barrier(**kw) -> pd.DataFrame:
    f = grid(0.9)
    return table(f, f + 6 * f**2 - 4 * f**3, 1 + 12 * f * (1 - f), **kw)


def barrier_partial_f(gamma: float) -> float:
    """Rising root of 1 + 12 f - 12 f^2 = gamma."""
    return 0.5 - math.sqrt(144 - 48 * (gamma - 1)) / 24


def kink(a: float, b: float, fk: float = 0.455, f_full: float = 0.8) -> pd.DataFrame:
    """g = a f up to fk, then slope b; fk lies between rows."""
    f = grid(f_full)
    g = np.where(f < fk, a * f, a * fk + b * (f - fk))
    return table(f, g, np.where(f < fk, a, b))


def rigid_circle(sigma: float, f_full: float) -> pd.DataFrame:
    """docs/model.md §4: dE_el = 8 sqrt(2 sigma) sin^2(pi f/4) + pi f + sigma (pi f - sin pi f)."""
    f = grid(f_full)
    de = 8 * math.sqrt(2 * sigma) * np.sin(PI * f / 4) ** 2 + PI * f + sigma * (PI * f
                                                                               - np.sin(PI * f))
    s = 2 * math.sqrt(2 * sigma) * np.sin(PI * f / 2) + 1 + sigma * (1 - np.cos(PI * f))
    return table(f, de / PI, s, branch="symmetric", v=1.0, k=math.inf, sigma=sigma)


# ---------------------------------------------------------------- boundaries


def test_convex_profile_boundaries():
    b = only(boundaries(convex()))
    assert b.f_full == 0.8 and b.complete
    assert b.gamma_pw_onset == pytest.approx(1.0, abs=1e-12)  # g' linear: extrapolation exact
    assert b.gamma_fw_metastable == pytest.approx(7.4, abs=1e-12)
    assert b.gamma_fw_stable == pytest.approx(7.4, abs=1e-12)  # convex: hull ends with g'(f_full)
    assert b.gamma_fw_only == pytest.approx(7.4, abs=1e-12)
    assert math.isnan(b.gamma_perpendicular) and math.isnan(b.f_reorient)


def test_barrier_profile_boundaries():
    b = only(boundaries(barrier()))
    # linear extrapolation of g' = 1 + 12 f - 12 f^2 from f1, f2 gives 1 + 12 f1 f2
    assert b.gamma_pw_onset == pytest.approx(1 + 12 * 0.01 * 0.02, abs=1e-12)
    assert b.gamma_fw_metastable == pytest.approx(2.08, abs=1e-12)
    assert b.gamma_fw_stable == pytest.approx(3.52, abs=1e-12)
    assert b.gamma_fw_only == pytest.approx(4.0, abs=1e-12)


def test_a_steep_last_segment_raises_fw_only_to_its_secant():
    """A full row whose gamma_eq is the last state's (an axisymmetric neck closing between
    the last state and f = 1): the rows' slopes alone would put gamma_fw_only (4) below
    gamma_fw_stable (20), impossible; the secant shows the steep rise (mean value theorem)."""
    f = grid(0.96, 0.04)
    g, s = f + 6 * f**2 - 4 * f**3, 1 + 12 * f * (1 - f)
    f, g, s = np.r_[f, 1.0], np.r_[g, g[-1] + 0.04 * 20.0], np.r_[s, s[-1]]
    t = table(f, g, s)
    t.loc[t.index[-1], "branch"] = "enveloped"      # as continuation3d.for_phases marks it
    b = only(boundaries(t))
    assert b.gamma_fw_stable == pytest.approx(20.0, rel=1e-9)
    assert b.gamma_fw_only == pytest.approx(20.0, rel=1e-9)
    assert b.gamma_fw_only >= b.gamma_fw_stable


def test_barrier_hull_between_rows():
    # rows at odd hundredths (h = 0.02): the hull contact x = 0.3 lies between rows 0.29 and
    # 0.31, whose secants are only 3.16 + 2.4 x - 4 x^2 = 3.5196. The Hermite cubic through
    # exact values and slopes reproduces the cubic g, so the refined hull gives 3.52 up to
    # the sampling error g'' (h/32)^2 / (2 * 0.6) ~ 2e-6.
    f = np.r_[np.round(np.arange(1, 90, 2) * 0.01, 12), 0.9]
    profiles = table(f, f + 6 * f**2 - 4 * f**3, 1 + 12 * f * (1 - f))
    b = only(boundaries(profiles))
    assert b.gamma_fw_stable == pytest.approx(3.52, abs=1e-5)
    # phase_map's partial energies (Hermite at the slope zero) switch stable states there too;
    # a linear interpolation of dE_el would be 2.4e-4 too high at x = 0.3 and flip the first.
    pm = phase_map(profiles, [3.5198, 3.5202])
    assert list(pm.phase) == ["partial+full", "full+partial"]


def test_concave_kink_boundaries():
    # g = 3 f, then slope 1 from 0.455; g(0.8) = 1.71; hull from (0, 0): 1.71 / 0.8
    b = only(boundaries(kink(3.0, 1.0)))
    assert b.gamma_pw_onset == pytest.approx(3.0)
    assert b.gamma_fw_metastable == pytest.approx(1.0)
    assert b.gamma_fw_stable == pytest.approx(1.71 / 0.8, abs=1e-12)
    assert b.gamma_fw_only == pytest.approx(3.0)


def test_convex_kink_boundaries():
    b = only(boundaries(kink(1.0, 3.0)))
    assert b.gamma_pw_onset == pytest.approx(1.0)
    assert b.gamma_fw_metastable == pytest.approx(3.0)
    assert b.gamma_fw_stable == pytest.approx(3.0, abs=1e-12)
    assert b.gamma_fw_only == pytest.approx(3.0)


@pytest.mark.parametrize("sigma, f_full, gamma_full",
                         [(1.0, 0.855025, 5.653465), (2.0, 0.884622, 8.804534)])
def test_rigid_circle_closed_form(sigma, f_full, gamma_full):
    b = only(boundaries(rigid_circle(sigma, f_full)))
    assert b.f_full == f_full
    # g'(f) = 1 + sqrt(2 sigma) pi f + sigma pi^2 f^2 / 2 - sqrt(2 sigma) pi^3 f^3 / 24 + ...;
    # the line through f1 = 0.01, f2 = 0.02 meets f = 0 at
    # 1 - sigma pi^2 f1 f2 / 2 + sqrt(2 sigma) pi^3 f1 f2 (f1 + f2) / 24 (+ ~6e-7 sigma).
    f1, f2 = 0.01, 0.02
    expected = (1 - sigma * PI**2 * f1 * f2 / 2
                + math.sqrt(2 * sigma) * PI**3 * f1 * f2 * (f1 + f2) / 24)
    assert b.gamma_pw_onset == pytest.approx(expected, abs=5e-6)
    assert abs(b.gamma_pw_onset - 1.0) < 2.5e-3  # ~1e-3 sigma at f-step 0.01
    assert b.gamma_fw_metastable == pytest.approx(gamma_full, abs=1e-4)
    assert b.gamma_fw_only == pytest.approx(gamma_full, abs=1e-4)
    assert b.gamma_fw_stable == pytest.approx(gamma_full, abs=1e-4)  # g convex


def test_rigid_circle_phases_and_contact_angle():
    sigma, f_full, gamma_full = 1.0, 0.855025, 5.653465
    profiles = rigid_circle(sigma, f_full)
    gammas = np.linspace(0.0, 12.0, 241)
    pm = phase_map(profiles, gammas)
    assert not pm.phase.str.contains(r"\+").any()  # no coexistence
    assert (pm.phase[pm.gamma < 0.99] == "no").all()
    assert (pm.phase[(pm.gamma > 1.01) & (pm.gamma < gamma_full - 0.01)] == "partial").all()
    assert (pm.phase[pm.gamma > gamma_full + 0.01] == "full").all()
    assert (pm.stable_f[pm.gamma > gamma_full + 0.01] == f_full).all()
    # partial: contact angle psi0 = pi f = arccos[1 - (1 - sqrt(gamma))^2/sigma] (docs/model.md §4)
    gammas = np.array([2.0, 3.0, 4.0, 5.0])
    pm = phase_map(profiles, gammas)
    psi0 = np.arccos(1 - (1 - np.sqrt(gammas)) ** 2 / sigma)
    np.testing.assert_allclose(pm.stable_f, psi0 / PI, atol=1e-4)


def test_rigid_rod_reorientation():
    # parallel g = f + 3 f^2 (g' = 1 + 6 f), rows 0.01..0.70; perpendicular
    # g = 0.785 - 0.5 f + 3 f^2 (g' = -0.5 + 6 f), rows 0.30..0.80, full at 0.8.
    # Their difference 1.5 f - 0.785 vanishes at f = 0.785 / 1.5.
    f_par, f_perp = grid(0.70), grid(0.80)[29:]
    assert f_perp[0] == 0.3
    par = table(f_par, f_par + 3 * f_par**2, 1 + 6 * f_par, branch="parallel", full=False,
                v=0.8, k=math.inf, sigma=2.0)
    perp = table(f_perp, 0.785 - 0.5 * f_perp + 3 * f_perp**2, -0.5 + 6 * f_perp,
                 branch="perpendicular", v=0.8, k=math.inf, sigma=2.0)
    f_cross = 0.785 / 1.5
    par["lowest"] = par.f < f_cross
    perp["lowest"] = perp.f > f_cross
    rod = pd.concat([par, perp], ignore_index=True)
    b = only(boundaries(rod))
    assert b.f_reorient == pytest.approx(f_cross, abs=1e-12)  # D linear: interpolation exact
    assert b.gamma_perpendicular == pytest.approx(1 + 6 * f_cross, abs=1e-12)  # 4.14
    assert b.f_full == 0.8
    assert b.gamma_fw_metastable == pytest.approx(4.3, abs=1e-12)
    assert b.gamma_fw_only == pytest.approx(4.3, abs=1e-12)
    # secants to f = 0.8 stay below 3.6; the hull ends with g'(0.8)
    assert b.gamma_fw_stable == pytest.approx(4.3, abs=1e-12)
    # gamma = 4.2: dE falls past the reorientation to the perpendicular partial state
    # -0.5 + 6 f = 4.2, i.e. f = 4.7 / 6
    pm = only(phase_map(rod, [4.2]))
    assert pm.phase == "partial" and pm.stable_f == pytest.approx(4.7 / 6, abs=1e-12)

    # branches without common rows: midpoint of the last-parallel / first-perpendicular rows
    split = rod[(rod.branch == "parallel") & (rod.f <= 0.52)
                | (rod.branch == "perpendicular") & (rod.f >= 0.53)]
    b = only(boundaries(split))
    assert b.f_reorient == pytest.approx(0.525, abs=1e-12)
    assert b.gamma_perpendicular == pytest.approx(1 + 6 * 0.52, abs=1e-12)


def test_no_reorientation_gives_nan():
    f = grid(0.8)
    rod = table(f, f + 4 * f**2, 1 + 8 * f, branch="parallel", k=math.inf)
    b = only(boundaries(rod))
    assert math.isnan(b.f_reorient) and math.isnan(b.gamma_perpendicular)


def test_unconverged_rows_are_ignored():
    clean = convex()
    junk = convex()
    junk["converged"] = False
    junk["dE_el"] -= 100.0
    junk["gamma_eq"] += 100.0
    extra = table([0.005, 0.5, 0.555], [-1.0, -1.0, -1.0], [50.0, 50.0, 50.0], converged=False)
    extra["full_wrap"] = True
    b_clean = boundaries(clean)
    b_dirty = boundaries(pd.concat([junk, clean, extra], ignore_index=True))
    pd.testing.assert_frame_equal(b_clean, b_dirty)
    gammas = [0.5, 3.0, 8.0]
    pd.testing.assert_frame_equal(phase_map(clean, gammas),
                                  phase_map(pd.concat([extra, clean, junk]), gammas))


def test_nan_v_is_a_group():
    profiles = pd.concat([convex(v=math.nan), barrier(v=0.9)], ignore_index=True)
    b = boundaries(profiles)
    assert len(b) == 2
    no_area = only(b[b.v.isna()])
    assert no_area.gamma_fw_only == pytest.approx(7.4)
    assert only(b[b.v == 0.9]).gamma_fw_only == pytest.approx(4.0)
    pm = phase_map(profiles, [3.0])
    assert only(pm[pm.v.isna()]).phase == "partial"
    assert only(pm[pm.v == 0.9]).phase == "partial+full"
    assert set(total_energy(profiles, [3.0]).v.isna()) == {True, False}


def test_incomplete_profile():
    f = grid(0.6)
    profiles = table(f, f + 4 * f**2, 1 + 8 * f, full=False)
    b = only(boundaries(profiles))
    assert not b.complete and b.f_end == 0.6
    assert b.gamma_pw_onset == pytest.approx(1.0)
    for col in ["f_full", "gamma_fw_metastable", "gamma_fw_stable", "gamma_fw_only"]:
        assert math.isnan(b[col])
    pm = phase_map(profiles, [3.0, 8.0])
    assert list(pm.phase) == ["partial?", "full?"]
    assert pm.stable_f.iloc[0] == pytest.approx(0.25, abs=1e-12)
    assert pm.stable_f.iloc[1] == 0.6


def test_missing_column_raises():
    with pytest.raises(ValueError, match="gamma_eq"):
        boundaries(convex().drop(columns="gamma_eq"))


# ---------------------------------------------------------------- phase_map


def test_convex_profile_phases():
    pm = phase_map(convex(), [0.5, 3.0, 8.0])
    assert list(pm.phase) == ["no", "partial", "full"]
    np.testing.assert_allclose(pm.stable_f, [0.0, 0.25, 0.8], atol=1e-12)  # 1 + 8 f = 3
    assert pm.metastable_f.isna().all()


@pytest.mark.parametrize("gamma, phase, stable, meta", [
    (0.5, "no", 0.0, None),
    (1.5, "partial", barrier_partial_f(1.5), None),
    (2.07, "partial", barrier_partial_f(2.07), None),
    (2.09, "partial+full", barrier_partial_f(2.09), 0.9),
    (3.0, "partial+full", barrier_partial_f(3.0), 0.9),
    (3.515, "partial+full", barrier_partial_f(3.515), 0.9),
    (3.525, "full+partial", 0.9, barrier_partial_f(3.525)),
    (3.8, "full+partial", 0.9, barrier_partial_f(3.8)),
    (3.99, "full+partial", 0.9, barrier_partial_f(3.99)),
    (4.01, "full", 0.9, None),
])
def test_barrier_phases(gamma, phase, stable, meta):
    # partial f: zero of g' - gamma interpolated linearly between rows; the interpolated g' is
    # off by at most h^2 max|g'''| / 8 = 3e-4, so f by 3e-4 / g''(f) with g'' = 12 - 24 f > 0.
    tol = 3e-4 / (12 - 24 * barrier_partial_f(gamma)) if 1 < gamma < 4 else 1e-12
    pm = only(phase_map(barrier(), [gamma]))
    assert pm.phase == phase
    assert pm.stable_f == pytest.approx(stable, abs=tol)
    if meta is None:
        assert math.isnan(pm.metastable_f)
    else:
        assert pm.metastable_f == pytest.approx(meta, abs=tol)


@pytest.mark.parametrize("gamma, phase, stable, meta", [
    (0.5, "no", 0.0, math.nan),
    (1.5, "no+full", 0.0, 0.8),    # full: 1.71 - 0.8 gamma > 0
    (2.5, "full+no", 0.8, 0.0),    # gamma > 1.71 / 0.8
    (3.5, "full", 0.8, math.nan),
])
def test_concave_kink_phases(gamma, phase, stable, meta):
    pm = only(phase_map(kink(3.0, 1.0), [gamma]))
    assert (pm.phase, pm.stable_f) == (phase, stable)
    assert pm.metastable_f == meta or (math.isnan(meta) and math.isnan(pm.metastable_f))


def test_convex_kink_phases():
    pm = phase_map(kink(1.0, 3.0), [0.5, 2.0, 3.5])
    assert list(pm.phase) == ["no", "partial", "full"]
    # g' jumps 1 -> 3 between rows 0.45 and 0.46: gamma = 2 sits halfway
    np.testing.assert_allclose(pm.stable_f, [0.0, 0.455, 0.8], atol=1e-12)


# ---------------------------------------------------------------- total_energy


def test_total_energy_barrier():
    profiles = barrier()
    te = total_energy(profiles, [0.5, 3.0])
    f = grid(0.9)
    assert len(te) == 2 * (len(f) + 1)
    at3 = te[te.gamma == 3.0]
    np.testing.assert_allclose(at3.f, np.r_[0.0, f])
    np.testing.assert_allclose(at3.dE, PI * (np.r_[0.0, f + 6 * f**2 - 4 * f**3] - 3.0
                                             * np.r_[0.0, f]), atol=1e-12)
    # minima: partial at 0.21132 (nearest row 0.21) and full at 0.9
    np.testing.assert_allclose(at3.f[at3.local_min], [0.21, 0.9])
    at05 = te[te.gamma == 0.5]
    assert list(at05.f[at05.local_min]) == [0.0]


# ---------------------------------------------------------------- same_area


def test_same_area_mapping():
    b = pd.DataFrame({"v": [0.8, math.nan], "k": math.inf, "sigma": [2.0, 2.0],
                      "f_full": [0.9, 0.9], "gamma_pw_onset": [1.0, 1.0],
                      "gamma_fw_only": [15.34, 15.34]})
    before = b.copy()
    m = same_area(b)
    np.testing.assert_allclose(m.gamma_fw_only, [12.272, 15.34])
    np.testing.assert_allclose(m.sigma, [1.6, 2.0])
    np.testing.assert_allclose(m.gamma_pw_onset, [0.8, 1.0])
    np.testing.assert_allclose(m.f_full, [0.9, 0.9])
    pd.testing.assert_frame_equal(b, before)
