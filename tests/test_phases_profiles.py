"""Phases read off computed profiles: the paper's Fig. 4 and its large-tension limit."""

import pytest

from nlp import Numerics, Particle
from nlp.continuation import energy_profile
from nlp.phases import boundaries, phase_map

FAST = Numerics(modes=20)
FIVE = ["no", "partial", "partial+full", "full+partial", "full"]


def _phase_sequence(table, gammas):
    phases = phase_map(table, gammas)["phase"].tolist()
    seq = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    return [p for p in seq if p in FIVE]


def test_all_five_phases_at_small_tension():
    """v = 0.95, k = 0.1, sigma-bar = 0.1: the paper's Fig. 4."""
    t = energy_profile(Particle(0.95, 0.1), 0.1, f_step=0.02, numerics=FAST).table
    gammas = [0.01 * i for i in range(0, 401)]
    assert _phase_sequence(t, gammas) == FIVE
    b = boundaries(t).iloc[0]
    assert b["gamma_pw_onset"] < b["gamma_fw_metastable"] < b["gamma_fw_stable"] \
        < b["gamma_fw_only"]


def test_coexistence_vanishes_at_large_tension():
    t = energy_profile(Particle(0.95, 0.1), 3.0, f_step=0.02, numerics=FAST).table
    b = boundaries(t).iloc[0]
    assert b["gamma_fw_metastable"] == pytest.approx(b["gamma_fw_only"], abs=1e-9)
    seq = _phase_sequence(t, [0.05 * i for i in range(0, 801)])
    assert "partial+full" not in seq and "full+partial" not in seq


def test_noncircular_particles_start_wrapping_well_below_one():
    for v, k in ((0.8, 1.0), (0.95, float("inf"))):
        t = energy_profile(Particle(v, k), 1.0, f_step=0.05, numerics=FAST,
                           branches="symmetric").table
        assert boundaries(t).iloc[0]["gamma_pw_onset"] < 0.5
