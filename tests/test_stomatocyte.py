"""Stomatocyte free shapes of vesicles (nlp/shapes3d.py) and their wrapping at v = 0.65.

Checks against independent results: the oblate/stomatocyte exchange of Seifert, Berndl &
Lipowsky, PRA 44, 1182 (1991) (v = 0.592 at zero spontaneous curvature); area and volume of
the traced meridian (trapezoid rule, not the NLP's quadrature); convergence in modes; the
meridian section not crossing itself; dE_el/df = 2 gamma_eq against central differences; the
lower bound k (B_min - B_free) of an elastic vesicle's dE_el.
"""

import math
import re

import numpy as np
import pytest

from nlp.axisym import Particle3D, meridian, solve_state3d
from nlp.elastic3d import ElasticVesicle3D, solve_elastic3d
from nlp.geometry import points_in_polygon, segments_intersect
from nlp.shapes3d import (
    STOMATOCYTE_PSI,
    crosses_itself,
    free_shape,
    section,
    vesicle_free_shape,
    wall_gap,
)


def nodes(modes: int) -> int:
    """The free shapes' nodes as the elastic solver uses them (2 N + 24)."""
    return 2 * modes + 24


def stoma(v: float, modes: int = 40):
    return vesicle_free_shape(v, "stomatocyte", modes=modes, nodes=nodes(modes))


@pytest.mark.slow
def test_oblate_stomatocyte_exchange_near_v_0592():
    """The stomatocyte is lower than the oblate below v_x, higher above; v_x by the secant of
    their difference at v = 0.590 and 0.592 (the difference is linear to 1e-4 there):
    0.5911 at 40 modes, 0.5912 at 60 and 80, against 0.592."""
    diff = {v: stoma(v).bending - vesicle_free_shape(v, "oblate", nodes=nodes(40)).bending
            for v in (0.590, 0.592)}
    assert diff[0.590] < 0.0 < diff[0.592]
    v_x = 0.590 + 0.002 * diff[0.590] / (diff[0.590] - diff[0.592])
    assert v_x == pytest.approx(0.592, abs=2e-3)


@pytest.mark.slow
def test_stomatocyte_converges_in_modes():
    """Bending at v = 0.65 (neck ~0.19 a) falls with N and converges spectrally: differences
    5.4e-3 and 4.6e-4 between N = 20, 30, 40 (N = 80: 2.3e-5 below N = 40)."""
    b20, b30, b40 = (stoma(0.65, m).bending for m in (20, 30, 40))
    assert b20 > b30 > b40
    assert abs(b30 - b40) < abs(b20 - b30) / 5.0
    assert abs(b30 - b40) < 1e-3


@pytest.mark.slow
def test_stomatocyte_converges_in_modes_narrow_neck():
    """Bending at v = 0.6 falls with N and converges (differences 2.8e-2, 1.6e-3 between
    N = 20, 40, 60): the neck (~0.13 a) needs the modes; spectral, at least 8x per step."""
    b20, b40, b60 = (stoma(0.6, m).bending for m in (20, 40, 60))
    assert b20 > b40 > b60
    assert abs(b40 - b60) < abs(b20 - b40) / 8.0
    assert abs(b40 - b60) < 3e-3


@pytest.mark.parametrize("v", [0.55, 0.65])
def test_stomatocyte_constraints_and_geometry(v):
    """Area 4 pi and volume 4 pi v / 3 of the traced meridian (trapezoid rule on the section);
    the meridian turns into the invagination and back to pi at the inner pole on the axis, above
    the lower pole; the section does not cross itself, with a wall of 0.25 a at least (0.29 at
    v = 0.55, 0.34 at 0.65)."""
    sh = stoma(v)
    assert sh.converged and sh.family == "stomatocyte"
    xy = section(sh, 4001)
    r, z = xy[:, 0], xy[:, 1]
    ds = sh.length / (len(xy) - 1)
    area = ds * (r.sum() - 0.5 * (r[0] + r[-1]))
    volume = float(np.sum(0.25 * (r[1:] + r[:-1]) ** 2 * np.diff(z)))
    assert area == pytest.approx(2.0, abs=1e-5)
    assert volume == pytest.approx(4.0 * v / 3.0, abs=1e-5)
    assert sh.psi.max() > STOMATOCYTE_PSI
    assert abs(r[-1]) < 1e-4 and z[-1] > 0.25
    assert not crosses_itself(sh)
    assert wall_gap(sh) > 0.25


def test_crossing_is_detected_and_refused():
    """At v = 0.3 the 40-mode stomatocyte's inner pole passes below its lower pole (the
    neck is under-resolved): crosses_itself finds it, and the shape is not converged."""
    sh = stoma(0.3)
    assert section(sh)[-1, 1] < 0.0
    assert crosses_itself(sh) and not sh.converged
    assert not crosses_itself(vesicle_free_shape(0.6, "oblate"))


@pytest.mark.slow
def test_branch_ends_at_a_fold_near_0661():
    """Followed up in v the branch ends near v = 0.661 (the reduced Hessian's smallest
    eigenvalue falls to 0 there); the cases' v = 0.8 and 0.95 have no stomatocyte."""
    for v in (0.8, 0.95):
        with pytest.raises(ValueError, match="no stomatocyte") as err:
            stoma(v)
    end = float(re.search(r"ends at v = ([0-9.]+)", str(err.value)).group(1))
    assert 0.658 < end < 0.664
    with pytest.raises(ValueError, match="family"):
        vesicle_free_shape(0.6, "discocyte")
    with pytest.raises(ValueError, match="sphere"):
        free_shape(1.0, "stomatocyte")


def test_stomatocyte_far_above_at_v_065():
    """At v = 0.65 the stomatocyte exists but bends 1.1 more than the oblate and prolate."""
    sto = stoma(0.65).bending
    for family in ("prolate", "oblate"):
        assert sto - vesicle_free_shape(0.65, family, nodes=nodes(40)).bending > 1.0


def _outside(st) -> bool:
    """No membrane node inside the particle's section and no membrane segment crossing it."""
    sec = meridian(st, 721)
    part, mem = sec["particle"], sec["membrane"]
    closed = np.vstack([part, (part * [-1.0, 1.0])[::-1]])
    inside = points_in_polygon(mem[1:], closed)
    far = np.hypot(*(mem[1:] - mem[0]).T) > 0.02
    return not inside[far].any() and not segments_intersect(mem[2:], closed)


@pytest.mark.slow
def test_rigid_stomatocyte_wraps_from_its_convex_pole_to_the_rim():
    """v = 0.65, sigma-bar = 1: converged states up to the rim (f_rim = 0.777), outside the
    particle, dE_el/df = 2 gamma_eq; past the rim the membrane would enter: refused."""
    part = Particle3D.rigid_vesicle(0.65, "stomatocyte")
    st = None
    for f in (0.1, 0.3, 0.5, 0.7):
        st = solve_state3d(part, 1.0, f, guess=st)
        assert st.converged and st.resolved and _outside(st)
    h = 1e-4
    up, down = (solve_state3d(part, 1.0, 0.7 + d, guess=st) for d in (h, -h))
    assert (up.dE_el - down.dE_el) / (2 * h) == pytest.approx(2 * st.gamma_eq, rel=1e-5)
    beyond = solve_state3d(part, 1.0, 0.85, guess=st)
    assert not beyond.converged and "enters" in beyond.status


def test_elastic_stomatocyte_relaxes_out_of_its_invagination():
    """k = 1, sigma-bar = 1: from f = 0.06 on the contact makes the soft stomatocyte give up its
    invagination (its meridian no longer turns past STOMATOCYTE_PSI) and dE_el < 0, bounded
    below by k (B_oblate - B_stomatocyte) = -1.12 (the membrane's terms are >= 0)."""
    part = ElasticVesicle3D(0.65, 1.0, "stomatocyte")
    st = solve_elastic3d(part, 1.0, 0.06)
    assert st.converged
    bound = vesicle_free_shape(0.65, "oblate", nodes=nodes(40)).bending - part.free_bending()
    assert bound < st.dE_el < 0.0
    ang = np.unwrap(np.arctan2(np.diff(st.particle_z), np.diff(st.particle_r)))
    assert ang.max() < STOMATOCYTE_PSI
    assert math.isfinite(st.gamma_eq)
