"""geometry: axisymmetric in the pipeline: case keys and refusals, the 3D cache version (planar
keys unchanged), a tiny rigid-sphere run end to end against Deserno (PRE 69, 031903 (2004)),
and the geometry column of planar tables."""

from __future__ import annotations

import ast
import hashlib
import math
import re
from pathlib import Path

import pandas as pd
import pytest
import yaml

from nlp import execute
from nlp.case import CaseError, SweepPoint, parse_case, spheroid_reduced_volume
from nlp.execute import ProfileResult
from nlp.tables import COLUMNS

MESSAGE = re.compile(r"^[^\n]+?: \S+: [^\n]+ \(got [^\n]*; allowed: [^\n]+\)$")
SPHERE = {"name": "s3", "geometry": "axisymmetric", "particle": {"shape": "sphere"},
          "membrane": {"tension": [0.5, 2.0]}}
HERE = Path(execute.__file__).parent


def refused(data: dict, *words: str) -> str:
    with pytest.raises(CaseError) as err:
        parse_case(data, source="x.yaml")
    text = str(err.value)
    assert MESSAGE.match(text) and "\n" not in text, text
    for w in words:
        assert w in text, text
    return text


# ----------------------------------------------------------------------------- case keys

def test_geometry_defaults_to_planar_and_is_checked():
    planar = {"name": "p", "particle": {"reduced_area": 0.8, "stiffness_ratio": 1},
              "membrane": {"tension": 1}}
    case = parse_case(planar)
    assert case.geometry == "planar" and case.numerics.modes == 80
    assert all(p.geometry == "planar" and p.family is None for p in case.sweep())
    refused({**planar, "geometry": "spherical"}, "geometry", "planar | axisymmetric")


def test_axisymmetric_particle_blocks():
    case = parse_case(SPHERE)
    assert case.geometry == "axisymmetric" and case.numerics.modes == 40
    assert case.sweep() == [SweepPoint(1.0, math.inf, s, 1.0, "axisymmetric", None)
                            for s in (0.5, 2.0)]
    spheroids = parse_case({**SPHERE, "particle": {"shape": "spheroid", "aspect_ratio": [0.5, 2],
                                                   "stiffness_ratio": "rigid"}})
    points = spheroids.sweep()
    assert [p.aspect_ratio for p in points] == [0.5, 0.5, 2.0, 2.0]
    from nlp.axisym import Particle3D
    for p in points:   # the case's closed form is the core's reduced volume
        assert p.v == pytest.approx(Particle3D(aspect_ratio=p.aspect_ratio).reduced_volume,
                                    rel=1e-9)
    assert spheroid_reduced_volume(1.0) == 1.0 and spheroid_reduced_volume(3.0) < 1.0
    ves = parse_case({**SPHERE, "particle": {"shape": "vesicle", "reduced_volume": [0.9, 0.8],
                                             "family": "oblate", "stiffness_ratio": "rigid"}})
    assert {(p.v, p.family, p.aspect_ratio) for p in ves.sweep()} == {
        (0.9, "oblate", None), (0.8, "oblate", None)}
    soft = parse_case({**SPHERE, "particle": {"reduced_volume": [0.95, 0.8], "family": "prolate",
                                              "stiffness_ratio": [0.1, 1, 5, "rigid"]}})
    assert len(soft.sweep()) == 2 * 4 * 2 and soft.particles[0].shape == "vesicle"
    assert {p.k for p in soft.sweep()} == {0.1, 1.0, 5.0, math.inf}
    assert all(p.family == "prolate" for p in soft.sweep())
    both = parse_case({**SPHERE, "particle": [{"shape": "sphere"},
                                              {"shape": "spheroid", "aspect_ratio": 2}]})
    assert len(both.sweep()) == 4


@pytest.mark.parametrize("particle, words", [
    ({"shape": "sphere", "stiffness_ratio": 1}, ("elastic particles", "not implemented yet")),
    ({"shape": "spheroid", "aspect_ratio": 2, "stiffness_ratio": [1, "rigid"]},
     ("not implemented yet",)),
    ({"reduced_volume": 0.9, "stiffness_ratio": 1e7}, ("stiffness_ratio", "k <= 1e+06")),
    ({"reduced_volume": 1.2, "stiffness_ratio": 1}, ("reduced_volume", "(0, 1]")),
    ({"shape": "spheroid", "aspect_ratio": 20}, ("aspect_ratio", "[0.1, 10]")),
    ({"shape": "spheroid", "aspect_ratio": 0.05}, ("aspect_ratio",)),
    ({"shape": "spheroid"}, ("aspect_ratio", "missing")),
    ({"shape": "ellipse", "aspect_ratio": 2}, ("sphere | spheroid | vesicle",)),
    ({"shape": "sphere", "reduced_area": 0.8}, ("reduced_area", "unknown key")),
    ({"shape": "sphere", "aspect_ratio": 2}, ("not a key of shape: sphere",)),
    ({"shape": "vesicle", "reduced_volume": 0.9, "family": "stomatocyte"},
     ("prolate | oblate",)),
    ({"stiffness_ratio": 1}, ("shape", "missing")),
])
def test_axisymmetric_particle_refusals(particle, words):
    refused({**SPHERE, "particle": particle}, *words)


def test_axisymmetric_refusals_of_other_keys():
    refused({**SPHERE, "membrane": {"tension": [0, 1]}}, "membrane.tension", "sigma-bar = 0",
            "not implemented yet")
    refused({**SPHERE, "membrane": {"tension": 0}}, "not implemented yet")
    refused({**SPHERE, "design": {}}, "particle.shape", "only shape: vesicle")
    refused({**SPHERE, "numerics": {"outer": "tail"}}, "numerics.outer", "planar only")
    refused({**SPHERE, "wrapping": {"branches": "auto"}}, "wrapping.branches")


def test_axisymmetric_units_work_as_in_2d():
    data = {k: v for k, v in SPHERE.items() if k != "membrane"}
    case = parse_case({**data, "units": {"radius_nm": 40, "kappa_kBT": 20,
                                         "tension_mN_per_m": [0.03],
                                         "adhesion_kBT_per_nm2": [0.05]}})
    assert case.tensions == pytest.approx([1.165], rel=2e-3)   # the paper's example
    assert case.outputs.adhesion == pytest.approx([2 * 0.05 * 40**2 / 20])


# ----------------------------------------------------------------------------- cache keys

def test_planar_cache_key_does_not_hash_the_3d_code():
    assert not {"axisym.py", "continuation3d.py", "shapes3d.py", "execute3d.py"} & set(
        execute._SOLVER_FILES)
    h = hashlib.sha256()
    for name in ("fourier.py", "free_shape.py", "geometry.py", "hessian.py", "state.py",
                 "stability.py", "continuation.py", "particle.py", "validation.py", "tables.py",
                 "lowest.py", "onset.py", "stops.py", "numerics.py", "cost.py"):
        h.update((HERE / name).read_bytes())
    assert execute.solver_version() == h.hexdigest()[:16]
    planar = parse_case({"name": "p", "particle": {"reduced_area": 0.8, "stiffness_ratio": 1},
                         "membrane": {"tension": 1}})
    assert set(planar.cache_inputs(planar.sweep()[0])) == {
        "v", "k", "sigma", "aspect_ratio", "shape", "f_step", "f_start", "modes", "outer",
        "branches", "shapes_at"}
    assert execute.version_of(planar.sweep()[0]) == execute.solver_version()
    point3d = parse_case(SPHERE).sweep()[0]
    assert execute.version_of(point3d) == execute.solver_version3d() != execute.solver_version()


def test_3d_version_covers_every_module_the_3d_code_uses():
    seen, todo = set(), ["axisym.py", "continuation3d.py", "shapes3d.py", "execute3d.py"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for node in ast.walk(ast.parse((HERE / name).read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    todo.append(node.module.split(".")[0] + ".py")
                else:                                   # from . import geometry
                    todo.extend(alias.name + ".py" for alias in node.names)
    # the case and its dataclasses: their inputs are in the key (3D uses numerics.modes only)
    seen -= {"case.py", "units.py", "numerics.py"}
    assert seen <= set(execute._SOLVER_FILES_3D), seen - set(execute._SOLVER_FILES_3D)


# ----------------------------------------------------------------------------- end to end

def test_tiny_sphere_run_matches_deserno(tmp_path):
    from nlp import cli

    data = {**SPHERE, "adhesion": [3.0, 7.0], "wrapping": {"f_step": 0.02, "shapes_at": [0.5]},
            "numerics": {"modes": 20}, "phases": {"gamma": [2.0, 5.0, 8.0]}}
    path = tmp_path / "s3.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    bounds = pd.read_csv(out / "boundaries.csv").set_index("sigma")
    assert (bounds["gamma_pw_onset"] == 4.0).all()          # Deserno: 4 for every sigma-bar
    at2 = bounds.loc[2.0]
    assert at2["gamma_fw_stable"] == pytest.approx(6.141983, rel=1e-3)
    assert at2["gamma_fw_only"] == pytest.approx(7.46410, rel=1e-3)
    assert at2["gamma_fw_metastable"] == pytest.approx(2.738, rel=5e-3)
    for name in ("profiles", "boundaries", "phases", "energy", "summary", "symmetry"):
        table = pd.read_csv(out / f"{name}.csv")
        assert (table["geometry"] == "axisymmetric").all(), name
        assert (table["shape"] == "sphere").all() and (table["aspect_ratio"] == 1).all(), name
    prof = pd.read_csv(out / "profiles.csv")
    assert list(prof.columns[:len(COLUMNS)]) == COLUMNS
    full = prof[prof["full_wrap"]].set_index("sigma")["dE_el"]
    assert full[2.0] == pytest.approx(8 + 2 * 2.0, rel=1e-9)   # enveloped: 8 + 2 sigma-bar
    energy = pd.read_csv(out / "energy.csv")                   # units pi kappa2: dE_el - 2 gf
    row = energy[(energy["sigma"] == 2.0) & (energy["gamma"] == 7.0) & (energy["f"] == 1.0)]
    assert float(row["dE"].iloc[0]) == pytest.approx(12.0 - 14.0, abs=1e-9)
    shapes = pd.read_csv(out / "shapes.csv")
    assert set(shapes["part"]) == {"particle", "membrane"}
    assert (out / "shapes-v1-rigid.png").is_file() and (out / "phase_diagram.png").is_file()
    assert not (out / "same_area.png").exists()


def test_planar_tables_get_geometry_planar(tmp_path):
    """A cached planar table has no geometry column: it is written as planar."""
    from nlp.pipeline import _write_outputs

    case = parse_case({"name": "p", "particle": {"reduced_area": 1.0, "stiffness_ratio": 1},
                       "membrane": {"tension": 1.0}, "adhesion": [3.0],
                       "phases": {"gamma": [1.0, 5.0]}})
    point = case.sweep()[0]
    f = [0.0, 0.25, 0.5, 0.75, 1.0]
    rows = [{c: math.nan for c in COLUMNS} | {
        "v": 1.0, "k": 1.0, "sigma": 1.0, "f": x, "branch": "symmetric", "piece": 0,
        "lowest": True, "dE_el": math.pi * 4 * x, "gamma_eq": 4.0, "full_wrap": x == 1.0,
        "converged": True, "stop": ""} for x in f]
    res = ProfileResult(point, pd.DataFrame(rows), pd.DataFrame(), 0.0, cached=True)
    _write_outputs(case, tmp_path, [res], 1, plot=False, fmt="png")
    for name in ("profiles", "boundaries", "phases", "energy", "summary", "symmetry"):
        table = pd.read_csv(tmp_path / f"{name}.csv")
        assert (table["geometry"] == "planar").all(), name
        assert "shape" not in table.columns and "family" not in table.columns, name
    prof = pd.read_csv(tmp_path / "profiles.csv")
    assert list(prof.columns) == [*COLUMNS, "geometry"]
