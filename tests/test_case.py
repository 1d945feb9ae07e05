"""The YAML case schema: parsing, refusals with one-line messages, and the sweep."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from _helpers import nested_copy

from nlp.case import (
    Case,
    CaseError,
    Execution,
    Outputs,
    SweepPoint,
    Wrapping,
    ellipse_reduced_area,
    load_case,
    parse_case,
)

EXAMPLE = Path(__file__).resolve().parents[1] / "cases" / "example.yaml"
MESSAGE = re.compile(r"^(?P<src>[^\n]+?): (?P<path>\S+): (?P<problem>[^\n]+) "
                     r"\(got (?P<got>[^\n]*); allowed: (?P<allowed>[^\n]+)\)$")

BASE = {
    "name": "t",
    "particle": {"reduced_area": [0.6, 0.8], "stiffness_ratio": [0.1, 1]},
    "membrane": {"tension": [1.0, 2.0]},
    "wrapping": {"f_step": 0.01},
    "numerics": {"modes": 80, "outer": "tail"},
}


DELETE = object()


def case_with(**changes: object) -> dict:
    """A copy of BASE with keys set; ``a__b=x`` sets data["a"]["b"], the value DELETE removes."""
    return nested_copy(BASE, DELETE, **changes)


def refused(data: object, path: str, source: str = "<case>") -> re.Match:
    with pytest.raises(CaseError) as info:
        parse_case(data, source=source)
    message = str(info.value)
    assert "\n" not in message
    match = MESSAGE.match(message)
    assert match, message
    assert match["src"] == source
    assert match["path"] == path, message
    return match


def test_example_case_loads() -> None:
    case = load_case(EXAMPLE)
    assert isinstance(case, Case)
    assert case.name == "example"
    assert case.particles[0].stiffness_ratios == (1.0, math.inf)
    assert case.outputs.adhesion == tuple(float(x) for x in range(11))
    assert len(case.outputs.phase_gammas) == 81 and case.outputs.phase_gammas[1] == 0.25
    assert case.output_dir == Path("results/example")
    assert case.path == EXAMPLE


def test_minimal_case_defaults() -> None:
    case = parse_case(BASE)
    assert case.particles[0].shape == "free" and case.particles[0].aspect_ratios == ()
    assert case.outputs == Outputs() and case.execution == Execution()
    assert case.wrapping == Wrapping(f_step=0.01, f_start=0.01, shapes_at=(), branches="auto")
    assert case.units is None
    assert case.description == ""


def test_wrapping_and_numerics_default_when_left_out() -> None:
    data = {key: value for key, value in BASE.items() if key not in ("wrapping", "numerics")}
    case = parse_case(data)
    assert (case.wrapping.f_step, case.wrapping.f_start) == (0.01, 0.01)
    assert (case.numerics.modes, case.numerics.outer) == (80, "tail")


def test_sweep_order_is_v_then_k_then_sigma() -> None:
    points = parse_case(BASE).sweep()
    expected = [SweepPoint(v, k, s) for v in (0.6, 0.8) for k in (0.1, 1.0) for s in (1.0, 2.0)]
    assert points == expected
    assert points[0] == SweepPoint(0.6, 0.1, 1.0, None)
    assert points[1].sigma == 2.0 and points[2].k == 1.0 and points[4].v == 0.8


def test_list_of_particle_blocks_sweeps_their_union() -> None:
    case = parse_case(case_with(particle=[{"reduced_area": 0.8, "stiffness_ratio": [1, 5]},
                                          {"reduced_area": [1.0, 0.6], "stiffness_ratio": "rigid"}],
                                membrane__tension=1))
    assert case.sweep() == [SweepPoint(0.8, 1.0, 1.0), SweepPoint(0.8, 5.0, 1.0),
                            SweepPoint(1.0, math.inf, 1.0), SweepPoint(0.6, math.inf, 1.0)]


def test_scalar_becomes_one_element_tuple() -> None:
    case = parse_case(case_with(particle__reduced_area=0.8, membrane__tension=1))
    assert case.particles[0].reduced_areas == (0.8,) and case.tensions == (1.0,)
    assert isinstance(case.tensions[0], float)


def test_linear_and_log_ranges() -> None:
    case = parse_case(case_with(
        membrane__tension={"start": 0.1, "stop": 10, "num": 3, "spacing": "log"},
        adhesion={"start": 0, "stop": 20, "num": 5},
    ))
    assert case.tensions == pytest.approx((0.1, 1.0, 10.0), rel=1e-14)
    assert case.outputs.adhesion == (0.0, 5.0, 10.0, 15.0, 20.0)
    assert parse_case(case_with(adhesion={"start": 3, "stop": 7, "num": 1})).outputs.adhesion \
        == (3.0,)


@pytest.mark.parametrize("word", ["rigid", "inf", "Rigid", ".inf", float("inf")])
def test_rigid_spellings(word: object) -> None:
    assert parse_case(case_with(particle__stiffness_ratio=word)).particles[0].stiffness_ratios \
        == (math.inf,)


def test_yaml_spellings_of_rigid_and_exponents(tmp_path: Path) -> None:
    text = yaml.safe_dump(BASE).replace("- 0.1\n  - 1\n", "- rigid\n  - .inf\n  - inf\n")
    text = text.replace("f_step: 0.01", "f_step: 1e-2")
    (tmp_path / "c.yaml").write_text(text)
    case = load_case(tmp_path / "c.yaml")
    # the three spellings are one k, computed once
    assert case.particles[0].stiffness_ratios == (math.inf,)
    assert case.wrapping.f_step == 0.01


def test_null_reduced_area_means_no_area_constraint() -> None:
    case = parse_case(case_with(particle__reduced_area=[None, 0.9]))
    assert case.particles[0].reduced_areas == (None, 0.9)
    assert case.sweep()[0].v is None


def test_ellipse_case_sweeps_aspect_ratios() -> None:
    case = parse_case(case_with(
        particle={"shape": "ellipse", "aspect_ratio": [1, 2], "stiffness_ratio": "rigid"}))
    assert case.particles[0].shape == "ellipse" and case.particles[0].aspect_ratios == (1.0, 2.0)
    points = case.sweep()
    assert [p.aspect_ratio for p in points] == [1.0, 1.0, 2.0, 2.0]
    assert all(p.k == math.inf for p in points)
    assert points[0].v == pytest.approx(1.0, abs=1e-14)


def test_ellipse_reduced_area_matches_ramanujan_perimeter() -> None:
    for q in (1.5, 2.0, 4.0):
        h = ((q - 1) / (q + 1)) ** 2
        perimeter = math.pi * (q + 1) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))
        assert ellipse_reduced_area(q) == pytest.approx(4 * math.pi**2 * q / perimeter**2,
                                                        rel=1e-6)


def test_units_block_replaces_tension_and_adhesion() -> None:
    data = case_with(membrane=DELETE, units={
        "radius_nm": 40, "kappa_kBT": 20, "tension_mN_per_m": [0.03],
        "ligand_density_per_um2": 5e3, "bond_energy_kBT": 15})
    case = parse_case(data)
    assert case.tensions == pytest.approx((1.165,), abs=0.002)
    assert case.outputs.adhesion == pytest.approx((2 * 0.075 * 40**2 / 20,), rel=1e-12)
    cols = case.physical_columns(case.tensions[0], case.outputs.adhesion[0])
    assert cols["sigma_mN_per_m"] == 0.03
    assert cols["gamma_kBT_per_nm2"] == pytest.approx(0.075, rel=1e-12)
    assert cols["temperature_K"] == 298.15


def test_physical_columns_empty_without_units() -> None:
    assert parse_case(BASE).physical_columns(1.0, 5.0) == {}


def test_units_block_with_reduced_tension() -> None:
    data = case_with(units={"radius_nm": 40, "kappa_kBT": 20, "adhesion_kBT_per_nm2": 0.075})
    case = parse_case(data)
    assert case.tensions == (1.0, 2.0)
    assert case.outputs.adhesion == pytest.approx((12.0,))
    assert case.physical_columns(1.0)["sigma_mN_per_m"] == pytest.approx(0.03 / 1.1659, rel=1e-3)


@pytest.mark.parametrize(
    ("changes", "path"),
    [
        ({"colour": "red"}, "colour"),
        ({"particle__radius": 3}, "particle.radius"),
        ({"wrapping__f_step_size": 0.1}, "wrapping.f_step_size"),
        ({"particle__reduced_area": 1.5}, "particle.reduced_area"),
        ({"particle__reduced_area": [0.8, 0]}, "particle.reduced_area[1]"),
        ({"particle__reduced_area": {"start": 0.5, "stop": 1.5, "num": 3}},
         "particle.reduced_area"),
        ({"membrane__tension": -1}, "membrane.tension"),
        ({"membrane__tension": []}, "membrane.tension"),
        ({"membrane__tension": True}, "membrane.tension"),
        ({"membrane__tension": "1.0"}, "membrane.tension"),
        ({"membrane__tension": float("nan")}, "membrane.tension"),
        ({"membrane__tension": float("inf")}, "membrane.tension"),
        ({"membrane__tension": {"start": 0, "stop": 1, "num": 2, "spacing": "log"}},
         "membrane.tension.start"),
        ({"membrane__tension": {"start": 1, "stop": 2, "num": 0}}, "membrane.tension.num"),
        ({"membrane__tension": {"start": 1, "stop": 2, "num": 2.0}}, "membrane.tension.num"),
        ({"membrane__tension": {"start": 1, "num": 2}}, "membrane.tension.stop"),
        ({"membrane__tension": {"start": 1, "stop": 2, "num": 2, "step": 1}},
         "membrane.tension.step"),
        ({"particle__stiffness_ratio": "soft"}, "particle.stiffness_ratio"),
        ({"particle__stiffness_ratio": 0}, "particle.stiffness_ratio"),
        ({"particle__stiffness_ratio": "-inf"}, "particle.stiffness_ratio"),
        ({"particle__stiffness_ratio": DELETE}, "particle.stiffness_ratio"),
        ({"particle__reduced_area": DELETE}, "particle.reduced_area"),
        ({"particle__aspect_ratio": 2}, "particle.aspect_ratio"),
        ({"particle__shape": "square"}, "particle.shape"),
        ({"numerics__modes": 1}, "numerics.modes"),
        ({"numerics__modes": 2.5}, "numerics.modes"),
        ({"numerics__modes": True}, "numerics.modes"),
        ({"numerics__outer": "far"}, "numerics.outer"),
        ({"wrapping__f_step": 0.3}, "wrapping.f_step"),
        ({"wrapping__f_step": 0}, "wrapping.f_step"),
        ({"wrapping__f_start": 0.5}, "wrapping.f_start"),
        ({"wrapping__shapes_at": [0.5, 1.0]}, "wrapping.shapes_at[1]"),
        ({"wrapping__branches": "both"}, "wrapping.branches"),
        ({"adhesion": -1}, "adhesion"),
        ({"adhesion": [1, False]}, "adhesion[1]"),
        ({"phases": {"sigma": [1]}}, "phases.sigma"),
        ({"execution__workers": 0}, "execution.workers"),
        ({"name": "a/b"}, "name"),
        ({"name": ".."}, "name"),
        ({"name": DELETE}, "name"),
        ({"description": 3}, "description"),
        ({"particle": [0.8]}, "particle[0]"),
        ({"particle": []}, "particle"),
        ({"particle": [{"reduced_area": 0.8, "stiffness_ratio": 0}]},
         "particle[0].stiffness_ratio"),
        ({"membrane": DELETE}, "membrane.tension"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "tension_mN_per_m": 0.03}},
         "units.tension_mN_per_m"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "adhesion_kBT_per_nm2": 0.075},
          "adhesion": [1]}, "adhesion"),
        ({"units": {"radius_nm": 40}}, "units.kappa_kBT"),
        ({"units": {"radius_nm": -40, "kappa_kBT": 20}}, "units.radius_nm"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "ligand_density_per_um2": 5e3}},
         "units.bond_energy_kBT"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "adhesion_kBT_per_nm2": 0.075,
                    "ligand_density_per_um2": 5e3, "bond_energy_kBT": 15}},
         "units.ligand_density_per_um2"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "pressure": 1}}, "units.pressure"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "temperature_K": 0}}, "units.temperature_K"),
        ({"units": {"radius_nm": 40, "kappa_kBT": 20, "bond_energy_kBT": [15, -1],
                    "ligand_density_per_um2": 5e3}}, "units.bond_energy_kBT[1]"),
    ],
)
def test_bad_values_are_refused_naming_the_key(changes: dict, path: str) -> None:
    refused(case_with(**changes), path)


def test_both_tension_inputs_refused_with_readable_message() -> None:
    data = case_with(units={"radius_nm": 40, "kappa_kBT": 20, "tension_mN_per_m": 0.03})
    match = refused(data, "units.tension_mN_per_m", source="fig.yaml")
    assert "membrane.tension" in match["problem"]
    assert "exactly one of" in match["allowed"]


def test_unknown_key_message_lists_allowed_keys() -> None:
    match = refused(case_with(particle__radius=3), "particle.radius", source="x.yaml")
    assert match["problem"] == "unknown key"
    assert match["got"] == "3"
    assert match["allowed"] == "reduced_area, stiffness_ratio, shape, aspect_ratio"


def test_out_of_range_message_shows_value_and_range() -> None:
    match = refused(case_with(particle__reduced_area=1.5), "particle.reduced_area")
    assert match["got"] == "1.5"
    assert "(0, 1]" in match["allowed"]


def test_elastic_ellipse_refused() -> None:
    data = case_with(particle={"shape": "ellipse", "aspect_ratio": 2, "stiffness_ratio": 1})
    refused(data, "particle.stiffness_ratio")


def test_ellipse_with_reduced_area_refused() -> None:
    data = case_with(particle={"shape": "ellipse", "aspect_ratio": 2, "reduced_area": 0.8,
                               "stiffness_ratio": "rigid"})
    refused(data, "particle.reduced_area")


def test_ellipse_aspect_ratio_below_one_refused() -> None:
    data = case_with(particle={"shape": "ellipse", "aspect_ratio": 0.5, "stiffness_ratio": "rigid"})
    refused(data, "particle.aspect_ratio")


def test_top_level_not_a_mapping_refused() -> None:
    refused([1, 2], "<document>")


def test_missing_file_refused(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(CaseError, match=r"nope\.yaml: <document>: file not found") as info:
        load_case(path)
    assert MESSAGE.match(str(info.value))


@pytest.mark.parametrize(
    "text",
    ["name: [unclosed\n", "name: a\n  bad: indent\n", "name: a\nname: b\n", "\tname: a\n"],
)
def test_malformed_yaml_refused_on_one_line(tmp_path: Path, text: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CaseError) as info:
        load_case(path)
    message = str(info.value)
    assert "\n" not in message and "malformed YAML" in message
    assert message.startswith(f"{path}: <document>: ")
    assert MESSAGE.match(message), message


def test_empty_file_refused(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("")
    with pytest.raises(CaseError, match="expected a mapping"):
        load_case(path)


def test_yaml_booleans_are_not_numbers(tmp_path: Path) -> None:
    path = tmp_path / "b.yaml"
    path.write_text(yaml.safe_dump(BASE).replace("modes: 80", "modes: yes"))
    with pytest.raises(CaseError, match=r"numerics\.modes: not an integer \(got 'yes'"):
        load_case(path)
    path.write_text(yaml.safe_dump(BASE).replace("modes: 80", "modes: true"))
    with pytest.raises(CaseError, match=r"numerics\.modes: not an integer \(got True"):
        load_case(path)


def test_missing_ligand_partner_shows_nothing() -> None:
    data = case_with(units={"radius_nm": 40, "kappa_kBT": 20, "ligand_density_per_um2": 5e3})
    assert refused(data, "units.bond_energy_kBT")["got"] == "nothing"


def test_case_error_is_a_value_error() -> None:
    assert issubclass(CaseError, ValueError)


def test_case_is_frozen() -> None:
    case = parse_case(BASE)
    with pytest.raises(AttributeError):
        case.name = "other"  # type: ignore[misc]


def test_cache_inputs_name_every_profile_determinant() -> None:
    case = parse_case(BASE)
    inputs = case.cache_inputs(case.sweep()[0])
    assert {"v", "k", "sigma", "aspect_ratio", "f_step", "f_start", "modes", "outer",
            "branches", "shapes_at"} <= set(inputs)
    assert inputs["v"] == 0.6 and inputs["modes"] == 80


def test_geomspace_endpoints_exact() -> None:
    case = parse_case(case_with(
        membrane__tension={"start": 0.01, "stop": 100, "num": 5, "spacing": "log"}))
    assert np.allclose(case.tensions, [0.01, 0.1, 1, 10, 100], rtol=1e-13)


def test_cache_inputs_of_a_default_case_keep_their_keys() -> None:
    """A case without numerics.ipopt keeps exactly the planar keys it always had (its cached
    profiles stay valid); options set enter the key."""
    case = parse_case(BASE)
    point = case.sweep()[0]
    assert set(case.cache_inputs(point)) == {
        "v", "k", "sigma", "aspect_ratio", "shape", "f_step", "f_start", "modes", "outer",
        "branches", "shapes_at"}
    tuned = parse_case(case_with(numerics__ipopt={"tol": 1e-9, "max_iter": 300}))
    assert tuned.numerics.ipopt == (("max_iter", 300), ("tol", 1e-9))
    assert tuned.cache_inputs(point)["ipopt"] == {"max_iter": 300, "tol": 1e-9}


@pytest.mark.parametrize(("ipopt", "path", "allowed"), [
    ({"tol": 0.1}, "numerics.ipopt.tol", "a number in [1e-14, 0.0001]"),
    ({"tol": "tight"}, "numerics.ipopt.tol", "a number in [1e-14, 0.0001]"),
    ({"max_iter": 0}, "numerics.ipopt.max_iter", "an integer in [1, 100000]"),
    ({"max_iter": 10.5}, "numerics.ipopt.max_iter", "an integer in [1, 100000]"),
    ({"max_iter": True}, "numerics.ipopt.max_iter", "an integer in [1, 100000]"),
    ({"linear_solver": "ma57"}, "numerics.ipopt.linear_solver", "tol, constr_viol_tol"),
    ([1, 2], "numerics.ipopt", "keys tol, constr_viol_tol"),
])
def test_bad_ipopt_options_are_refused(ipopt: object, path: str, allowed: str) -> None:
    match = refused(case_with(numerics__ipopt=ipopt), path)
    assert match["allowed"].startswith(allowed)


def test_ipopt_options_are_planar_only() -> None:
    data = {"name": "s", "geometry": "axisymmetric", "particle": {"shape": "sphere"},
            "membrane": {"tension": [1.0]}, "numerics": {"ipopt": {"tol": 1e-9}}}
    refused(data, "numerics.ipopt")


def test_particle_blocks_are_objects_and_sweep_their_union() -> None:
    from nlp.case import ParticleBlock

    case = parse_case(case_with(particle=[
        {"reduced_area": [0.8], "stiffness_ratio": [1, "rigid"]},
        {"shape": "ellipse", "aspect_ratio": [2.0], "stiffness_ratio": "rigid"}]))
    free, ellipse = case.particles
    assert free == ParticleBlock("free", (0.8,), (1.0, math.inf), ())
    assert ellipse.shape == "ellipse" and ellipse.aspect_ratios == (2.0,)
    assert ellipse.reduced_areas == (pytest.approx(ellipse_reduced_area(2.0)),)
    assert case.sweep() == free.points(case.tensions) + ellipse.points(case.tensions)
    assert len(case.sweep()) == 3 * len(case.tensions)


def test_cache_inputs_label_each_point_with_its_own_block_shape() -> None:
    """A free block and an ellipse block: each point's key names its own shape (the first
    block's shape labelled every point before)."""
    case = parse_case(case_with(particle=[
        {"reduced_area": [0.8], "stiffness_ratio": [1]},
        {"shape": "ellipse", "aspect_ratio": [2.0], "stiffness_ratio": "rigid"}]))
    shapes = {(p.aspect_ratio is None): case.cache_inputs(p)["shape"] for p in case.sweep()}
    assert shapes == {True: "free", False: "ellipse"}


def test_the_case_holds_the_solvers_numerics_and_the_key_is_made_from_them() -> None:
    """The case's Numerics is the solver's (no CasADi needed to build it); its modes, outer
    and Ipopt options enter the key, which changes with each of them."""
    from nlp.numerics import Numerics
    from nlp.store import ProfileCache

    case = parse_case(case_with(numerics={"modes": 24, "outer": "paper",
                                          "ipopt": {"max_iter": 40}}))
    assert case.numerics == Numerics(modes=24, outer="paper", ipopt={"max_iter": 40})
    inputs = case.cache_inputs(case.sweep()[0])
    assert (inputs["modes"], inputs["outer"], inputs["ipopt"]) == (24, "paper", {"max_iter": 40})
    assert parse_case(BASE).numerics == Numerics(modes=80)
    keys = {ProfileCache.key(version="v", **c.cache_inputs(c.sweep()[0])) for c in (
        case, parse_case(BASE), parse_case(case_with(numerics={"modes": 24})),
        parse_case(case_with(numerics={"modes": 24, "outer": "paper"})))}
    assert len(keys) == 4


def test_a_case_is_made_of_its_blocks() -> None:
    """Each block of the file is one object of the library: particles, wrapping, outputs,
    execution (defaults when a block is left out)."""
    case = parse_case(case_with(wrapping={"f_step": 0.05, "shapes_at": [0.5]},
                                adhesion=[1, 2], execution={"workers": 3}))
    assert case.wrapping == Wrapping(f_step=0.05, f_start=0.05, shapes_at=(0.5,))
    assert case.outputs == Outputs(adhesion=(1.0, 2.0))
    assert case.execution == Execution(workers=3)
    assert parse_case(BASE).execution == Execution()
