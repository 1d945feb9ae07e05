"""nlp design for axisymmetric vesicle particles: the smallest reduced volume v that is fully
wrapped. At v = 1 the rigid vesicle is the sphere, whose transitions are Deserno's closed-form
numbers (sigma-bar = 2: full wrapping stable above gamma-bar = 6.141983, the only state above
4 + 2 sqrt 3 = 7.46410)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from nlp.case import CaseError, parse_case
from nlp.design import design_scan

FW_STABLE, FW_ONLY = 6.141983, 4.0 + 2.0 * math.sqrt(3.0)

DESIGN3D = {"name": "d3", "geometry": "axisymmetric",
            "particle": {"family": "prolate", "stiffness_ratio": "rigid"},
            "membrane": {"tension": 2}, "adhesion": 7.0,
            "design": {"reduced_volume": {"start": 0.9, "stop": 1.0}, "tolerance": 0.2,
                       "grid": 2},
            "wrapping": {"f_step": 0.1}, "numerics": {"modes": 12}}


def test_the_design_block_of_an_axisymmetric_case():
    case = parse_case(DESIGN3D)
    block, = case.particles
    assert block.reduced_areas == (0.9, 1.0) and block.families == ("prolate", "prolate")
    assert case.design.v_start == 0.9 and len(case.sweep()) == 2
    for bad, key in [({"particle": {**DESIGN3D["particle"], "reduced_volume": 0.8}},
                      "particle.reduced_volume"),
                     ({"particle": {"shape": "sphere"}}, "particle.shape"),
                     ({"particle": {**DESIGN3D["particle"], "family": ["prolate", "oblate"]}},
                      "particle.family"),
                     ({"design": {"reduced_area": {"start": 0.5, "stop": 1}}},
                      "design.reduced_area"),
                     ({"membrane": {"tension": [1, 2]}}, "membrane.tension")]:
        with pytest.raises(CaseError, match=key.replace(".", r"\.") + ":"):
            parse_case({**DESIGN3D, **bad})


def test_a_rigid_vesicle_design_ends_at_the_sphere_of_deserno(tmp_path: Path):
    """v = 1 is the sphere: its row has Deserno's boundaries and is full+partial at
    gamma-bar = 7 (between them); v = 0.9, a prolate, is not fully wrapped there."""
    res = design_scan(parse_case(DESIGN3D), tmp_path)
    rows = res.table.set_index("v")
    sphere = rows.loc[1.0]
    assert sphere["gamma_fw_stable"] == pytest.approx(FW_STABLE, rel=1e-3)
    assert sphere["gamma_fw_only"] == pytest.approx(FW_ONLY, rel=1e-3)
    assert sphere["phase"] == "full+partial"
    assert not rows.loc[0.9, "phase"].startswith("full")
    assert rows.loc[0.9, "gamma_fw_stable"] > 7.0
    assert (res.fw_stable.lo, res.fw_stable.hi) == (0.9, 1.0)
    assert not res.fw_only.found                    # not even the sphere: 7 < 7.46
    assert (tmp_path / "design.csv").exists() and (tmp_path / "design.png").exists()
