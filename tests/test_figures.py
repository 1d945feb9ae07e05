"""nlp.figures and `nlp plot`: every figure from the CSVs of a results folder, without the solver;
pages that fit a journal page; deterministic bytes; one phase rule (nlp.style) everywhere."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from nlp import design, figures, phases, plots, style
from nlp.store import (
    FLOAT_FORMAT,
    MANIFEST,
    check_output_set,
    file_record,
    read_manifest,
    write_csv_atomic,
)

NAN, INF = math.nan, math.inf
GAMMAS = [0.5, 3.0, 8.0]


def profile_rows(v: float, k: float, sigma: float) -> list[dict]:
    """A smooth lowest branch with g(f) = dE_el/pi = a f + b f^2 (so gamma_eq = a + 2 b f)."""
    a, b = 0.2 + 0.1 * sigma, 2.0 + sigma + (1.0 if math.isinf(k) else 0.0)
    fs = np.round(np.arange(0.05, 0.9001, 0.05), 10)
    branch = "parallel" if math.isinf(k) else "symmetric"
    return [dict(v=v, k=k, sigma=sigma, f=f, branch=branch, piece=0, lowest=True,
                 dE_el=math.pi * (a * f + b * f * f), gamma_eq=a + 2 * b * f, asymmetry=0.0,
                 tilt_deg=0.0, psi_left=0.0, psi_right=0.0, full_wrap=bool(f == fs[-1]),
                 converged=True, residual=1e-12, iterations=4, solve_s=0.01) for f in fs]


def shape_rows(v: float, k: float, sigma: float) -> list[dict]:
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    x = np.linspace(-6, 6, 30)
    rows = []
    for f in (0.3, 0.6):
        branch = "parallel" if math.isinf(k) else "symmetric"
        rows += [dict(v=v, k=k, sigma=sigma, f=f, branch=branch, part="particle", x=1.2 * c,
                      z=0.7 * s + 0.7) for c, s in zip(np.cos(t), np.sin(t), strict=True)]
        rows += [dict(v=v, k=k, sigma=sigma, f=f, branch=branch, part="membrane", x=xx,
                      z=0.1 * abs(xx)) for xx in x]
    return rows


def make_results(folder: Path, vs=(0.8, NAN), ks=(1.0, INF), sigmas=(0.25, 2.0)) -> Path:
    """A results folder as `nlp run` writes it (CSV tables only)."""
    keys = [(v, k, s) for v in vs for k in ks for s in sigmas]
    prof = pd.DataFrame([r for key in keys for r in profile_rows(*key)])
    shapes = pd.DataFrame([r for key in keys for r in shape_rows(*key)])
    tables = {"profiles": prof, "shapes": shapes, "boundaries": phases.boundaries(prof),
              "energy": phases.total_energy(prof, GAMMAS),
              "phases": phases.phase_map(prof, list(np.linspace(0, 12, 25)))}
    for name, df in tables.items():
        write_csv_atomic(df, folder / f"{name}.csv", float_format=FLOAT_FORMAT)
    return folder


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    return make_results(tmp_path_factory.mktemp("results"))


def test_tasks_follow_from_the_tables(results):
    names = [name for name, *_ in figures.figure_tasks(figures.read_results(results))]
    assert names == ["profiles", "shapes-v0.8-k1", "shapes-v0.8-rigid", "shapes-vnone-k1",
                     "shapes-vnone-rigid", "energy", "phase_diagram", "coexistence",
                     "rigid_wrapping", "same_area", "phase_map"]  # no reorientation: no Fig. 7


def test_one_tension_gives_no_sigma_figures(tmp_path):
    tables = figures.read_results(make_results(tmp_path, vs=(0.8,), ks=(1.0,), sigmas=(1.0,)))
    names = {name for name, *_ in figures.figure_tasks(tables)}
    assert names == {"profiles", "shapes-v0.8-k1", "energy", "phase_map"}


def test_long_galleries_are_split_into_pages(tmp_path):
    tables = figures.read_results(make_results(
        tmp_path, vs=(0.6, 0.8, 0.95, 1.0), ks=(1.0,), sigmas=(0.25, 0.5, 1.0, 1.5, 2.0)))
    tasks = {name: (build, args, kw) for name, build, args, kw in figures.figure_tasks(tables)}
    assert "profiles" not in tasks and {"profiles-1", "profiles-2"} <= set(tasks)
    build, args, kw = tasks["profiles-1"]
    fig = build(*args, **kw)
    assert len(fig.axes) == 12  # 3 rows of sigma x 4 columns of v
    _, args, kw = tasks["profiles-2"]
    assert len(plots.profiles_figure(*args, **kw).axes) == 8
    assert "energy" not in tasks and "energy-v0.6-k1" in tasks  # 20 panels > 12: per particle


def run_plot(results: Path, *extra: str) -> subprocess.CompletedProcess:
    code = textwrap.dedent(f"""
        import sys
        from nlp.cli import main
        rc = main(["plot", {str(results)!r}, *{list(extra)!r}])
        assert "casadi" not in sys.modules, "nlp plot imported the solver"
        sys.exit(rc)
    """)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)


def test_nlp_plot_redraws_every_figure_without_the_solver(results):
    old = results / "energy-v0.8-k1.png"  # a page of an older layout, same stem
    old.write_bytes(b"old")
    unrelated = results / "notes.png"
    unrelated.write_bytes(b"mine")
    files = {p.name: file_record(p) for p in [*results.glob("*.csv"), old]}
    (results / MANIFEST).write_text(json.dumps({"format": 1, "files": files}))
    run = run_plot(results)
    assert run.returncode == 0, run.stderr
    pngs = sorted(p.name for p in results.glob("*.png"))
    assert pngs == sorted([f"{n}.png" for n, *_ in figures.figure_tasks(
        figures.read_results(results))] + ["notes.png"])
    assert not old.exists() and unrelated.read_bytes() == b"mine"
    assert check_output_set(results) == []  # the manifest names the new figures, not the old
    assert "profiles.png" in read_manifest(results)["files"]
    assert old.name not in read_manifest(results)["files"]
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith(f"nlp: wrote {len(pngs) - 1} files to") and "profiles.png" in line
    for png in results.glob("*.png"):
        if png != unrelated:
            with Image.open(png) as img:
                assert max(img.size) <= plots.MAX_PIXELS, png.name


def test_without_shapes_csv_the_figures_that_need_it_stay(tmp_path):
    folder = make_results(tmp_path)
    (folder / "shapes.csv").unlink()
    kept = {name: folder / name for name in ("shapes-v0.8-k1.png", "rigid_wrapping.png",
                                             "same_area.png")}
    for path in kept.values():
        path.write_bytes(b"committed")
    (folder / "energy-old.png").write_bytes(b"old page")
    written = figures.redraw(folder)
    assert not set(written) & set(kept)
    assert all(path.read_bytes() == b"committed" for path in kept.values())
    assert "energy.png" in written and not (folder / "energy-old.png").exists()


def test_nlp_plot_pdf_and_svg(tmp_path):
    small = make_results(tmp_path, vs=(0.8,), ks=(1.0,), sigmas=(1.0,))
    for fmt, magic in (("pdf", b"%PDF"), ("svg", b"<?xml")):
        run = run_plot(small, "--format", fmt, "--quiet")
        assert run.returncode == 0 and not run.stderr, run.stderr
        files = list(small.glob(f"*.{fmt}"))
        assert len(files) == 4 and all(f.read_bytes().startswith(magic) for f in files)
    assert not list(small.glob("*.png"))


def test_nlp_plot_refuses_a_folder_without_tables(tmp_path):
    run = run_plot(tmp_path)
    assert run.returncode == 2
    (line,) = run.stderr.strip().splitlines()
    assert "profiles.csv" in line and str(tmp_path) in line


def test_drawing_from_memory_equals_drawing_from_the_csvs(results, tmp_path):
    """What `nlp run` draws from its tables is what `nlp plot` draws from the files."""
    tables = figures.read_results(make_results(tmp_path, vs=(0.8,), ks=(1.0,),
                                               sigmas=(1.0,)))
    prof = tables.profiles.copy()
    prof["dE_el"] = prof["dE_el"] * (1 + 1e-13)  # solver noise below the CSV precision
    figures.draw_figures(figures.ResultTables(prof, energy=tables.energy), tmp_path)
    figures.draw_figures(figures.ResultTables(tables.profiles, energy=tables.energy),
                         tmp_path / "again")
    assert len(list(tmp_path.glob("*.png"))) == 2
    for png in tmp_path.glob("*.png"):
        assert png.read_bytes() == (tmp_path / "again" / png.name).read_bytes(), png.name


# ---------------------------------------------------------------- one phase rule


@pytest.mark.parametrize("label, category", [
    ("no", "no"), ("no+partial", "no+partial"), ("no+partial+partial", "no+partial"),
    ("partial", "partial"), ("partial+partial", "partial+partial"),
    ("partial+no+partial", "partial+partial"), ("partial+full", "partial+full"),
    ("partial+partial+full", "partial+full"), ("full+partial", "full+partial"),
    ("full+partial+partial", "full+partial"), ("full", "full"), ("full?", "full"),
    ("partial+partial?", "partial+partial"), ("garbage", "other"), (None, None)])
def test_phase_category(label, category):
    assert style.phase_category(label) == category


def test_every_category_has_a_colour_and_a_name():
    assert set(style.PHASE_COLORS) == set(style.PHASE_NAMES) == set(style.CATEGORIES)
    assert len(set(style.PHASE_COLORS.values())) == len(style.CATEGORIES)
    assert set(style.FIG4_PHASES) <= set(style.CATEGORIES)
    # the Fig. 4 phase is read from the category: one rule, and it never contradicts it
    for category in style.CATEGORIES:
        fig4 = style.fig4_phase(category)
        assert fig4 in (*style.FIG4_PHASES, "other")
        assert fig4 == category or category not in style.FIG4_PHASES
    assert style.is_incomplete("full?") and not style.is_incomplete("full")


def test_design_and_phase_map_colour_a_label_alike():
    """partial+partial: the same colour in design.png and phase_map.png."""
    table = pd.DataFrame({"v": [0.6, 0.7, 0.8], "k": INF, "sigma": 1.0, "gamma": 12.0,
                          "phase": ["partial+partial", "full+partial", "full"],
                          "stable_f": 0.5, "gamma_fw_only": [14.0, 12.5, 11.0],
                          "gamma_fw_stable": [13.0, 11.5, 11.0]})
    fig = design.design_figure(table)
    strip = fig.axes[0]
    colours = [p.get_facecolor()[:3] for p in strip.patches]
    expect = [plots.PHASE_COLORS[c] for c in ("partial+partial", "full+partial", "full")]
    assert colours == [pytest.approx(to_rgb(c)) for c in expect]
