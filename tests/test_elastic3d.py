"""Axisymmetric (3D) wrapping of elastic vesicle particles (nlp/elastic3d.py).

Checks against independent results: the sphere (v = 1: the only shape of its area and volume,
so the rigid sphere of Deserno, PRE 69, 031903 (2004), cap bending 8 f (1 + k) - 8 f k and
tension 2 sigma-bar f^2); the rigid particle of the same free shape as k -> inf (nlp/axisym.py,
its own NLP); dE_el/df = 2 gamma_eq against central differences; convergence in modes; the
closed-form onset 4 (a c)^2 k / (k + 1) against Richardson-extrapolated gamma_eq at tiny f; the
free shapes' prolate / oblate exchange against Seifert, Berndl & Lipowsky, PRA 44, 1182 (1991).
"""

import math

import numpy as np
import pytest

from nlp.axisym import Numerics3D, Particle3D, solve_state3d
from nlp.continuation3d import energy_profile3d
from nlp.elastic3d import (
    ELASTIC_PARTS,
    ElasticVesicle3D,
    clearance,
    enveloped_energy,
    onset_elastic3d,
    section,
    solve_elastic3d,
)
from nlp.shapes3d import free_shape, vesicle_free_shape


def residual_independent(st) -> float:
    """Area, volume and closure of the deformed particle from its nodes, by the trapezoid rule
    on a fine resampling (independent of the NLP's quadrature): max relative error."""
    r = np.r_[0.0, st.particle_r, 0.0]
    z = np.r_[0.0, st.particle_z, st.height]
    ds = np.hypot(np.diff(r), np.diff(z))
    area = np.sum(0.5 * (r[1:] + r[:-1]) * ds)                  # int r ds = 2
    vol = np.sum(0.5 * (r[1:] ** 2 + r[:-1] ** 2) * np.diff(z))  # int r^2 dz = 4 v / 3
    return max(abs(area - 2.0) / 2.0, abs(vol - 4.0 * st.particle.reduced_volume / 3.0))


# ----------------------------------------------------------------------------- input

@pytest.mark.parametrize("kw, words", [
    (dict(reduced_volume=1.2, stiffness_ratio=1.0), "reduced_volume must be in (0, 1]"),
    (dict(reduced_volume=0.8, stiffness_ratio=math.inf), "stiffness_ratio must be a finite"),
    (dict(reduced_volume=0.8, stiffness_ratio=0.0), "stiffness_ratio"),
    (dict(reduced_volume=0.8, stiffness_ratio=1.0, family="discocyte"),
     "prolate | oblate | stomatocyte"),
])
def test_bad_particles_are_one_line(kw, words):
    with pytest.raises(ValueError) as err:
        ElasticVesicle3D(**kw)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_free_shape_of_v1_is_the_sphere():
    sph = free_shape(1.0)
    assert sph.bending == 8.0 and sph.length == pytest.approx(math.pi)
    assert np.allclose(np.hypot(sph.r, sph.z - 1.0), 1.0)
    # and the free-shape solver tends to it: bending 8 + O(1 - v)
    b = [vesicle_free_shape(v, "prolate", modes=20).bending for v in (0.999, 0.998)]
    assert 2 * b[0] - b[1] == pytest.approx(8.0, abs=2e-3)
    assert ElasticVesicle3D(1.0, 3.0).free_bending() == 8.0


# ----------------------------------------------------------------------------- v = 1

@pytest.mark.parametrize("f", [0.1, 0.5])
def test_elastic_sphere_is_the_rigid_sphere(f):
    """At v = 1 the particle cannot deform: dE_el is the rigid sphere's for every k, up to the
    degenerate constraints (area and volume gradients are parallel at the sphere, so the
    particle drifts by ~sqrt(tol)); the drift shrinks as k grows."""
    sigma = 1.0
    rigid = solve_state3d(Particle3D(), sigma, f)
    err = {}
    for k in (1.0, 1000.0):
        st = solve_elastic3d(ElasticVesicle3D(1.0, k), sigma, f)
        assert st.converged and st.residual < 1e-8
        assert np.abs(np.hypot(st.particle_r, st.particle_z - 1.0) - 1.0).max() < 1e-5
        assert st.parts["contact_bending"] / (1 + k) == pytest.approx(8 * f, rel=1e-3)
        assert st.parts["cap_tension"] == pytest.approx(2 * sigma * f * f, rel=1e-5)
        err[k] = abs(st.dE_el - rigid.dE_el)
        assert st.gamma_eq == pytest.approx(rigid.gamma_eq, rel=1e-3)
    assert err[1.0] < 5e-4 and err[1000.0] < 5e-5 and err[1000.0] < err[1.0]


# ----------------------------------------------------------------------------- k -> inf

def test_stiff_limit_is_the_rigid_free_shape():
    """dE_el(k) -> dE_el(rigid) like 1/k (table in docs/axisymmetric.md)."""
    sigma, f = 1.0, 0.3
    part = ElasticVesicle3D(0.8, 1.0)
    rigid = solve_state3d(part.rigid, sigma, f)
    gap = {}
    for k in (1.0, 10.0, 100.0, 1000.0):
        st = solve_elastic3d(ElasticVesicle3D(0.8, k), sigma, f)
        assert st.converged and st.residual < 1e-8
        gap[k] = rigid.dE_el - st.dE_el
    assert all(g > 0 for g in gap.values())         # softness can only lower the energy
    assert gap[1000.0] < 2e-3 * abs(rigid.dE_el)
    for lo, hi in ((10.0, 100.0), (100.0, 1000.0)):
        assert 5.0 < gap[lo] / gap[hi] < 20.0       # ~1/k


# ----------------------------------------------------------------------------- slope, energy

def test_gamma_eq_is_half_the_slope():
    part, sigma, h = ElasticVesicle3D(0.8, 1.0), 1.0, 1e-4
    st = solve_elastic3d(part, sigma, 0.4)
    for f in (0.4, 0.6):
        st = solve_elastic3d(part, sigma, f, guess=st)
        lo = solve_elastic3d(part, sigma, f - h, guess=st)
        hi = solve_elastic3d(part, sigma, f + h, guess=st)
        assert all(s.converged and s.residual < 1e-8 for s in (st, lo, hi))
        assert (hi.dE_el - lo.dE_el) / (2 * h) == pytest.approx(2 * st.gamma_eq, rel=1e-5)


def test_parts_sum_and_constraints():
    part = ElasticVesicle3D(0.8, 5.0, "oblate")
    st = solve_elastic3d(part, 2.0, 0.3)
    assert st.converged and st.residual < 1e-8
    assert set(st.parts) == set(ELASTIC_PARTS)
    assert sum(st.parts.values()) == pytest.approx(st.dE_el, abs=1e-12)
    assert residual_independent(st) < 1e-3
    sec = section(st)
    assert np.allclose(sec["contact"][-1], sec["membrane"][0])      # edge shared
    assert sec["particle"][0, 0] == 0.0 and sec["particle"][-1, 0] == 0.0


def test_enveloped_state_is_the_free_shape():
    part = ElasticVesicle3D(0.8, 5.0)
    assert enveloped_energy(part, 2.0) == pytest.approx(part.free_bending() + 4.0, rel=1e-12)
    assert enveloped_energy(part, 2.0) == pytest.approx(
        enveloped_energy(part.rigid, 2.0), rel=1e-6)


# ----------------------------------------------------------------------------- onset

@pytest.mark.parametrize("k", [1.0, 5.0])
def test_onset_is_4c2_k_over_k_plus_1(k):
    """gamma_eq at f -> 0 (Richardson on f = 4e-3, 2e-3, 1e-3 after removing nothing: the far
    field's f log f term makes it converge like f log f, so a loose tolerance) against the
    closed form 4 c^2 k / (k + 1), c the free shape's pole curvature."""
    part, sigma = ElasticVesicle3D(0.8, k), 1.0
    fs = (4e-3, 2e-3, 1e-3)
    st, g = None, []
    for f in fs:
        st = solve_elastic3d(part, sigma, f, guess=st)
        assert st.converged
        g.append(st.gamma_eq)
    closed = onset_elastic3d(part)
    assert onset_elastic3d(part.rigid) * k / (k + 1) == pytest.approx(closed, rel=1e-12)
    assert g[-1] == pytest.approx(closed, rel=0.03)
    assert abs(g[-1] - closed) < abs(g[0] - closed)               # approaches it


# ----------------------------------------------------------------------------- profile

def test_profile_table_carries_k():
    part = ElasticVesicle3D(0.95, 1.0)
    prof = energy_profile3d(part, 1.0, f_start=0.3, f_step=0.2, both_ways=False)
    t = prof.table
    assert (t["k"] == 1.0).all() and (t["v"] == 0.95).all()
    assert t["converged"].all() and (t["residual"] < 1e-8).all()
    full = t[t["full_wrap"]]
    assert full["dE_el"].iloc[0] == pytest.approx(part.free_bending() + 2.0)


# ----------------------------------------------------------------------------- slow

@pytest.mark.slow
def test_convergence_in_modes():
    """dE_el at fixed (v, k, sigma, f), outer nodes 2 N + 24 (with N + 24 the outer membrane
    is aliased at N = 80): the differences to 80 modes fall like N^-3 or faster."""
    part, sigma, f = ElasticVesicle3D(0.8, 1.0), 1.0, 0.4
    vals = {}
    for n in (10, 20, 40, 80):
        st = solve_elastic3d(part, sigma, f, numerics=Numerics3D(modes=n, nodes=2 * n + 24))
        assert st.converged and st.residual < 1e-8
        vals[n] = st.dE_el
    d = [abs(vals[n] - vals[80]) for n in (10, 20, 40)]
    assert d[1] < d[0] / 6.0 and d[2] < d[1] / 6.0      # (1/2)^3 = 1/8, with some slack
    assert d[0] < 5e-6 and d[2] < 1e-7


@pytest.mark.slow
def test_profile_slope_and_constraints_along_a_branch():
    """Simpson's rule on 2 gamma_eq reproduces the dE_el steps along a profile up to f = 0.9
    (beyond it gamma_eq rises steeply towards the neck and Simpson's own error at h = 0.02
    reaches 3e-3), every state meets its constraints."""
    part = ElasticVesicle3D(0.8, 1.0)
    prof = energy_profile3d(part, 1.0, f_step=0.02, both_ways=False)
    t = prof.table[~prof.table["full_wrap"]].sort_values("f")
    assert t["converged"].all() and (t["residual"] < 1e-8).all()
    t = t[t["f"] <= 0.9]
    f, e, g = t["f"].to_numpy(), t["dE_el"].to_numpy(), t["gamma_eq"].to_numpy()
    simpson = (f[2:] - f[:-2]) / 6 * 2 * (g[:-2] + 4 * g[1:-1] + g[2:])
    assert np.abs(simpson - (e[2:] - e[:-2])).max() < 1e-4


@pytest.mark.slow
def test_tiny_elastic_run_end_to_end(tmp_path):
    """cases-style run: k and family in every table, the onset row 4 c^2 k / (k + 1), the
    enveloped row B_free + 2 sigma-bar, shapes drawn."""
    import pandas as pd
    import yaml

    from nlp import cli

    data = {"name": "e3", "geometry": "axisymmetric",
            "particle": {"reduced_volume": 0.95, "stiffness_ratio": [1, "rigid"],
                         "family": "prolate"},
            "membrane": {"tension": 1.0}, "adhesion": [2.0, 6.0],
            "wrapping": {"f_step": 0.1, "shapes_at": [0.5]}, "numerics": {"modes": 20},
            "phases": {"gamma": [1.0, 4.0, 8.0]}}
    path = tmp_path / "e3.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    prof = pd.read_csv(out / "profiles.csv")
    assert set(prof["k"]) == {1.0, math.inf} and (prof["family"] == "prolate").all()
    assert (prof["shape"] == "vesicle").all() and (prof["geometry"] == "axisymmetric").all()
    part = ElasticVesicle3D(0.95, 1.0)
    onset = prof[prof["f"] == 0.0].set_index("k")["gamma_eq"]
    assert onset[1.0] == pytest.approx(onset[math.inf] / 2, rel=1e-9)
    assert onset[1.0] == pytest.approx(onset_elastic3d(part), rel=1e-9)
    full = prof[prof["full_wrap"]].set_index("k")["dE_el"]
    assert full[1.0] == pytest.approx(part.free_bending() + 2.0, rel=1e-9)
    assert full[1.0] == pytest.approx(full[math.inf], rel=1e-6)
    assert set(pd.read_csv(out / "boundaries.csv")["k"]) == {1.0, math.inf}
    shapes = pd.read_csv(out / "shapes.csv")
    assert set(shapes["k"]) == {1.0, math.inf}


def test_sweep_points_map_to_particles():
    from nlp.case import SweepPoint
    from nlp.execute3d import identity, particle3d_of

    soft = particle3d_of(SweepPoint(0.8, 5.0, 1.0, None, "axisymmetric", "oblate"))
    assert soft == ElasticVesicle3D(0.8, 5.0, "oblate")
    assert particle3d_of(SweepPoint(1.0, math.inf, 1.0, None, "axisymmetric",
                                    "prolate")) == Particle3D()
    point = SweepPoint(0.8, math.inf, 1.0, None, "axisymmetric", "prolate")
    rigid = particle3d_of(point)
    assert rigid.general and rigid.stiffness_ratio == math.inf
    assert identity(point, rigid)["family"] == "prolate"


# ----------------------------------------------------------------------------- non-penetration

@pytest.fixture(scope="module")
def flattened():
    """The soft vesicle (v = 0.8, k = 0.1, sigma-bar = 1) flattened on the membrane, followed
    down in f from 0.2: the plain NLP's membrane enters its free part near the edge below
    f ~ 0.046."""
    p = ElasticVesicle3D(0.8, 0.1)
    st = solve_elastic3d(p, 1.0, 0.2)
    states = {0.2: st}
    for f in (0.12, 0.06, 0.0308, 0.0305, 0.0302):
        st = solve_elastic3d(p, 1.0, f, x0=st.x)
        states[f] = st
    return p, states


def test_membrane_rests_on_the_free_part(flattened):
    p, states = flattened
    st = states[0.0305]
    assert st.converged and st.contact and st.residual < 1e-8
    rows = clearance(st)
    assert rows.min() > -1e-9 and np.count_nonzero(rows < 1e-8) >= 2   # lying near the edge
    # the plain NLP from the same state lets the membrane into the particle
    plain = solve_elastic3d(p, 1.0, 0.0305, x0=states[0.0308].x, contact=False)
    assert not plain.converged and plain.status == "membrane enters the particle"
    assert plain.dE_el < st.dE_el                      # the rows cost energy: they bind
    assert residual_independent(st) < 1e-3             # as for the clear states


def test_slope_holds_with_the_rows_active(flattened):
    p, states = flattened
    lo, hi, mid = states[0.0302], states[0.0308], states[0.0305]
    assert lo.contact and hi.contact and mid.contact
    # the same nodes rest on the particle at the three f (E(f) is smooth between changes of
    # that set; across them it ripples by ~3e-7 as the resting stretch passes the nodes)
    active = [tuple(np.flatnonzero(clearance(s) < 1e-8)) for s in (lo, mid, hi)]
    assert active[0] == active[1] == active[2]
    slope = (hi.dE_el - lo.dE_el) / (hi.f - lo.f)
    assert slope == pytest.approx(2.0 * mid.gamma_eq, abs=2e-5)
    # moving the adhesion edge inside the stretch where the membrane rests costs nothing in
    # the continuum (bent together either way): gamma_eq = 0 up to the ripple
    assert abs(mid.gamma_eq) < 1e-3


def test_rows_change_nothing_where_the_membrane_is_clear(flattened):
    p, states = flattened
    for f in (0.2, 0.12, 0.06):
        st = states[f]
        assert st.converged and not st.contact
        assert clearance(st).min() > 0.0                # the clear state satisfies them
        with_rows = solve_elastic3d(p, 1.0, f, x0=st.x, contact=True)
        assert with_rows.converged and with_rows.contact
        assert with_rows.dE_el == pytest.approx(st.dE_el, abs=1e-9)
        assert with_rows.gamma_eq == pytest.approx(st.gamma_eq, abs=1e-6)


def test_landing_branch_is_named_by_its_geometry():
    """A fold's landing state is ``narrow-neck`` only if its outer membrane narrows beyond the
    contact edge (neck < 0.9 of the edge radius); a membrane leaving the edge without a neck,
    as on a soft vesicle that flattened its contact, is ``flattened``."""
    from types import SimpleNamespace

    from nlp.continuation3d import landing_branch
    assert landing_branch(SimpleNamespace(neck=0.05, edge=(0.4, 1.8))) == "narrow-neck"
    assert landing_branch(SimpleNamespace(neck=0.2, edge=(0.2, 0.0))) == "flattened"
    assert landing_branch(SimpleNamespace(neck=0.37, edge=(0.4, 0.0))) == "flattened"


@pytest.mark.slow
def test_soft_vesicle_fold_lands_on_flattened_branch():
    """v = 0.8, k = 0.1, sigma-bar = 1: the forward branch folds (f ~ 0.15) onto the branch on
    which the vesicle flattens its contact (neck = edge radius 0.2 at f = 0.01), which is now
    named ``flattened``, not ``narrow-neck`` (68 s)."""
    prof = energy_profile3d(ElasticVesicle3D(0.8, 0.1), 1.0, f_step=0.04)
    assert "flattened" in prof.states and "narrow-neck" not in prof.states
    low = prof.table[prof.table["lowest"]]
    assert "flattened" in set(low["branch"])
