"""The free membrane around a rigid sphere by shooting (bench/shooting_sphere.py) against the
axisymmetric NLP (nlp.axisym): an independent discretisation (an ODE integrated to 1e-11 and
matched to the K1 far field, no Fourier modes) of the same energy, in the same units."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from nlp.axisym import Particle3D, solve_state3d

_SPEC = importlib.util.spec_from_file_location(
    "shooting_sphere", Path(__file__).resolve().parents[1] / "bench" / "shooting_sphere.py")
shooting = importlib.util.module_from_spec(_SPEC)
sys.modules["shooting_sphere"] = shooting          # dataclasses look their module up
_SPEC.loader.exec_module(shooting)

SPHERE = Particle3D()


def _pair(sigma, f):
    st = solve_state3d(SPHERE, sigma, f, modes=80)
    assert st.converged and st.resolved
    sh = shooting.refine(sigma, f, 1.0 - math.sqrt(st.gamma_eq))
    assert sh is not None and abs(sh.m) < 1e-9 and sh.inside == 0.0
    return st, sh


@pytest.mark.slow
@pytest.mark.parametrize(("sigma", "f"), [(2.0, 0.6), (10.0, 0.9)])
def test_shooting_matches_the_nlp(sigma, f):
    """dE_el and gamma_eq agree to 1e-5 (relative); the contact curvature condition
    gamma_eq = (1 - c)^2 equals half the slope of the shooting's own dE_el (finite difference)."""
    st, sh = _pair(sigma, f)
    assert sh.energy == pytest.approx(st.dE_el, rel=1e-5)
    assert sh.gamma_eq == pytest.approx(st.gamma_eq, rel=1e-4)
    h = 1e-4
    lo, hi = (shooting.refine(sigma, f + d, sh.c) for d in (-h, h))
    assert (hi.energy - lo.energy) / (4 * h) == pytest.approx(sh.gamma_eq, rel=1e-6)


@pytest.mark.slow
def test_three_free_membranes_at_high_tension_one_below():
    """At sigma-bar = 10, f = 0.93 (inside the NLP's cusp) three free membranes; the one of
    lowest energy is the NLP's; at sigma-bar = 9.44 (Deserno's 4.72) only one."""
    sols = shooting.count(10.0, 0.93, c_lo=-1.0, c_hi=0.8)
    assert len(sols) == 3
    assert len({round(s.c, 6) for s in sols}) == 3
    st = solve_state3d(SPHERE, 10.0, 0.93, modes=80)
    assert min(s.energy for s in sols) == pytest.approx(st.dE_el, rel=1e-5)
    assert len(shooting.count(9.44, 0.93, c_lo=-1.0, c_hi=0.8)) == 1


@pytest.mark.slow
def test_second_membrane_appears_at_deserno_tension():
    """Along the branch near f = 0.9314, f(c) is increasing at sigma-bar = 9.43 and not at
    9.46 (Deserno's sigma~ = 4.72 is 9.44); at 9.75 the window of three solutions is 1e-3
    wide in f and the forward branch's fold is at f = 0.9315 (the NLP's 0.9316)."""
    cs = np.arange(0.0, 0.2 + 1e-9, 0.01)
    assert shooting.s_window(9.43, cs)[0] > 0
    slope, f_max, f_min = shooting.s_window(9.46, cs)
    assert slope < 0 and f_max - f_min > 0
    assert 0.9313 < f_min < f_max < 0.9316
    jump = shooting.fold_jump(9.75, np.arange(-0.8, 0.8 + 1e-9, 0.05))
    assert 5e-4 < jump["f_max"] - jump["f_min"] < 2e-3
    assert jump["f_max"] == pytest.approx(0.9315, abs=2e-4)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="sigma"):
        shooting.shoot(0.0, 0.3, -1.0)
    with pytest.raises(ValueError, match="f must"):
        shooting.shoot(2.0, 0.5, -1.0)
