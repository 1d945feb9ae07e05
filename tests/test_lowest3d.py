"""The lowest-state invariant of axisymmetric (3D) profiles (nlp.continuation3d): the check with
dE_el' = 2 gamma_eq, the local search at a violation, the membrane lying on a rigid particle
beyond the adhered cap (``cover``), the sine-tail resolution test, and what stays reported."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import yaml

from nlp import axisym as ax
from nlp import continuation3d as c3
from nlp.lowest import violations

SPHERE = ax.Particle3D()
OBLATE = ax.Particle3D(aspect_ratio=1.0 / 3.0)


def test_cover_lies_on_the_particle_at_the_cap_energy():
    """A narrow-neck state (q = 1/3, sigma-bar = 5) solved with ``cover`` from a smaller f: the
    membrane lies beyond f, so dE_el is that of the ordinary state whose edge is where it
    leaves the particle (solved independently at f = f_contact), and gamma_eq is 0 there (the
    free detachment condition); at a smaller f the lying state stays feasible, so a solve from
    it ends no higher, again with gamma_eq = 0."""
    num = ax.Numerics3D(modes=40)
    st = ax.solve_state3d(OBLATE, 5.0, 0.95, numerics=num)
    lying = ax.solve_state3d(OBLATE, 5.0, 0.8, numerics=num, guess=st, cover=True)
    assert lying.converged and lying.f_contact > 0.85
    assert lying.gamma_eq == pytest.approx(0.0, abs=1e-6)
    plain = ax.solve_state3d(OBLATE, 5.0, lying.f_contact, numerics=num, guess=lying)
    assert plain.converged
    assert plain.dE_el == pytest.approx(lying.dE_el, abs=1e-6)
    assert plain.gamma_eq == pytest.approx(0.0, abs=1e-3)
    lower = ax.solve_state3d(OBLATE, 5.0, 0.7, numerics=num, guess=lying, cover=True)
    assert lower.converged and lower.dE_el <= lying.dE_el + 1e-8
    assert lower.f_contact > 0.7 and lower.gamma_eq == pytest.approx(0.0, abs=1e-6)
    sec = ax.meridian(lying)                    # the cap drawn to where the membrane leaves
    assert np.allclose(sec["contact"][-1], sec["membrane"][0], atol=1e-6)


def test_cover_changes_nothing_where_gamma_eq_is_positive():
    """On the sphere (gamma_eq > 2.7 everywhere at sigma-bar = 2) the inequality is active."""
    a = ax.solve_state3d(SPHERE, 2.0, 0.6)
    b = ax.solve_state3d(SPHERE, 2.0, 0.6, cover=True)
    assert b.f_contact == pytest.approx(0.6, abs=1e-9)
    assert b.dE_el == pytest.approx(a.dE_el, abs=1e-9)
    assert b.gamma_eq == pytest.approx(a.gamma_eq, rel=1e-6)


def test_spectral_tail_separates_resolved_states():
    """The sine tail is small on a resolved state and large where 40 modes miss gamma_eq
    (q = 1/3, sigma-bar = 1 at f = 0.92: 80 modes give 0.215, 40 modes 0.14)."""
    num = ax.Numerics3D(modes=40)
    prev = None
    for f in (0.2, 0.4, 0.6, 0.7, 0.8, 0.86, 0.92):
        prev = ax.solve_state3d(OBLATE, 1.0, f, numerics=num, guess=prev)
        if f == 0.6:
            assert c3.spectral_tail(prev) < 1e-4
    assert prev.resolved                        # the neck test alone passes it
    assert c3.spectral_tail(prev) > c3.TAIL_TOL
    fine = None
    for f in (0.2, 0.4, 0.6, 0.7, 0.8, 0.86, 0.92):
        fine = ax.solve_state3d(OBLATE, 1.0, f, numerics=ax.Numerics3D(modes=80), guess=fine)
    assert abs(fine.gamma_eq - prev.gamma_eq) > 0.03


def test_oblate_profile_ends_where_unresolved_and_is_sound():
    """q = 1/3, sigma-bar = 1: the old profile ran on to f = 0.94 with the neck test alone and
    its lowest curve rose by 0.0027 beyond the slopes (0.90 -> 0.92); now it ends at the first
    unresolved state and has no violation."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")         # no unresolved warning either
        prof = c3.energy_profile3d(OBLATE, 1.0, f_step=0.02)
    assert violations(prof.table) == [] and prof.unresolved == ()
    assert "sine tail" in prof.stops["axisymmetric"]
    last = prof.table[~prof.table["full_wrap"]]["f"].max()
    assert 0.7 < last < 0.9


def test_local_search_recovers_a_missed_state():
    """A state replaced by a higher one breaks the lowest curve (a rise, then a drop); the
    audit finds the real state again at that f (branch ``searched``)."""
    num = ax.Numerics3D(modes=20)
    grid = 0.05 + 0.1 * np.arange(9)
    solve = c3._Solver3D(SPHERE, 2.0, num)
    branches, stops = c3._branches(solve, grid, False)
    states = branches["axisymmetric"]
    f = float(grid[4])
    true = states[f]
    states[f] = dataclasses.replace(true, dE_el=true.dE_el + 0.05)
    assert violations(c3._rows(branches, stops))
    assert c3._audit(solve, grid, branches, stops) == ()
    assert branches["searched"][f].dE_el == pytest.approx(true.dE_el, abs=1e-7)


@pytest.mark.slow
def test_narrow_neck_violations_are_reported_never_hidden():
    """q = 1/3, sigma-bar = 5: the narrow-neck branch is under-resolved (its stop says so);
    every violation that stays is in ``unresolved``, the stop of the lowest branches and a
    warning, and every remaining step violation is small."""
    with pytest.warns(UserWarning, match="lowest curve unresolved"):
        prof = c3.energy_profile3d(OBLATE, 5.0, f_step=0.02)
    assert "under-resolved" in prof.stops["narrow-neck"]
    table = prof.table
    for v in violations(table):
        assert v.describe() in prof.unresolved
        assert abs(v.excess) < 0.01
    low = table[table["lowest"]]
    for text in prof.unresolved:
        assert low["stop"].str.contains(text, regex=False).all()


def test_design_of_an_axisymmetric_case_is_one_clear_line(tmp_path, capsys):
    from nlp import cli

    case = {"name": "d3", "geometry": "axisymmetric", "particle": {"shape": "sphere"},
            "membrane": {"tension": 1.0}, "adhesion": [5.0], "design": {}}
    path = tmp_path / "d3.yaml"
    path.write_text(yaml.safe_dump(case))
    assert cli.main(["design", str(path), "--out", str(tmp_path / "o")]) != 0
    err = capsys.readouterr()
    text = (err.err + err.out).strip()
    assert "\n" not in text and "design" in text and "axisymmetric" in text, text
