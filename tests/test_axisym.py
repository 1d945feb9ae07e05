"""Axisymmetric (3D) wrapping of rigid particles of revolution (nlp/axisym.py).

References: the rigid sphere of Deserno, PRE 69, 031903 (2004), in this tool's units (energy
pi kappa2, gamma-bar = his w~, sigma-bar = 2 x his sigma~): cap bending 8 f and tension
2 sigma-bar f^2, onset at gamma-bar = 4, enveloped state 8 + 2 sigma-bar, and at sigma-bar = 2
the published transitions 6.141983 (full wrapping as stable as partial), 7.46410 (= 4 + 2 sqrt 3,
full wrapping the only state) and 2.738 (the enveloped state metastable down to it).
"""

import math

import numpy as np
import pytest
from numpy.polynomial import legendre

from nlp import phases
from nlp.axisym import (
    GEOMETRY,
    SHAPE_MODES3D,
    Numerics3D,
    Particle3D,
    bessel_k,
    cap_energy,
    meridian,
    solve_state3d,
    tail_coefficient,
)
from nlp.continuation3d import energy_profile3d, for_phases, transitions3d
from nlp.shapes3d import spheroid_scale, vesicle_free_shape
from nlp.tables import COLUMNS, TIMING_COLUMNS

SPHERE = Particle3D()
DESERNO = {"fw_stable": 6.141983, "fw_only": 7.46410, "fw_metastable": 2.738}


def gauss(n, a, b, per_panel=40):
    """Composite Gauss-Legendre rule of about n nodes on [a, b]."""
    panels = max(1, n // per_panel)
    x, w = legendre.leggauss(per_panel)
    edges = np.linspace(a, b, panels + 1)
    h = np.diff(edges)[:, None] / 2
    nodes = (edges[:-1, None] + h * (x[None, :] + 1)).ravel()
    return nodes, (h * w[None, :]).ravel()


# ----------------------------------------------------------------------------- building blocks

def test_bessel_k_matches_tabulated_values():
    # Abramowitz & Stegun, Table 9.8
    assert bessel_k(0, 1.0) == pytest.approx(0.4210244382, rel=1e-9)
    assert bessel_k(1, 1.0) == pytest.approx(0.6019072302, rel=1e-9)
    assert bessel_k(0, 10.0) == pytest.approx(1.778006232e-5, rel=1e-8)
    assert bessel_k(1, 0.1) == pytest.approx(9.853844780, rel=1e-8)


def test_far_field_energy_is_the_linear_tail_integrated():
    """beta^2 x K0/K1 against the linearised energy int [(lap h)^2 + h'^2 / lambda^2] r dr of
    h' = -beta K1(r/lambda) / K1(x), integrated numerically from R = x lambda to infinity."""
    lam, x0, beta = 0.7, 2.5, 0.03
    r, w = gauss(400, x0 * lam, x0 * lam + 40 * lam)
    k0 = np.array([bessel_k(0, t / lam) for t in r])
    k1 = np.array([bessel_k(1, t / lam) for t in r])
    scale = -beta / bessel_k(1, x0)
    slope = scale * k1                          # h'
    lap = -scale * k0 / lam                     # h'' + h'/r = (1/r)(r h')' for K1(r/lam)
    energy = np.dot(w, (lap ** 2 + slope ** 2 / lam ** 2) * r)
    assert energy == pytest.approx(beta ** 2 * tail_coefficient(x0), rel=1e-8)


@pytest.mark.parametrize("q", [1 / 3, 0.5, 2.0, 3.0])
def test_spheroid_area_is_four_pi(q):
    """Closed-form spheroid area (b, b, qb) with b from spheroid_scale."""
    b = spheroid_scale(q)
    if q < 1:
        e = math.sqrt(1 - q * q)
        area = 2 * math.pi * b * b * (1 + q * q / e * math.atanh(e))
    else:
        e = math.sqrt(1 - 1 / (q * q))
        area = 2 * math.pi * b * b * (1 + q / e * math.asin(e))
    assert area == pytest.approx(4 * math.pi, rel=1e-12)


# ----------------------------------------------------------------------------- the sphere

@pytest.mark.parametrize("f", [0.1, 0.4, 0.8])
@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_sphere_cap_is_exact(f, sigma):
    st = solve_state3d(SPHERE, sigma, f)
    assert st.converged and st.residual < 1e-8
    assert st.parts["cap_bending"] == pytest.approx(8 * f, rel=1e-12)
    assert st.parts["cap_tension"] == pytest.approx(2 * sigma * f * f, rel=1e-12)
    assert sum(st.parts.values()) == pytest.approx(st.dE_el, abs=1e-12)
    assert cap_energy(SPHERE, sigma, f) == pytest.approx(8 * f + 2 * sigma * f * f, rel=1e-12)
    assert st.psi_edge == pytest.approx(math.acos(1 - 2 * f), rel=1e-10)
    assert st.penetration == 0.0


def linear_free_energy(f, sigma):
    """Energy of the free membrane in linear theory (small slope alpha at the edge r0 =
    sin alpha): the decaying K0 solution outside r0, alpha^2 x K0(x)/K1(x), x = r0 / lambda."""
    alpha = math.acos(1 - 2 * f)
    x = math.sin(alpha) / math.sqrt(2 / sigma)
    return alpha ** 2 * tail_coefficient(x)


ONSET = Numerics3D(modes=40, grading=5.0)


@pytest.mark.parametrize("sigma", [0.5, 2.0, 8.0])
def test_small_wrapping_is_the_linear_far_field(sigma):
    """At small f the free membrane (outer segment + far field) is the linear K0 solution up to
    O(alpha^2) = O(f): within 0.5 % at f = 0.001 ... 0.004."""
    for f in (0.001, 0.002, 0.004):
        st = solve_state3d(SPHERE, sigma, f, numerics=ONSET)
        assert st.converged and st.resolved
        free = st.parts["outer_bending"] + st.parts["outer_tension"] + st.parts["far_field"]
        assert free == pytest.approx(linear_free_energy(f, sigma), rel=5e-3)


@pytest.mark.parametrize("sigma", [0.5, 2.0, 8.0])
def test_onset_of_wrapping_at_gamma_4(sigma):
    """gamma_eq -> 4 as f -> 0 for every tension: gamma_eq minus the cap tension's 2 sigma f
    and minus the linear free membrane's (1/2) dE/df (which carries the f ln f term),
    extrapolated linearly from f = 0.002, 0.004 to f = 0."""
    fs = (0.002, 0.004)
    rest = []
    for f in fs:
        st = solve_state3d(SPHERE, sigma, f, numerics=ONSET)
        assert st.converged and st.resolved
        h = 1e-6
        lin = (linear_free_energy(f + h, sigma) - linear_free_energy(f - h, sigma)) / (4 * h)
        rest.append(st.gamma_eq - 2 * sigma * f - lin)
    g0 = rest[0] - fs[0] * (rest[1] - rest[0]) / (fs[1] - fs[0])
    assert g0 == pytest.approx(4.0, rel=1e-3)


def test_enveloped_state_energy():
    for sigma in (0.5, 2.0, 8.0):
        assert cap_energy(SPHERE, sigma, 1.0) == pytest.approx(8 + 2 * sigma, rel=1e-12)


@pytest.mark.parametrize(("particle", "f"), [(SPHERE, 0.3), (SPHERE, 0.8),
                                              (Particle3D(2.0), 0.4), (Particle3D(0.5), 0.2)])
def test_gamma_eq_is_half_the_energy_slope(particle, f):
    h = 1e-4
    lo, mid, hi = (solve_state3d(particle, 2.0, f + d) for d in (-h, 0.0, h))
    assert lo.converged and mid.converged and hi.converged
    slope = (hi.dE_el - lo.dE_el) / (2 * h)
    assert mid.gamma_eq == pytest.approx(slope / 2, rel=1e-6)


def test_transitions_at_sigma_2_modes_20():
    """Deserno's three values to 1e-3 even at 20 modes (40 and 80 in the slow test)."""
    tr = transitions3d(SPHERE, 2.0, modes=20)
    for key, ref in DESERNO.items():
        assert tr[key] == pytest.approx(ref, rel=1e-3), key


def test_profile_to_full_wrapping():
    prof = energy_profile3d(SPHERE, 2.0, f_step=0.05)
    tab = prof.table
    assert list(tab.columns) == [*COLUMNS, *TIMING_COLUMNS, "stop", "geometry"]
    assert (tab["piece"] == 0).all() and (tab["solve_s"] >= 0).all()
    assert (tab["geometry"] == GEOMETRY).all()
    assert tab["converged"].all() and (tab["residual"] < 1e-8).all()
    full = tab[tab["full_wrap"]]
    assert len(full) == 1 and full["f"].iloc[0] == 1.0
    assert full["dE_el"].iloc[0] == pytest.approx(12.0, rel=1e-12)
    rows = tab[~tab["full_wrap"]]
    last = rows.sort_values("f").iloc[-1]        # the enveloped row: the straight join's slope
    assert full["gamma_eq"].iloc[0] == pytest.approx(
        (12.0 - last["dE_el"]) / (2.0 * (1.0 - last["f"])), rel=1e-12)
    assert rows["f"].max() >= 0.95
    assert (rows["asymmetry"] == 0).all() and (rows["tilt_deg"] == 0).all()
    assert np.allclose(rows["psi_left"], -rows["psi_right"])
    # beyond the grid (0.01, 0.06, ..., 0.96), halvings of the gap to f = 1 while resolved
    extra = rows.loc[rows["f"] > 0.96 + 1e-9, "f"].to_numpy()
    assert len(extra) >= 1 and np.allclose(extra, 1.0 - 0.04 / 2.0 ** np.arange(1, len(extra) + 1))
    rows = rows[rows["f"] <= 0.96 + 1e-9]
    # dE_el' = 2 gamma_eq between rows: Simpson's rule on each pair of steps
    f, e, g = (rows[c].to_numpy() for c in ("f", "dE_el", "gamma_eq"))
    h = np.diff(f)[0]
    assert np.allclose(np.diff(f), h)
    simpson = h / 3 * (2 * g[:-2] + 8 * g[1:-1] + 2 * g[2:])
    assert np.allclose(e[2:] - e[:-2], simpson, atol=2e-3)
    assert set(tab["branch"]) == {"axisymmetric"}          # one solution at sigma-bar = 2
    # the 2D phase reader on the converted table: full wrapping as stable as partial
    bound = phases.boundaries(for_phases(tab)).iloc[0]
    assert bound["complete"] and bound["f_full"] == 1.0
    assert bound["gamma_fw_stable"] == pytest.approx(DESERNO["fw_stable"], rel=1e-3)


def test_bad_input_is_one_clear_line():
    with pytest.raises(ValueError, match="zero tension"):
        solve_state3d(SPHERE, 0.0, 0.3)
    with pytest.raises(ValueError, match="sigma"):
        solve_state3d(SPHERE, -1.0, 0.3)
    with pytest.raises(ValueError, match="wrapping degree"):
        solve_state3d(SPHERE, 1.0, 1.0)
    with pytest.raises(ValueError, match="aspect_ratio"):
        Particle3D(0.0)
    with pytest.raises(ValueError, match="far"):
        Numerics3D(far=0.0)


# ----------------------------------------------------------------------------- spheroids

def spheroid_cap_by_height(q, f, n=4000):
    """Cap bending int (c1 + c2)^2 r ds and area / 2 pi of the spheroid r(z) = b sqrt(1 -
    z^2/c^2), c = q b, from its lower pole, by quadrature in the height (a parametrisation
    independent of the solver's polar angle); the cap ends where its area is 4 pi f."""
    b = spheroid_scale(q)
    c = q * b

    def integrals(z_top):
        # substitute z = -c cos(t) to remove the pole's square-root singularity in r(z)
        t, w = gauss(n, 0.0, math.acos(-z_top / c))
        z = -c * np.cos(t)
        dz = c * np.sin(t)
        r = b * np.sqrt(1 - (z / c) ** 2)
        rp = -b * z / (c * c) / np.sqrt(1 - (z / c) ** 2)            # dr/dz
        rpp = -b / (c * c) / (1 - (z / c) ** 2) ** 1.5               # d2r/dz2
        root = np.sqrt(1 + rp ** 2)
        c1 = -rpp / root ** 3
        c2 = 1 / (r * root)
        bend = np.dot(w, (c1 + c2) ** 2 * r * root * dz)
        area = np.dot(w, r * root * dz)
        return bend, area

    lo, hi = -c, c
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if integrals(mid)[1] < 2 * f else (lo, mid)
    return integrals((lo + hi) / 2)[0]


@pytest.mark.parametrize("q", [1 / 3, 0.5, 2.0, 3.0])
@pytest.mark.parametrize("f", [0.2, 0.6])
def test_spheroid_cap_bending_matches_quadrature_in_height(q, f):
    st = solve_state3d(Particle3D(q), 2.0, f)
    ref = spheroid_cap_by_height(q, f)
    assert st.parts["cap_bending"] == pytest.approx(ref, rel=1e-6)
    assert cap_energy(Particle3D(q), 0.0, f) == pytest.approx(ref, rel=1e-6)


def test_spheroid_enveloped_bending():
    """The whole spheroid's bending int (c1 + c2)^2 dA / pi, closed form for the sphere (8)
    and more than 8 otherwise (the sphere minimises it)."""
    assert cap_energy(SPHERE, 0.0, 1.0) == pytest.approx(8.0, rel=1e-12)
    for q in (0.5, 2.0):
        assert cap_energy(Particle3D(q), 0.0, 1.0) > 8.0


# ----------------------------------------------------------------------------- slow validation

@pytest.mark.slow
@pytest.mark.parametrize("numerics", [Numerics3D(modes=40), Numerics3D(modes=80),
                                      Numerics3D(modes=40, far=2.0), Numerics3D(modes=40,
                                                                                 far=8.0)])
def test_transitions_at_sigma_2_converged(numerics):
    tr = transitions3d(SPHERE, 2.0, numerics=numerics)
    for key, ref in DESERNO.items():
        assert tr[key] == pytest.approx(ref, rel=1e-3), key
    assert tr["fw_stable"] == pytest.approx(6.141983, rel=1e-6)   # all 7 published digits


@pytest.mark.slow
def test_enveloped_limit_of_the_computed_states():
    """dE_el(f) -> 8 + 2 sigma-bar as f -> 1: a quadratic in (1 - f) through resolved states at
    f = 0.98, 0.99, 0.995 (120 modes, strong grading) extrapolates to 12 within 1e-3."""
    num = Numerics3D(modes=120, grading=6.0)
    fs, es, prev = [], [], None
    for f in (0.9, 0.95, 0.98, 0.99, 0.995):
        prev = solve_state3d(SPHERE, 2.0, f, numerics=num, guess=prev)
        assert prev.converged and prev.resolved
        fs.append(f)
        es.append(prev.dE_el)
    u = 1 - np.array(fs[-3:])
    coef = np.polyfit(u, es[-3:], 2)
    assert np.polyval(coef, 0.0) == pytest.approx(12.0, rel=1e-3)
    assert all(e < 12.0 for e in es)


def crosses_itself(xy):
    """True if two non-adjacent segments of the polyline xy intersect."""
    p, d = xy[:-1], np.diff(xy, axis=0)
    for i in range(len(d)):
        q, e = p[i + 2:], d[i + 2:]
        den = d[i, 0] * e[:, 1] - d[i, 1] * e[:, 0]
        ok = np.abs(den) > 1e-15
        w = q - p[i]
        t = np.where(ok, (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / np.where(ok, den, 1), -1)
        u = np.where(ok, (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / np.where(ok, den, 1), -1)
        if np.any((t > 0) & (t < 1) & (u > 0) & (u < 1)):
            return True
    return False


def test_crossing_detector():
    assert crosses_itself(np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]))
    assert not crosses_itself(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))


@pytest.mark.slow
def test_large_tension_follows_the_lowest_solution():
    """sigma-bar = 20: the forward branch folds near f = 0.95 and snaps to a second solution
    of the free membrane (closed over the particle's top with a narrow neck); where both exist
    the lower is flagged lowest, and a cold start at f = 0.96 finds the same lowest energy."""
    prof = energy_profile3d(SPHERE, 20.0, f_step=0.02)
    tab = prof.table
    assert "narrow-neck" in set(tab["branch"])
    assert tab["converged"].all() and (tab["residual"] < 1e-8).all()
    both = tab[~tab["full_wrap"]].groupby("f").filter(lambda g: len(g) == 2)
    assert len(both) >= 2
    for _, g in both.groupby("f"):
        assert g.loc[g["lowest"], "dE_el"].iloc[0] == g["dE_el"].min()
    for states in prof.states.values():                 # meridians cross nothing
        for st in states.values():
            assert not crosses_itself(meridian(st)["membrane"])
            assert st.penetration <= 1e-7
    row = tab[(tab["f"].round(6) == 0.97) & tab["lowest"]]
    cold = solve_state3d(SPHERE, 20.0, 0.97)
    assert cold.converged
    assert row["dE_el"].iloc[0] <= cold.dE_el + 1e-4


def test_meridian_section_is_continuous_at_the_edge():
    st = solve_state3d(SPHERE, 2.0, 0.6)
    sec = meridian(st)
    assert np.allclose(sec["contact"][-1], sec["membrane"][0], atol=1e-12)
    assert np.allclose(np.hypot(*sec["particle"].T), 1.0)
    assert (sec["membrane"][:, 0] > 0).all()
    assert np.all(np.hypot(*sec["membrane"].T) >= 1.0 - 1e-9)      # outside the sphere
    step = np.hypot(*np.diff(sec["membrane"], axis=0).T)
    assert step.max() < 0.5


def test_small_tension_limit_has_no_barrier():
    """sigma-bar -> 0: the free membrane's energy and the barrier vanish (Deserno: at zero
    tension full wrapping from gamma-bar = 4). max gamma_eq - 4 and the free energy at f = 0.5
    shrink with sigma-bar, and are small at sigma-bar = 0.01."""
    excess, free = [], []
    for sigma in (0.1, 0.03, 0.01):
        prev, gammas = None, []
        for f in (0.1, 0.3, 0.5, 0.7, 0.9):
            prev = solve_state3d(SPHERE, sigma, f, guess=prev)
            assert prev.converged
            gammas.append(prev.gamma_eq)
            if f == 0.5:
                free.append(prev.dE_el - cap_energy(SPHERE, sigma, f))
        excess.append(max(gammas) - 4.0)
    assert excess[0] > excess[1] > excess[2] > 0
    assert free[0] > free[1] > free[2] > 0
    assert excess[2] < 0.05 and free[2] < 0.03


# ----------------------------------------------------------------------------- vesicle shapes

def test_vesicle_free_shape_tends_to_the_sphere():
    """Bending 8 (units pi kappa1) as v -> 1, for both families (linear in 1 - v)."""
    for family in ("prolate", "oblate"):
        e = [vesicle_free_shape(v, family).bending for v in (0.998, 0.999)]
        assert all(x > 8.0 for x in e)
        assert 2 * e[1] - e[0] == pytest.approx(8.0, rel=1e-3)


def test_prolate_oblate_exchange_near_v_0652():
    """Seifert, Berndl & Lipowsky, PRA 44, 1182 (1991): without spontaneous curvature the
    prolate shape has the least bending above v = 0.652, the oblate one below."""
    def gap(v):
        return (vesicle_free_shape(v, "prolate").bending
                - vesicle_free_shape(v, "oblate").bending)

    assert gap(0.8) < 0 < gap(0.6)
    lo, hi = 0.6, 0.8
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    assert 0.5 * (lo + hi) == pytest.approx(0.652, abs=3e-3)


def test_vesicle_shape_constraints():
    sh = vesicle_free_shape(0.8, "oblate", modes=40)
    assert sh.converged
    assert sh.r.min() > 0 and sh.psi[0] < 0.1 and sh.psi[-1] > math.pi - 0.1
    with pytest.raises(ValueError, match="reduced_volume"):
        vesicle_free_shape(1.0)


# ----------------------------------------------------------------------------- general meridians

def spheroid_as_meridian(q):
    """The spheroid given as data: its tangent angle against arclength fitted by the
    SHAPE_MODES3D sine modes of Particle3D.meridian."""
    b = spheroid_scale(q)
    th = np.linspace(0, np.pi, 20001)
    speed = b * np.sqrt(np.cos(th) ** 2 + q * q * np.sin(th) ** 2)
    s = np.r_[0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(th))]
    tau = (np.arange(400) + 0.5) / 400
    modes = np.arange(1, SHAPE_MODES3D + 1)
    basis = np.sin(np.pi * np.outer(tau, modes))
    psi = np.interp(tau * s[-1], s, np.arctan2(q * np.sin(th), np.cos(th)))
    amps, *_ = np.linalg.lstsq(basis, psi - np.pi * tau, rcond=None)
    return Particle3D(q, (s[-1], *amps), q * b ** 3)


def test_sphere_as_a_general_meridian_is_the_sphere():
    gen = Particle3D(1.0, (math.pi,) + (0.0,) * SHAPE_MODES3D, 1.0)
    assert gen.b == pytest.approx(1.0, rel=1e-12)
    for f in (0.2, 0.7):
        a, b = solve_state3d(SPHERE, 2.0, f), solve_state3d(gen, 2.0, f)
        assert b.converged
        assert b.dE_el == pytest.approx(a.dE_el, rel=1e-12)
        assert b.gamma_eq == pytest.approx(a.gamma_eq, rel=1e-10)


@pytest.mark.parametrize("q", [0.5, 2.0])
def test_spheroid_as_a_general_meridian(q):
    gen = spheroid_as_meridian(q)
    assert cap_energy(gen, 0.0, 1.0) == pytest.approx(cap_energy(Particle3D(q), 0.0, 1.0),
                                                      rel=1e-7)
    for f in (0.2, 0.5):
        a, b = solve_state3d(Particle3D(q), 2.0, f), solve_state3d(gen, 2.0, f)
        assert b.converged
        assert b.dE_el == pytest.approx(a.dE_el, rel=1e-6)
        assert b.gamma_eq == pytest.approx(a.gamma_eq, rel=1e-4)


def test_rigid_vesicle_is_its_free_shape():
    rv = Particle3D.rigid_vesicle(0.8, "prolate")
    assert rv.reduced_volume == 0.8 and rv.aspect_ratio > 1
    assert cap_energy(rv, 0.0, 1.0) == pytest.approx(
        vesicle_free_shape(0.8, "prolate").bending, rel=1e-7)
    # a rigid biconcave particle is wrapped from a ring (tests/test_ring_branch3d.py); an
    # elastic one only from a seed (nlp.families3d)
    from nlp.elastic3d import ElasticVesicle3D

    with pytest.raises(ValueError, match="concave at its lower pole"):
        energy_profile3d(ElasticVesicle3D(0.8, 1.0, "oblate"), 1.0)


@pytest.mark.slow
def test_rigid_vesicle_profile_to_full_wrapping():
    rv = Particle3D.rigid_vesicle(0.8, "prolate")
    tab = energy_profile3d(rv, 1.0, f_step=0.02).table
    assert tab["converged"].all() and (tab["residual"] < 1e-8).all()
    rows = tab[~tab["full_wrap"]]
    assert rows["f"].max() >= 0.95 and (rows["tilt_deg"] == 90).all()
    assert tab[tab["full_wrap"]]["dE_el"].iloc[0] == pytest.approx(
        cap_energy(rv, 1.0, 1.0), rel=1e-12)
