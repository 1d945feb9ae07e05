"""The design question (nlp design): the design: block, the bisection in v, the CLI."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pandas as pd
import pytest
import yaml
from _helpers import nested_copy

from nlp import phases
from nlp.case import CaseError, DesignSpec, load_case, parse_case
from nlp.continuation import energy_profile
from nlp.design import bracket, design_scan
from nlp.numerics import Numerics
from nlp.particle import Particle
from nlp.style import fig4_phase

PAPER = Path(__file__).resolve().parents[1] / "cases" / "design_paper.yaml"
MESSAGE = re.compile(r"^(?P<src>[^\n]+?): (?P<path>\S+): (?P<problem>[^\n]+) "
                     r"\(got (?P<got>[^\n]*); allowed: (?P<allowed>[^\n]+)\)$")
FAST = {"wrapping": {"f_step": 0.04}, "numerics": {"modes": 16}}

# Fig. 6's anchor (docs/model.md §11): rigid v = 0.8 at sigma-bar = 2 is fully wrapped (only) above
# gamma-bar ~ 15.34, so at gamma-bar = 15.34 the threshold v is ~0.8.
ANCHOR = {
    "name": "anchor",
    "particle": {"stiffness_ratio": "rigid"},
    "membrane": {"tension": 2.0},
    "adhesion": 15.34,
    "design": {"reduced_area": {"start": 0.6, "stop": 1.0}, "tolerance": 0.01, "grid": 3},
    **FAST,
}


def with_(base: dict, **changes: object) -> dict:
    """A copy of ``base`` with ``a__b=x`` setting data["a"]["b"] (None deletes the key)."""
    return nested_copy(base, None, **changes)


def refused(data: dict, path: str) -> str:
    with pytest.raises(CaseError) as info:
        parse_case(data, source="x.yaml")
    message = str(info.value)
    match = MESSAGE.match(message)
    assert match and "\n" not in message, message
    assert match["src"] == "x.yaml" and match["path"] == path, message
    return message


def phase_of(v: float, sigma: float, gamma: float, *, modes: int, f_step: float) -> str:
    """Phase of a rigid particle at (v, sigma-bar, gamma-bar), computed without nlp.design."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prof = energy_profile(Particle(v, math.inf), sigma, f_start=f_step, f_step=f_step,
                              numerics=Numerics(modes=modes))
    return str(phases.phase_map(prof.table, [gamma])["phase"].iloc[0])


# ---------------------------------------------------------------- the design: block


def test_design_block_defaults_and_grid_placeholder() -> None:
    case = parse_case(with_(ANCHOR, design={}))
    assert case.design == DesignSpec(0.5, 1.0, 0.005, 6)
    assert case.particles[0].reduced_areas == pytest.approx((0.5, 0.6, 0.7, 0.8, 0.9, 1.0))
    assert parse_case({**ANCHOR, "design": None}).design == DesignSpec()


def test_case_without_design_still_needs_reduced_area() -> None:
    data = with_(ANCHOR)
    del data["design"]
    refused(data, "particle.reduced_area")


@pytest.mark.parametrize(("changes", "path"), [
    ({"design__reduced_area": {"start": 0.9, "stop": 0.7}}, "design.reduced_area"),
    ({"design__reduced_area": {"start": 0.8, "stop": 0.8}}, "design.reduced_area"),
    ({"design__reduced_area": {"start": 0.0, "stop": 0.8}}, "design.reduced_area.start"),
    ({"design__reduced_area": {"start": 0.5, "stop": 1.2}}, "design.reduced_area.stop"),
    ({"design__reduced_area": {"start": 0.5}}, "design.reduced_area.stop"),
    ({"design__reduced_area": {"start": 0.5, "stop": 1, "num": 3}}, "design.reduced_area.num"),
    ({"design__reduced_area": [0.5, 1.0]}, "design.reduced_area"),
    ({"design__tolerance": 0}, "design.tolerance"),
    ({"design__tolerance": -0.01}, "design.tolerance"),
    ({"design__tolerance": "small"}, "design.tolerance"),
    ({"design__grid": 1}, "design.grid"),
    ({"design__grid": 2.5}, "design.grid"),
    ({"design__steps": 3}, "design.steps"),
    ({"membrane__tension": [1.0, 2.0]}, "membrane.tension"),
    ({"membrane__tension": {"start": 1, "stop": 2, "num": 3}}, "membrane.tension"),
    ({"particle__stiffness_ratio": [1, "rigid"]}, "particle.stiffness_ratio"),
    ({"adhesion": [12, 14]}, "adhesion"),
    ({"adhesion": []}, "adhesion"),
    ({"particle__reduced_area": 0.8}, "particle.reduced_area"),
    ({"particle__shape": "ellipse"}, "particle.shape"),
])
def test_bad_design_case_refused_naming_the_key(changes: dict, path: str) -> None:
    refused(with_(ANCHOR, **changes), path)


def test_two_tensions_message_is_readable() -> None:
    message = refused(with_(ANCHOR, membrane__tension=[1.0, 2.0]), "membrane.tension")
    assert "exactly one value with design:" in message and "[1.0, 2.0]" in message


def test_design_refuses_several_particle_blocks_and_missing_adhesion() -> None:
    refused(with_(ANCHOR, particle=[{"stiffness_ratio": "rigid"}]), "particle")
    data = with_(ANCHOR)
    del data["adhesion"]
    refused(data, "adhesion")


@pytest.mark.parametrize(("units", "path"), [
    ({"tension_mN_per_m": [0.03, 0.05], "adhesion_kBT_per_nm2": 0.075},
     "units.tension_mN_per_m"),
    ({"tension_mN_per_m": 0.03, "adhesion_kBT_per_nm2": [0.05, 0.075]},
     "units.adhesion_kBT_per_nm2"),
    ({"tension_mN_per_m": 0.03, "ligand_density_per_um2": [5e3, 6e3], "bond_energy_kBT": 15},
     "units.ligand_density_per_um2"),
    ({"tension_mN_per_m": 0.03, "ligand_density_per_um2": 5e3, "bond_energy_kBT": [15, 16]},
     "units.bond_energy_kBT"),
])
def test_several_physical_values_refused(units: dict, path: str) -> None:
    data = with_(ANCHOR, membrane=None, adhesion=None,
                 units={"radius_nm": 40, "kappa_kBT": 20, **units})
    refused(data, path)


# ---------------------------------------------------------------- pure bracketing logic


def test_bracket_and_phase_categories() -> None:
    vs = [0.6, 0.7, 0.8, 0.9]
    only = bracket(vs, ["partial", "full+partial", "full", "full"], "fw_only")
    stable = bracket(vs, ["partial", "full+partial", "full", "full"], "fw_stable")
    assert (only.lo, only.hi, only.value) == (0.7, 0.8, pytest.approx(0.75))
    assert (stable.lo, stable.hi) == (0.6, 0.7)
    none = bracket(vs, ["partial"] * 4, "fw_only")
    assert math.isnan(none.value) and "not reached" in none.note
    at_start = bracket(vs, ["full"] * 4, "fw_stable")
    assert math.isnan(at_start.value) and "start" in at_start.note
    # incomplete profiles never count as wrapped; a dip is reported, the last change kept
    assert bracket(vs, ["partial", "full", "full?", "full"], "fw_only").lo == 0.8
    assert "monotonic" in bracket(vs, ["partial", "full", "partial", "full"], "fw_only").note
    assert [fig4_phase(p) for p in ("partial+partial", "partial+partial+full",
                                    "full+partial+partial", "full", "no+partial",
                                    "full?", None)] == [
        "partial", "partial+full", "full+partial", "full", "no", "other", None]


# ---------------------------------------------------------------- physics


def test_paper_example_partial_at_0_6_and_full_at_0_8() -> None:
    case = load_case(PAPER)
    assert case.tensions[0] == pytest.approx(1.165, abs=0.002)
    assert case.outputs.adhesion[0] == pytest.approx(12.0, rel=1e-12)
    assert case.units is not None and case.units.temperature_K == 298.15
    sigma, gamma = case.tensions[0], case.outputs.adhesion[0]
    low = phase_of(0.6, sigma, gamma, modes=20, f_step=0.04)
    high = phase_of(0.8, sigma, gamma, modes=20, f_step=0.04)
    assert low.split("+")[0] == "partial" and "full" not in low, low
    assert high == "full", high


def test_bisection_brackets_the_fig6_anchor(tmp_path: Path) -> None:
    case = parse_case(ANCHOR, source="anchor")
    res = design_scan(case, tmp_path)
    only, stable = res.fw_only, res.fw_stable
    assert only.found and 0.0 < only.width <= 0.01
    assert 0.6 < only.lo < only.hi < 1.0
    assert abs(only.value - 0.8) < 0.015, only          # the paper: 15.34 at v = 0.8
    assert stable.found and stable.value <= only.value + 1e-12
    # every evaluated v: not wrapped-only below the bracket, wrapped-only from its top
    table = pd.read_csv(tmp_path / "design.csv")
    assert list(table.columns[:8]) == ["v", "k", "sigma", "gamma", "phase", "stable_f",
                                       "gamma_fw_only", "gamma_fw_stable"]
    assert table["v"].is_monotonic_increasing and len(table) == len(set(table["v"])) > 3
    assert (table.loc[table["v"] <= only.lo, "phase"] != "full").all()
    assert (table.loc[table["v"] >= only.hi, "phase"] == "full").all()
    assert (tmp_path / "design.png").stat().st_size > 1000
    # independent of nlp.design: profiles on either side of the threshold
    assert phase_of(only.value - 0.02, 2.0, 15.34, modes=16, f_step=0.04) != "full"
    assert phase_of(only.value + 0.02, 2.0, 15.34, modes=16, f_step=0.04) == "full"
    # a second scan reads every profile from the cache and finds the same bracket
    again = design_scan(case, tmp_path)
    assert again.computed == 0 and again.cached == len(table)
    assert (again.fw_only.lo, again.fw_only.hi) == (only.lo, only.hi)


# ---------------------------------------------------------------- command line


def _nlp_design(tmp_path: Path, data: dict) -> subprocess.CompletedProcess:
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(data))
    return subprocess.run([sys.executable, "-m", "nlp", "design", str(path), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(("changes", "key"), [
    ({"membrane": {"tension": [1.0, 2.0]}}, "membrane.tension"),
    ({"design": {"tolerance": 0}}, "design.tolerance"),
    ({"design": {"reduced_area": {"start": 1.0, "stop": 0.5}}}, "design.reduced_area"),
])
def test_cli_refuses_bad_design_case_in_one_line(tmp_path: Path, changes: dict,
                                                 key: str) -> None:
    run = _nlp_design(tmp_path, ANCHOR | changes)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2 and len(lines) == 1, run.stderr
    assert key in lines[0] and "case.yaml" in lines[0] and "Traceback" not in run.stderr
    assert not (tmp_path / "o").exists()


def test_cli_design_needs_a_design_block(tmp_path: Path) -> None:
    data = with_(ANCHOR, particle__reduced_area=0.8)
    del data["design"]
    run = _nlp_design(tmp_path, data)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2 and len(lines) == 1 and "design" in lines[0], run.stderr
