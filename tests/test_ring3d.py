"""Ring-contact wrapping of a rigid biconcave particle (nlp/ring3d.py).

The particle is the frozen biconcave oblate vesicle free shape v = 0.8 (concave at its lower
pole); sigma-bar = 1. Checks against closed forms and limits: the onset gamma_eq(0+) =
(c1 + c2)^2 at the ring point, dE_el/df = 2 gamma_eq (central difference), the inner disc's
vanishing limit (the cap state of nlp.axisym, with the first-order shift 2 gamma_eq f_pole),
the constraints re-evaluated independently of the NLP's quadrature, non-penetration, and
convergence in modes.
"""

from functools import cache

import numpy as np
import pytest
from numpy.polynomial import legendre

from nlp.axisym import SHAPE_MODES3D, Particle3D, particle_meridian, solve_state3d
from nlp.geometry import points_in_polygon
from nlp.ring3d import (
    RING_PARTS,
    membrane_enters,
    onset_ring3d,
    particle_section,
    pole_curvature,
    ring_point,
    ring_section,
    solve_ring3d,
)

MODES = 16
SIGMA = 1.0


@cache
def biconcave() -> Particle3D:
    return Particle3D.rigid_vesicle(0.8, "oblate")


def pole_area(particle: Particle3D, t: float) -> float:
    """Area / 4 pi of the particle's meridian from the pole to the fraction t (Gauss rule)."""
    x, w = legendre.leggauss(60)
    tau = t * (x + 1.0) / 2.0
    return particle.meridian[0] * t / 2.0 * float(np.dot(w, particle_meridian(particle, tau)[0]))\
        / 2.0


def test_the_particle_is_concave_at_its_pole_and_lowest_on_a_ring():
    particle = biconcave()
    assert pole_curvature(particle) == pytest.approx(-0.42, abs=0.01)
    point = ring_point(particle)
    tau = np.linspace(0.0, 0.5, 5001)
    r, z = particle_meridian(particle, tau)[:2]
    assert point.z == pytest.approx(z.min(), abs=1e-7)
    assert point.r == pytest.approx(r[np.argmin(z)], abs=2e-3)
    assert abs(point.c2) < 1e-9                              # psi = 0 there
    assert onset_ring3d(particle) == pytest.approx(point.c1 ** 2, rel=1e-12)


def test_onset_is_the_ring_curvature_squared():
    """gamma_eq(f) = (c1 + c2)^2 + O(f): the Richardson extrapolation of f = 1e-3, 5e-4,
    2.5e-4 (quadratic in f) meets the closed form; the raw values do not (slope ~ -16)."""
    particle = biconcave()
    fs = (1e-3, 5e-4, 2.5e-4)
    g1, g2, g3 = (solve_ring3d(particle, SIGMA, f, modes=MODES).gamma_eq for f in fs)
    extrapolated = (8.0 * g3 - 6.0 * g2 + g1) / 3.0
    onset = onset_ring3d(particle)
    assert extrapolated == pytest.approx(onset, abs=2e-6)
    assert abs(g1 - onset) > 1e-2


@pytest.mark.parametrize("f", [0.01, 0.03])
def test_gamma_eq_is_half_the_energy_slope(f):
    particle = biconcave()
    st = solve_ring3d(particle, SIGMA, f, modes=MODES)
    h = 1e-4
    up, down = (solve_ring3d(particle, SIGMA, f + d, modes=MODES, guess=st) for d in (h, -h))
    slope = (up.dE_el - down.dE_el) / (2.0 * h)
    assert st.converged and up.converged and down.converged
    assert slope == pytest.approx(2.0 * st.gamma_eq, rel=2e-5)


def test_state_satisfies_its_geometry():
    """Re-evaluated outside the NLP: the disc starts on the axis and ends on the particle's
    point at s_in with its tangent angle; the annulus' area is 4 pi f (trapezoid rule on the
    meridian); the parts sum to dE_el; no membrane node lies inside the particle."""
    particle = biconcave()
    f = 0.03
    st = solve_ring3d(particle, SIGMA, f, modes=MODES)
    assert st.converged and not st.closed and st.residual < 1e-9
    length = particle.meridian[0]
    t_in, t_out = st.s_in / length, st.s_out / length
    assert 0.0 < t_in < t_out < 0.5
    r_in, z_in, psi_in = (float(a[0]) for a in particle_meridian(particle, np.array([t_in]))[:3])
    z_shift = -0.5 * float(particle_meridian(particle, np.array([1.0]))[1][0])
    assert st.inner_edge[0] == pytest.approx(r_in, abs=1e-9)
    assert st.inner_edge[1] == pytest.approx(z_in + z_shift, abs=1e-9)
    assert st.psi_inner == pytest.approx(psi_in, abs=1e-12)
    assert st.disc_r[0] < 0.02 * r_in
    # tangent continuity at both edges, seen from the membrane's own nodes
    _r, _z, psi_out = (float(a[0]) for a in particle_meridian(particle, np.array([t_out]))[:3])
    assert st.psi_edge == pytest.approx(psi_out, abs=1e-12)
    last = np.arctan2(st.inner_edge[1] - st.disc_z[-1], st.inner_edge[0] - st.disc_r[-1])
    first = np.arctan2(st.z[0] - st.edge[1], st.r[0] - st.edge[0])
    assert last == pytest.approx(psi_in, abs=2e-3) and first == pytest.approx(psi_out, abs=2e-3)
    t = np.linspace(t_in, t_out, 20001)
    r = particle_meridian(particle, t)[0]
    assert np.trapezoid(r, t) * length / 2.0 == pytest.approx(f, rel=1e-7)
    assert sum(st.parts.values()) == pytest.approx(st.dE_el, abs=1e-14)
    assert set(st.parts) == set(RING_PARTS)
    section = particle_section(particle, 4001)
    for pr, pz, edge in ((st.disc_r, st.disc_z, st.inner_edge), (st.r, st.z, st.edge)):
        far = np.hypot(pr - edge[0], pz - edge[1]) > 5e-3
        assert not points_in_polygon(np.c_[pr, pz][far], section).any()
    assert not membrane_enters(st)
    sec = ring_section(st)
    assert np.allclose(sec["contact"][0], st.inner_edge, atol=1e-6)
    assert np.allclose(sec["contact"][-1], st.edge, atol=1e-6)
    assert np.allclose(sec["disc"][-1], st.inner_edge) and np.allclose(sec["membrane"][0], st.edge)


def polyline_terms(r: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """int r ds and int (c1 + c2)^2 r ds of a meridian given by points (segment angles, their
    differences as c1; second order on a smooth grid)."""
    seg = np.hypot(np.diff(r), np.diff(z))
    psi = np.arctan2(np.diff(z), np.diff(r))
    ds = 0.5 * (seg[1:] + seg[:-1])
    node_psi, node_r = 0.5 * (psi[1:] + psi[:-1]), r[1:-1]
    mean = np.diff(psi) / ds + np.sin(node_psi) / node_r
    return float(np.sum(seg * 0.5 * (r[1:] + r[:-1]))), float(np.sum(mean ** 2 * node_r * ds))


def test_energy_terms_recomputed_from_the_shapes():
    """The inner disc's terms from its traced nodes (polyline, axis point to the edge), the
    annulus' from the particle's meridian (trapezoid rule on 4001 points)."""
    particle = biconcave()
    st = solve_ring3d(particle, SIGMA, 0.03, modes=MODES)
    r_in = st.inner_edge[0]
    area, bending = polyline_terms(np.r_[0.0, st.disc_r, r_in],
                                   np.r_[st.z_axis, st.disc_z, st.inner_edge[1]])
    assert st.parts["disc_tension"] == pytest.approx(SIGMA * (area - r_in ** 2 / 2), rel=2e-3)
    assert st.parts["disc_bending"] == pytest.approx(bending, rel=1e-2)
    length = particle.meridian[0]
    t = np.linspace(st.s_in / length, st.s_out / length, 4001)
    r, _z, _psi, c1, c2 = particle_meridian(particle, t)
    annulus_area = np.trapezoid(r, t) * length
    assert st.parts["annulus_bending"] == pytest.approx(
        np.trapezoid((c1 + c2) ** 2 * r, t) * length, rel=1e-6)
    assert st.parts["annulus_tension"] == pytest.approx(
        SIGMA * (annulus_area - (r[-1] ** 2 - r[0] ** 2) / 2), rel=1e-6)


def test_penetration_is_detected():
    """The check sees an inner disc lifted into the dimple (it must be able to fail)."""
    st = solve_ring3d(biconcave(), SIGMA, 0.03, modes=MODES)
    assert not membrane_enters(st)
    st.disc_z = st.disc_z + 0.02
    assert membrane_enters(st)


def test_ring_closes_onto_the_cap_state():
    """Past the closure (f = 0.1) the free ring's inner edge sits at the pole and the state is
    nlp.axisym's cap state: same dE_el and gamma_eq."""
    particle = biconcave()
    ring = solve_ring3d(particle, SIGMA, 0.1, modes=MODES)
    cap = solve_state3d(particle, SIGMA, 0.1, modes=MODES)
    assert ring.converged and cap.converged and ring.closed
    assert ring.dE_el == pytest.approx(cap.dE_el, abs=1e-7)
    assert ring.gamma_eq == pytest.approx(cap.gamma_eq, abs=1e-5)


def test_pinned_inner_edge_tends_to_the_cap_state():
    """The inner edge pinned at t = eps near the pole, f fixed: dE_el - dE_cap(f) = 2 gamma_eq
    f_pole(eps) (1 + O(eps^2)), f_pole the particle's area up to eps / 4 pi (the vanishing
    disc nearly lies on the particle), and never above the state with the disc lying there,
    the cap state at f + f_pole."""
    particle = biconcave()
    f = 0.1
    cap = solve_state3d(particle, SIGMA, f, modes=MODES)
    errors = []
    for eps in (0.02, 0.01):
        ring = solve_ring3d(particle, SIGMA, f, modes=MODES, inner=eps)
        assert ring.converged and ring.s_in == pytest.approx(eps * particle.meridian[0])
        f_pole = pole_area(particle, eps)
        errors.append((ring.dE_el - cap.dE_el) / (2.0 * cap.gamma_eq * f_pole) - 1.0)
        lying = solve_state3d(particle, SIGMA, f + f_pole, modes=MODES)
        assert 0.0 <= lying.dE_el - ring.dE_el < 1e-7
    assert abs(errors[0]) < 0.03 and abs(errors[1]) < 0.006
    assert abs(errors[1]) < abs(errors[0]) / 3.0


def test_convergence_in_modes():
    particle = biconcave()
    states = [solve_ring3d(particle, SIGMA, 0.04, modes=n) for n in (8, 16, 32)]
    energies = [st.dE_el for st in states]
    gammas = [st.gamma_eq for st in states]
    assert all(st.converged for st in states)
    assert abs(energies[1] - energies[2]) < abs(energies[0] - energies[2]) / 4.0
    assert abs(energies[1] - energies[2]) < 1e-7
    assert abs(gammas[1] - gammas[2]) < 1e-5


def test_bad_input_is_one_line():
    particle = biconcave()
    with pytest.raises(ValueError, match="particle: convex at its lower pole"):
        solve_ring3d(Particle3D(1.0, (np.pi,) + (0.0,) * SHAPE_MODES3D, 1.0), SIGMA, 0.1)
    with pytest.raises(ValueError, match="particle must be a Particle3D given by its meridian"):
        solve_ring3d(Particle3D(), SIGMA, 0.1)
    with pytest.raises(ValueError, match=r"inner must be a fraction of the meridian in"):
        solve_ring3d(particle, SIGMA, 0.1, inner=1.5)
    with pytest.raises(ValueError, match="sigma = 0"):
        solve_ring3d(particle, 0.0, 0.1)
