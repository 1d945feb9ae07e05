"""The figures of the paper (Figs. 2-7, S3, S5), drawn from result tables only.

Every function takes pandas tables with the documented columns (profiles, shapes, boundaries,
phases, energy; see docs/phases.md) and returns a :class:`matplotlib.figure.Figure`; nothing
here solves anything. Figures are built with ``Figure`` directly (no pyplot, no GUI backend),
and :func:`save` writes one atomically as PNG, PDF or SVG with deterministic bytes (no
timestamps or random ids in the file). Each figure has one legend, outside the panels, that
explains every colour, line style and marker. :mod:`nlp.figures` decides which figures a
results folder gets and splits long galleries into pages.

Colours are fixed per value so that figures can be compared: :func:`k_color` for the rigidity
ratio k = kappa1/kappa2 (rigid = black), :func:`v_color` for the reduced area v and
:mod:`nlp.style` for the wrapping phases. Red is reserved for the asymmetric/tilted segments
of Fig. 2. NaN v means "no area constraint"; k = inf means rigid.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib import colormaps, rc_context
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap, to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from nlp import style
from nlp.store import write_atomic

__all__ = [
    "FORMATS", "MAX_PIXELS", "PHASES", "PHASE_COLORS", "coexistence_figure", "k_color",
    "k_label", "orientation_figure", "phase_diagram_figure", "phase_map_figure",
    "profiles_figure", "rigid_wrapping_figure", "same_area_figure", "save", "shapes_figure",
    "split_runs", "total_energy_figure", "v_color", "v_label",
]

SIGMA = "σ̄"
GAMMA = "γ̄"
EL_LABEL = r"$\Delta E_\mathrm{el}$ ($\kappa_2/a$)"
TOTAL_LABEL = r"$\Delta E$ ($\kappa_2/a$)"
#: The same for axisymmetric (3D) tables (``geometry`` column): energies in pi kappa2.
EL_LABEL_3D = r"$\Delta E_\mathrm{el}$ ($\pi\kappa_2$)"
TOTAL_LABEL_3D = r"$\Delta E$ ($\pi\kappa_2$)"


def is_axisymmetric(df: pd.DataFrame) -> bool:
    """True for a table of axisymmetric (3D) results (its ``geometry`` column)."""
    return ("geometry" in df.columns and len(df) > 0
            and bool((df["geometry"] == "axisymmetric").all()))
#: Branches drawn bold red in :func:`profiles_figure` (broken mirror symmetry).
ASYMMETRIC_BRANCHES = frozenset({"asymmetric", "tilted"})
#: The five phases of the paper's Fig. 4 (the regions of :func:`coexistence_figure`).
PHASES = style.FIG4_PHASES
#: Phase colours (the one rule of :mod:`nlp.style`).
PHASE_COLORS = style.PHASE_COLORS
ASYM_COLOR = "#d7191c"
MEMBRANE_COLOR = "#1f3b73"
PARTICLE_EDGE = "#b2182b"
PARTICLE_FACE = "#f4c7c3"
#: Output formats of :func:`save` (by the file's suffix).
FORMATS = ("png", "pdf", "svg")
#: Largest PNG side in pixels; :func:`save` lowers the resolution of bigger figures.
MAX_PIXELS = 4000
#: PNG resolution (dots per inch) unless the figure is too big for :data:`MAX_PIXELS`.
DPI = 150

_K_COLORS = {0.1: "#1f77b4", 1.0: "#2ca02c", 5.0: "#9467bd", 10.0: "#8c564b"}
_V_COLORS = {1.0: "#000000", 0.95: "#1f77b4", 0.8: "#2ca02c", 0.6: "#d62728"}
_PANEL = (3.8, 3.1)  # inches per panel
_GAP = 2.5  # a step in f larger than this many typical steps is a gap (no line across it)


# ---------------------------------------------------------------- colours and labels


def _isnan(x: object) -> bool:
    return isinstance(x, float | np.floating) and math.isnan(x)


def _same(a: float, b: float) -> bool:
    """Equal, with NaN equal to NaN."""
    return (_isnan(a) and _isnan(b)) or a == b


def _lookup(table: Mapping[float, str], x: float) -> str | None:
    for key, colour in table.items():
        if math.isclose(key, x, rel_tol=1e-9):
            return colour
    return None


def k_color(k: float) -> str:
    """Colour of rigidity ratio k, the same in every figure: rigid (inf) black; 0.1, 1, 5, 10
    blue, green, purple, brown; other k from viridis on log10 k in [-2, 2]; NaN grey."""
    k = float(k)
    if math.isnan(k):
        return "#7f7f7f"
    if math.isinf(k):
        return "#000000"
    known = _lookup(_K_COLORS, k)
    if known is not None:
        return known
    t = (min(max(math.log10(k), -2.0), 2.0) + 2.0) / 4.0 if k > 0 else 0.0
    return to_hex(colormaps["viridis"](0.1 + 0.75 * t))


def v_color(v: float) -> str:
    """Colour of reduced area v: 1, 0.95, 0.8, 0.6 black, blue, green, red; NaN (no area
    constraint) grey; others from plasma on v in [0.4, 1]."""
    v = float(v)
    if math.isnan(v):
        return "#7f7f7f"
    known = _lookup(_V_COLORS, v)
    if known is not None:
        return known
    t = min(max((v - 0.4) / 0.6, 0.0), 1.0)
    return to_hex(colormaps["plasma"](0.1 + 0.7 * t))


def k_label(k: float) -> str:
    """``rigid`` for k = inf, else ``k = 0.1``."""
    return "rigid" if math.isinf(float(k)) else f"k = {float(k):g}"


def v_label(v: float) -> str:
    """``no area constraint`` for NaN v, else ``v = 0.8``; an axisymmetric particle of the
    figure being drawn by its name (``sphere``, ``prolate q = 2``, ``oblate vesicle v = 0.9``:
    :func:`_naming`)."""
    if not math.isnan(float(v)) and round(float(v), 6) in _V_NAMES:
        return _V_NAMES[round(float(v), 6)]
    return "no area constraint" if math.isnan(float(v)) else f"v = {float(v):g}"


#: v -> name of the axisymmetric particles of the figure being drawn (set by :func:`_naming`).
_V_NAMES: dict[float, str] = {}


def _particle_names(df: pd.DataFrame) -> dict[float, str]:
    """v -> name of each axisymmetric particle of a table with the identity columns (shape,
    family, aspect_ratio); empty for planar tables."""
    cols = ["v", "shape", "family", "aspect_ratio"]
    if df is None or not is_axisymmetric(df) or any(c not in df.columns for c in cols):
        return {}
    names = {}
    for v, shape, family, q in df[cols].drop_duplicates().itertuples(index=False):
        if shape == "vesicle" and family == "lowest":    # the lowest over its families
            name = f"vesicle v = {float(v):.3g}"
        elif shape == "vesicle":
            name = f"{family} vesicle v = {float(v):.3g}"
        elif shape == "sphere":
            name = "sphere"
        else:
            name = f"{family} q = {float(q):.3g}"
        names[round(float(v), 6)] = name
    return names


def _naming(fn: Callable) -> Callable:
    """Figure functions whose first argument may be an axisymmetric table: while drawing, its
    particles are named by shape and aspect ratio instead of v."""
    @functools.wraps(fn)
    def wrapper(df, *args, **kwargs):
        _V_NAMES.clear()
        _V_NAMES.update(_particle_names(df))
        try:
            return fn(df, *args, **kwargs)
        finally:
            _V_NAMES.clear()
    return wrapper


def _sigma_label(sigma: float) -> str:
    return f"{SIGMA} = {float(sigma):g}"


# ---------------------------------------------------------------- table helpers


def _groups(df: pd.DataFrame, keys: Sequence[str]) -> Iterator[tuple[tuple, pd.DataFrame]]:
    """Groups of ``df`` by ``keys`` in sorted order, NaN keys kept (sorted last)."""
    if df.empty:
        return
    for key, group in df.groupby(list(keys), dropna=False, sort=True):
        yield (key if isinstance(key, tuple) else (key,)), group


def _unique(values: Iterable[float]) -> list[float]:
    """Sorted distinct values, NaN last (once)."""
    vals = [float(x) for x in values]
    finite = sorted({x for x in vals if not math.isnan(x)})
    return finite + ([math.nan] if any(math.isnan(x) for x in vals) else [])


def _require(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{what} table lacks columns {missing}")


def _panels(n: int, ncols: int | None = None, *, nrows: int | None = None,
            panel: tuple[float, float] = _PANEL, sharey: bool | str = False,
            sharex: bool | str = False) -> tuple[Figure, list[Axes]]:
    """A figure with ``n`` panels on a grid (at most 3 columns unless given); unused hidden."""
    n = max(n, 1)
    if nrows is None:
        ncols = ncols or min(n, 3)
        nrows = math.ceil(n / ncols)
    else:
        ncols = ncols or math.ceil(n / nrows)
    fig = Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False, sharey=sharey, sharex=sharex)
    axes = list(grid.ravel())
    for ax in axes[n:]:
        fig.delaxes(ax)
    for ax in axes[:n]:  # a panel with none below it must keep its x tick labels
        ax.tick_params(labelbottom=True)
    return fig, axes[:n]


def _same_limits(axes: Sequence[Axes], x: pd.Series, y: pd.DataFrame) -> None:
    """x from 0 to the largest x, y from 0 to 5 % above the largest finite y, in every panel
    (the axes are shared: set once, after everything is drawn)."""
    xs = x.to_numpy(float)
    ys = y.to_numpy(float)
    ys = ys[np.isfinite(ys)]
    if not axes or not np.isfinite(xs).any():
        return
    xmax = float(np.nanmax(xs))
    axes[0].set_xlim(0, xmax * 1.04 if xmax > 0 else 1.0)
    axes[0].set_ylim(0, 1.05 * float(ys.max()) if ys.size and ys.max() > 0 else 1.0)


def _grid_columns(n: int) -> int:
    """Columns of a grid of ``n`` comparable panels: 2 x 2 for four, else up to 3 per row."""
    return 2 if n == 4 else min(max(n, 1), 3)


def _empty(ax: Axes, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.5")


def _figure_legend(fig: Figure, handles: Sequence, title: str | None = None, *,
                   below: bool = False) -> None:
    """The one legend of a figure, right of the panels or (``below``) under them, in two
    columns; never on a curve."""
    if handles:
        # below a narrow figure (one panel) two columns of long labels would be cut off
        ncols = 2 if below and fig.get_figwidth() >= 6.0 else 1
        fig.legend(handles=list(handles), loc="outside lower center" if below else
                   "outside right upper", ncols=ncols, fontsize=8, frameon=False,
                   title=title, title_fontsize=8, alignment="left")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of the True runs of ``mask``."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        elif not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def split_runs(f: npt.ArrayLike, factor: float = _GAP) -> list[np.ndarray]:
    """Index arrays of the runs of sorted ``f`` without a gap: a step larger than ``factor``
    times the median step starts a new run (so no line is drawn across missing rows)."""
    f = np.asarray(f, dtype=float)
    if len(f) < 3:
        return [np.arange(len(f))]
    steps = np.diff(f)
    typical = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.0
    cuts = np.flatnonzero(steps > factor * typical) + 1 if typical > 0 else []
    return [idx for idx in np.split(np.arange(len(f)), cuts) if len(idx)]


def _curves(df: pd.DataFrame) -> Iterator[pd.DataFrame]:
    """The continuous curves of the branches in ``df``: per (branch, piece) when the table has
    a ``piece`` column, else per branch; each sorted by f and cut at gaps in f."""
    keys = ["branch", "piece"] if "piece" in df.columns else ["branch"]
    for _, g in _groups(df, keys):
        g = g.sort_values("f", kind="mergesort")
        for idx in split_runs(g["f"].to_numpy(float)):
            yield g.iloc[idx]


def _bold_segment(f: np.ndarray, y: np.ndarray, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
    """The run of rows i..j extended half-way towards its neighbours (along the polyline)."""
    xs, ys = list(f[i:j + 1]), list(y[i:j + 1])
    if i > 0:
        xs.insert(0, 0.5 * (f[i - 1] + f[i]))
        ys.insert(0, 0.5 * (y[i - 1] + y[i]))
    if j < len(f) - 1:
        xs.append(0.5 * (f[j] + f[j + 1]))
        ys.append(0.5 * (y[j] + y[j + 1]))
    return np.asarray(xs), np.asarray(ys)


# ---------------------------------------------------------------- Fig. 2 (a-c): profiles


@_naming
def profiles_figure(profiles: pd.DataFrame, *, other_branches: bool = True,
                    converged_only: bool = True,
                    v_values: Sequence[float] | None = None) -> Figure:
    """Elastic energy dE_el(f) (paper Fig. 2a-c): one panel per (v, sigma), rows sigma, columns
    v (NaN v last; ``v_values`` fixes the columns, e.g. on every page of a split figure); one
    colour per k (:func:`k_color`); panels of a row share their y range. With a single v the
    sigma panels fill a grid of up to 3 columns on one y range.

    The lowest branch (``lowest`` rows) is a solid line (gid ``lowest``); where it is
    asymmetric/tilted it is overdrawn bold red (gid ``asymmetric``, each run extended half-way
    to the neighbouring rows); its first ``full_wrap`` row is an open triangle (gid
    ``full_wrap``). With ``other_branches`` every branch is also drawn thin dotted (gid
    ``branch``), one line per continuous curve: per (branch, piece) if the table has a
    ``piece`` column, and never across a gap in f. ``converged_only`` drops rows with
    ``converged`` False. One legend for the figure, right.
    """
    _require(profiles, ["v", "k", "sigma", "f", "branch", "lowest", "dE_el", "full_wrap"],
             "profiles")
    df = profiles
    if converged_only and "converged" in df.columns:
        df = df[df["converged"].astype(bool)]
    vs = _unique(profiles["v"] if v_values is None else v_values)
    sigmas = _unique(profiles["sigma"])
    if len(vs) == 1:  # one v: the sigma-bar panels on a grid, all on one y range
        fig, axes = _panels(len(sigmas), sharey=True)
    else:
        fig, axes = _panels(len(vs) * len(sigmas), ncols=len(vs), nrows=len(sigmas),
                            sharey="row")
    ncols = len(vs) if len(vs) > 1 else min(len(sigmas), 3)
    seen = {"asym": False, "full": False, "branch": False}
    for r, sigma in enumerate(sigmas):
        for c, v in enumerate(vs):
            i = r * len(vs) + c
            ax = axes[i]
            ax.set_title(f"{v_label(v)}, {_sigma_label(sigma)}", fontsize=10)
            ax.set_xlabel("f")
            if i % ncols == 0:
                ax.set_ylabel(EL_LABEL_3D if is_axisymmetric(profiles) else EL_LABEL)
            ax.set_xlim(0, 1)
            sel = df[df["v"].map(lambda x, v=v: _same(x, v)) & (df["sigma"] == sigma)]
            if sel.empty:
                _empty(ax)
                continue
            for key, hit in _profile_panel(ax, sel, other_branches).items():
                seen[key] |= hit
    _figure_legend(fig, _profile_handles(_unique(df["k"]), seen))
    return fig


def _profile_handles(ks: Sequence[float], seen: dict[str, bool]) -> list[Line2D]:
    """The legend of :func:`profiles_figure`: one colour per k, the lowest branch and what
    ``seen`` says was drawn (all branches, asymmetric runs, full wrapping)."""
    handles: list[Line2D] = [Line2D([], [], lw=1.5, color=k_color(k), label=k_label(k))
                             for k in ks]
    handles.append(Line2D([], [], lw=1.3, color="0.3", label="lowest branch"))
    if seen["branch"]:
        handles.append(Line2D([], [], lw=0.9, ls=":", color="0.3",
                              label="all branches (dotted)"))
    if seen["asym"]:
        handles.append(Line2D([], [], lw=3.2, color=ASYM_COLOR,
                              label="lowest branch asymmetric / tilted"))
    if seen["full"]:
        handles.append(Line2D([], [], ls="none", marker="^", mfc="none", mec="0.3", ms=7,
                              label="full wrapping"))
    return handles


def _profile_panel(ax: Axes, sel: pd.DataFrame, other_branches: bool) -> dict[str, bool]:
    """Lines of one (v, sigma) panel of :func:`profiles_figure`; which line kinds it drew."""
    seen = {"asym": False, "full": False, "branch": False}
    for (k,), group in _groups(sel, ["k"]):
        colour = k_color(k)
        if other_branches:
            for curve in _curves(group):
                (line,) = ax.plot(curve["f"], curve["dE_el"], ls=":", lw=0.9, color=colour,
                                  alpha=0.6)
                line.set_gid("branch")
                seen["branch"] = True
        low = group[group["lowest"].astype(bool)].sort_values("f", kind="mergesort")
        low = low.drop_duplicates("f", keep="first")
        if low.empty:
            continue
        for n, idx in enumerate(split_runs(low["f"].to_numpy(float))):
            part = low.iloc[idx]
            f, y = part["f"].to_numpy(float), part["dE_el"].to_numpy(float)
            asym = part["branch"].isin(ASYMMETRIC_BRANCHES).to_numpy()
            if n == 0:  # dE_el -> 0 as f -> 0
                f, y, asym = np.r_[0.0, f], np.r_[0.0, y], np.r_[False, asym]
            (line,) = ax.plot(f, y, lw=1.3, color=colour, label=k_label(k))
            line.set_gid("lowest")
            for i, j in _runs(asym):
                xs, ys = _bold_segment(f, y, i, j)
                (bold,) = ax.plot(xs, ys, lw=3.2, color=ASYM_COLOR, solid_capstyle="butt",
                                  zorder=3)
                bold.set_gid("asymmetric")
                seen["asym"] = True
        full = low[low["full_wrap"].astype(bool)]
        if not full.empty:
            row = full.iloc[0]
            (tri,) = ax.plot([row["f"]], [row["dE_el"]], ls="none", marker="^", ms=8,
                             mfc="none", mec=colour, mew=1.4, zorder=4)
            tri.set_gid("full_wrap")
            seen["full"] = True
    return seen


# ---------------------------------------------------------------- Fig. 2 (d-f): shapes


def _closed(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(x) and (x[0] != x[-1] or z[0] != z[-1]):
        return np.r_[x, x[0]], np.r_[z, z[0]]
    return x, z


def _draw_state(ax: Axes, particle: npt.ArrayLike, membrane: npt.ArrayLike | None,
                crop: float, *, fill: str = PARTICLE_FACE, edge: str = PARTICLE_EDGE,
                lw: float = 1.2) -> tuple[float, float, float]:
    """Particle (filled closed contour) and membrane polyline; returns (centre x, zmin, zmax)
    of what lies within ``crop`` of the particle's centre in x."""
    p = np.asarray(particle, dtype=float).reshape(-1, 2)
    px, pz = _closed(p[:, 0], p[:, 1])
    cx = float(np.mean(p[:, 0])) if len(p) else 0.0
    zs = list(pz)
    if membrane is not None:
        m = np.asarray(membrane, dtype=float).reshape(-1, 2)
        if len(m):
            ax.plot(m[:, 0], m[:, 1], color=MEMBRANE_COLOR, lw=lw, zorder=3)
            inside = np.abs(m[:, 0] - cx) <= crop
            zs.extend(m[inside, 1])
    if len(px):
        ax.fill(px, pz, facecolor=fill, edgecolor=edge, lw=lw, zorder=2)
    zs = [z for z in zs if np.isfinite(z)] or [0.0]
    return cx, float(min(zs)), float(max(zs))


def _bare(ax: Axes) -> None:
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)


def _snapshot_fs(rows: list, f_values: Sequence[float] | None) -> list[list[float]]:
    """Per row of a shapes gallery, the f of its panels: its f values, or for each of
    ``f_values`` the nearest one."""
    row_fs = []
    for _, g in rows:
        fs = sorted(set(g["f"].astype(float)))
        if f_values is not None:
            fs = [min(fs, key=lambda x, t=t: abs(x - t)) for t in f_values]
        row_fs.append(fs)
    return row_fs


def _gallery(nrows: int, ncols: int, blocks: int, panel: float) -> tuple[Figure, np.ndarray]:
    """A figure of ``blocks`` blocks of nrows x ncols panels side by side, with fixed margins
    (in inches: a constrained layout of hundreds of panels costs seconds) and the legend."""
    gap = 0.35  # width of the space between blocks, in panels (room for the row names)
    width = max(panel * (ncols * blocks + gap * (blocks - 1)) + 0.6, 3.4)
    height = panel * nrows * 0.85 + 0.6
    fig = Figure(figsize=(width, height))
    ratios = ([1.0] * ncols + [gap]) * (blocks - 1) + [1.0] * ncols
    grid = fig.subplots(nrows, len(ratios), squeeze=False, gridspec_kw={
        "left": 0.6 / width, "right": 1.0 - 0.05 / width, "bottom": 0.05 / height,
        "top": 1.0 - 0.55 / height, "wspace": 0.08, "hspace": 0.3, "width_ratios": ratios})
    for b in range(blocks - 1):
        for ax in grid[:, (b + 1) * (ncols + 1) - 1]:
            fig.delaxes(ax)
    fig.legend(handles=[Line2D([], [], color=MEMBRANE_COLOR, lw=1.2, label="membrane"),
                        Patch(facecolor=PARTICLE_FACE, edgecolor=PARTICLE_EDGE,
                              label="particle")],
               loc="upper center", ncols=2, fontsize=8, frameon=False)
    return fig, grid


def _snapshot(ax: Axes, g: pd.DataFrame, f: float, crop: float) -> tuple:
    """Draw the state of ``g`` at ``f`` (titled with it); its box (ax, cx, zmin, zmax)."""
    snap = g[np.isclose(g["f"].astype(float), f, rtol=0, atol=1e-12)]
    part = snap[snap["part"] == "particle"][["x", "z"]].to_numpy(float)
    memb = snap[snap["part"] == "membrane"][["x", "z"]].to_numpy(float)
    ax.set_title(f"f = {f:.3g}", fontsize=8)
    return (ax, *_draw_state(ax, part, memb, crop))


@_naming
def shapes_figure(shapes: pd.DataFrame, f_values: Sequence[float] | None = None, *,
                  crop: float = 3.0, panel: float = 1.9) -> Figure:
    """Snapshots of wrapping states (paper Fig. 2d-f): rows (v, k, sigma, branch, and piece if
    the table has that column; a later piece is named e.g. ``symmetric (2)``), columns f.

    Columns: with ``f_values``, for each the row's nearest available f; without, the j-th
    smallest f of each row (rows may have different f, e.g. at full wrapping). Every panel is
    titled with its actual f, cropped to the particle centre +- ``crop`` in x, equal aspect,
    same box size in all panels; the row is named on the left. Membrane dark blue, particle
    red outline on pink (legend on top). More than 7 rows of at most 3 columns are laid out as
    two blocks side by side. :mod:`nlp.figures` draws one such page per (v, k).
    """
    _require(shapes, ["v", "k", "sigma", "f", "branch", "part", "x", "z"], "shapes")
    pieces = "piece" in shapes.columns
    rows = list(_groups(shapes, ["v", "k", "sigma", "branch", "piece"] if pieces else
                        ["v", "k", "sigma", "branch"]))
    row_fs = _snapshot_fs(rows, f_values)
    ncols = max((len(fs) for fs in row_fs), default=1)
    # a long gallery of few columns becomes two blocks side by side (a page, not a strip)
    blocks = 2 if len(rows) > 7 and ncols <= 3 else 1
    nrows = max(math.ceil(len(rows) / blocks), 1)
    fig, grid = _gallery(nrows, ncols, blocks, panel)
    boxes = []
    for r, ((v, k, sigma, branch, *piece), g) in enumerate(rows):
        block, rr = divmod(r, nrows)
        for c in range(ncols):
            ax = grid[rr, block * (ncols + 1) + c]
            _bare(ax)
            if c == 0:
                name = f"{branch} ({int(piece[0]) + 1})" if piece and piece[0] else branch
                ax.set_ylabel(f"{v_label(v)}, {k_label(k)}\n{_sigma_label(sigma)}, {name}",
                              fontsize=7)
            if c < len(row_fs[r]):
                boxes.append(_snapshot(ax, g, row_fs[r][c], crop))
    for r in range(len(rows), nrows * blocks):  # the unused end of the last block
        block, rr = divmod(r, nrows)
        for c in range(ncols):
            fig.delaxes(grid[rr, block * (ncols + 1) + c])
    if not rows:
        _empty(grid[0, 0])
    height = max((zmax - zmin for _, _, zmin, zmax in boxes), default=2.0) + 0.4
    for ax, cx, zmin, zmax in boxes:
        zc = 0.5 * (zmin + zmax)
        ax.set_xlim(cx - crop, cx + crop)
        ax.set_ylim(zc - 0.5 * height, zc + 0.5 * height)
        ax.set_aspect("equal", adjustable="box")
    return fig


# ---------------------------------------------------------------- Fig. 4: total energy


def _gamma_colours(gammas: Sequence[float]) -> dict[float, tuple]:
    cmap = colormaps["viridis"]
    return {g: cmap(0.85 * i / max(len(gammas) - 1, 1)) for i, g in enumerate(gammas)}


@_naming
def total_energy_figure(energy: pd.DataFrame) -> Figure:
    """Total energy dE(f) (paper Fig. 4): one panel per (v, k, sigma), one line per gamma-bar
    (viridis, the same colour for a gamma-bar in every panel), local minima (the states) filled
    circles (gid ``local_min``), the last row of each curve (full wrapping, or the last f
    reached) an open square (gid ``full_end``). One legend for the figure, right."""
    _require(energy, ["v", "k", "sigma", "gamma", "f", "dE", "local_min"], "energy")
    groups = list(_groups(energy, ["v", "k", "sigma"]))
    fig, axes = _panels(len(groups), panel=(4.2, 3.3))
    colours = _gamma_colours(_unique(energy["gamma"]))
    for ax, ((v, k, sigma), group) in zip(axes, groups, strict=False):
        for gamma, colour in colours.items():
            curve = group[group["gamma"] == gamma].sort_values("f", kind="mergesort")
            if curve.empty:
                continue
            for idx in split_runs(curve["f"].to_numpy(float)):
                ax.plot(curve["f"].iloc[idx], curve["dE"].iloc[idx], color=colour, lw=1.4)
            mins = curve[curve["local_min"].astype(bool)]
            (dots,) = ax.plot(mins["f"], mins["dE"], ls="none", marker="o", ms=6, color=colour,
                              zorder=4)
            dots.set_gid("local_min")
            last = curve.iloc[-1]
            (sq,) = ax.plot([last["f"]], [last["dE"]], ls="none", marker="s", ms=8, mfc="none",
                            mec=colour, mew=1.3, zorder=3)
            sq.set_gid("full_end")
        ax.axhline(0.0, color="0.75", lw=0.6, zorder=0)
        ax.set_xlabel("f")
        ax.set_ylabel(TOTAL_LABEL_3D if is_axisymmetric(energy) else TOTAL_LABEL)
        ax.set_title(f"{v_label(v)}, {k_label(k)}, {_sigma_label(sigma)}", fontsize=10)
    if not groups:
        _empty(axes[0])
    handles = [Line2D([], [], color=c, lw=1.4, label=f"{GAMMA} = {g:g}")
               for g, c in colours.items()]
    handles += [Line2D([], [], ls="none", marker="o", ms=6, color="0.3",
                       label="local minimum (a state)"),
                Line2D([], [], ls="none", marker="s", ms=7, mfc="none", mec="0.3",
                       label="end: full wrapping\n(or last f reached)")]
    _figure_legend(fig, handles, title="adhesion")
    return fig


# ---------------------------------------------------------------- Fig. 5: phase diagrams


def _select_v(df: pd.DataFrame, v: float | Sequence[float] | None) -> pd.DataFrame:
    if v is None:
        return df
    wanted = [v] if isinstance(v, int | float) else list(v)
    return df[df["v"].map(lambda x: any(_same(float(x), float(w)) for w in wanted))]


@_naming
def phase_diagram_figure(boundaries: pd.DataFrame, v: float | Sequence[float] | None = None, *,
                         coexistence: bool = True) -> Figure:
    """Wrapping phase diagram (paper Fig. 5): one panel per v (``v`` selects some; NaN = no
    area constraint) on a grid, x sigma-bar, y gamma-bar, the same axes in every panel. Per k
    (:func:`k_color`): dashed ``gamma_pw_onset`` (no -> partial, gid ``onset``), solid
    ``gamma_fw_only`` (-> full only, gid ``fw_only``), small dots on the points, NaN gaps;
    with ``coexistence`` a faint band between ``gamma_fw_metastable`` and ``gamma_fw_only``
    (gid ``coexistence``). One legend for the figure, right.
    """
    _require(boundaries, ["v", "k", "sigma", "gamma_pw_onset", "gamma_fw_only"], "boundaries")
    b = _select_v(boundaries, v)
    vs = _unique(b["v"])
    fig, axes = _panels(len(vs), ncols=_grid_columns(len(vs)), sharex=True, sharey=True)
    band = False
    for i, (ax, vv) in enumerate(zip(axes, vs, strict=False)):
        sel = b[b["v"].map(lambda x, vv=vv: _same(x, vv))]
        for (k,), g in _groups(sel, ["k"]):
            g = g.sort_values("sigma")
            colour = k_color(k)
            s = g["sigma"].to_numpy(float)
            onset = g["gamma_pw_onset"].to_numpy(float)
            only = g["gamma_fw_only"].to_numpy(float)
            (a,) = ax.plot(s, onset, ls="--", lw=1.2, color=colour, marker=".", ms=3)
            a.set_gid("onset")
            (line,) = ax.plot(s, only, ls="-", lw=1.5, color=colour, marker=".", ms=3,
                              label=k_label(k))
            line.set_gid("fw_only")
            if coexistence and "gamma_fw_metastable" in g.columns:
                meta = g["gamma_fw_metastable"].to_numpy(float)
                ok = np.isfinite(meta) & np.isfinite(only)
                if (ok & (only > meta)).any():
                    poly = ax.fill_between(s, np.where(ok, meta, np.nan),
                                           np.where(ok, np.maximum(only, meta), np.nan),
                                           color=colour, alpha=0.12, lw=0)
                    poly.set_gid("coexistence")
                    band = True
        ax.set_title(v_label(vv), fontsize=10)
        ax.set_xlabel(SIGMA)
        if i % _grid_columns(len(vs)) == 0:
            ax.set_ylabel(GAMMA)
    _same_limits(axes, b["sigma"], b[["gamma_pw_onset", "gamma_fw_only"]])
    if not vs:
        _empty(axes[0])
    handles: list[Line2D | Patch] = [Line2D([], [], lw=1.5, color=k_color(k), label=k_label(k))
                                     for k in _unique(b["k"])]
    handles += [Line2D([], [], ls="--", color="0.4", label="no | partial\n(gamma_pw_onset)"),
                Line2D([], [], ls="-", color="0.4", label="partial | full only\n"
                                                          "(gamma_fw_only)")]
    if band:
        handles.append(Patch(facecolor="0.4", alpha=0.25, lw=0,
                             label="full wrapping metastable\nor stable, not the only state"))
    _figure_legend(fig, handles)
    return fig


# ---------------------------------------------------------------- Fig. S3: coexistence

_COEX_LINES = (  # column, style, gid, legend text; the phases lie between consecutive lines
    ("gamma_pw_onset", "--", "onset", "pw_onset: above, no wrapping is not a state"),
    ("gamma_fw_metastable", ":", "fw_metastable", "fw_metastable: above, full wrapping a state"),
    ("gamma_fw_stable", "-.", "fw_stable", "fw_stable: above, full wrapping the lowest state"),
    ("gamma_fw_only", "-", "fw_only", "fw_only: above, full wrapping the only state"),
)


@_naming
def coexistence_figure(boundaries: pd.DataFrame, sigma_max: float | None = None) -> Figure:
    """Coexistence phase diagrams (paper Fig. S3): one panel per (v, k) with sigma-bar <=
    ``sigma_max``; the lines gamma_pw_onset (dashed), gamma_fw_metastable (dotted),
    gamma_fw_stable (dash-dot), gamma_fw_only (solid), gid = the name after ``gamma_``.

    The regions between consecutive lines are the phases no / partial / partial+full /
    full+partial / full from below, filled with the :mod:`nlp.style` colours. The lines are
    made monotone first (each at least the one below), so a region that closes between two
    sigma-bar values ends in a point instead of leaving a white gap. A region is named by a
    text (gid ``phase_label``) where it is widest in the middle half of the panel if it is at
    least 7 % of the panel height there; the legend names all regions that occur. Where a
    boundary is missing (incomplete profile) nothing is filled.
    """
    _require(boundaries, ["v", "k", "sigma"] + [c for c, *_ in _COEX_LINES], "boundaries")
    b = boundaries if sigma_max is None else boundaries[boundaries["sigma"] <= sigma_max]
    groups = list(_groups(b, ["v", "k"]))
    fig, axes = _panels(len(groups), panel=(3.8, 3.1))
    present: set[str] = set()
    missing = False
    for ax, ((v, k), g) in zip(axes, groups, strict=False):
        g = g.sort_values("sigma")
        s = g["sigma"].to_numpy(float)
        ys = [g[c].to_numpy(float) for c, *_ in _COEX_LINES]
        finite = np.concatenate([y[np.isfinite(y)] for y in ys])
        top = 1.15 * float(finite.max()) if finite.size else 1.0
        bounds = [np.zeros_like(s)]
        for y in ys:
            bounds.append(np.fmax(y, bounds[-1]) if np.isfinite(y).all() else
                          np.where(np.isfinite(y), np.fmax(y, bounds[-1]), np.nan))
        bounds.append(np.full_like(s, top))
        missing |= bool(np.isnan(np.concatenate(bounds)).any())
        for (_, ls, gid, _), y in zip(_COEX_LINES, ys, strict=True):
            (line,) = ax.plot(s, y, ls=ls, lw=1.3, color="0.15", marker=".", ms=3)
            line.set_gid(gid)
        span = float(s.max() - s.min()) if s.size else 0.0
        inner = ((s >= s.min() + 0.25 * span) & (s <= s.max() - 0.25 * span) if s.size
                 else s.astype(bool))
        for name, lo, hi in zip(PHASES, bounds[:-1], bounds[1:], strict=True):
            width = hi - lo
            if not (np.nan_to_num(width) > 1e-9 * top).any():
                continue
            present.add(name)
            ax.fill_between(s, lo, hi, color=PHASE_COLORS[name], alpha=0.8, lw=0)
            ok = np.isfinite(width)
            ok &= np.r_[ok[1:], True] & np.r_[True, ok[:-1]]  # not at the edge of a hole
            gap = np.where(inner & ok, width, -np.inf)
            i = int(np.argmax(gap)) if gap.size else 0
            if gap.size and gap[i] >= 0.07 * top:
                ax.text(s[i], 0.5 * (lo[i] + hi[i]), name, ha="center", va="center",
                        fontsize=8, gid="phase_label", clip_on=True)
        if s.size > 1:
            ax.set_xlim(float(s.min()), float(s.max()))
        ax.set_ylim(0, top)
        ax.set_title(f"{v_label(v)}, {k_label(k)}", fontsize=10)
        ax.set_xlabel(SIGMA)
        ax.set_ylabel(GAMMA)
    if not groups:
        _empty(axes[0])
    handles: list[Patch | Line2D] = [
        Patch(facecolor=PHASE_COLORS[p], alpha=0.8, edgecolor="0.5", lw=0.5,
              label=style.phase_legend_label(p)) for p in reversed(PHASES) if p in present]
    if missing:
        handles.append(Patch(facecolor="white", edgecolor="0.5", lw=0.5,
                             label="not filled: a boundary missing\n(incomplete profile)"))
    handles += [Line2D([], [], ls=ls, color="0.15", label=text)
                for _, ls, _, text in reversed(_COEX_LINES)]
    _figure_legend(fig, handles, title=f"phases and boundaries ({GAMMA})", below=True)
    return fig


# ---------------------------------------------------------------- Figs. 6, 7, S5: rigid


def _rigid(boundaries: pd.DataFrame) -> pd.DataFrame:
    return boundaries[np.isinf(boundaries["k"].astype(float))]


def _outline_for(outlines: Mapping[float, npt.ArrayLike], v: float) -> npt.ArrayLike | None:
    for key, xy in outlines.items():
        if _same(float(key), float(v)):
            return xy
    return None


def _shape_insets(ax: Axes, items: Sequence[tuple[str, npt.ArrayLike]], *,
                  x0: float = 0.42, y0: float = 0.04, width: float = 0.56,
                  size: float = 0.17) -> list[Axes]:
    """A row of small insets (lower right) with the filled contours of ``items`` (colour,
    xy), all at the same scale."""
    contours = [np.asarray(xy, dtype=float).reshape(-1, 2) for _, xy in items]
    span = max((float(np.ptp(c, axis=0).max()) for c in contours if len(c)), default=1.0)
    step = width / max(len(items), 1)
    insets = []
    for i, ((colour, _), c) in enumerate(zip(items, contours, strict=True)):
        ins = ax.inset_axes((x0 + i * step, y0, min(size, step), size))
        if len(c):
            x, z = _closed(c[:, 0] - c[:, 0].mean(), c[:, 1] - c[:, 1].mean())
            ins.fill(x, z, facecolor=colour, alpha=0.35, edgecolor=colour, lw=1.2)
        ins.set_xlim(-0.55 * span, 0.55 * span)
        ins.set_ylim(-0.55 * span, 0.55 * span)
        ins.set_aspect("equal")
        ins.axis("off")
        ins.set_gid("outline")
        insets.append(ins)
    return insets


def _per_v_lines(ax: Axes, b: pd.DataFrame, column: str) -> list[float]:
    """One solid line per v of ``column`` vs sigma (:func:`v_color`); returns the v drawn."""
    drawn = []
    for (v,), g in _groups(b, ["v"]):
        g = g.sort_values("sigma")
        y = g[column].to_numpy(float)
        if not np.isfinite(y).any():
            continue
        (line,) = ax.plot(g["sigma"], y, lw=1.6, marker=".", ms=3, color=v_color(v),
                          label=v_label(v))
        line.set_gid("v_line")
        drawn.append(float(v))
    return drawn


@_naming
def _rigid_figure(boundaries: pd.DataFrame, outlines: Mapping[float, npt.ArrayLike] | None,
                  column: str, title: str, xlabel: str, ylabel: str) -> Figure:
    _require(boundaries, ["v", "k", "sigma", column], "boundaries")
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    drawn = _per_v_lines(ax, _rigid(boundaries), column)
    if not drawn:
        _empty(ax, "no rigid rows")
    else:
        _figure_legend(fig, ax.get_legend_handles_labels()[0], title="reduced volume"
                       if is_axisymmetric(boundaries) else "reduced area")
    if outlines:
        # roundest first, as in the paper's Fig. 6 (NaN v, the circle, counts as 1)
        order = sorted(drawn, key=lambda v: -1.0 if math.isnan(v) else -v)
        items = [(v_color(v), xy) for v in order
                 if (xy := _outline_for(outlines, v)) is not None]
        _shape_insets(ax, items)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    return fig


def rigid_wrapping_figure(boundaries: pd.DataFrame,
                          outlines: Mapping[float, npt.ArrayLike] | None = None) -> Figure:
    """Full-wrapping boundary of rigid particles (paper Fig. 6): ``gamma_fw_only`` vs sigma-bar
    of the k = inf rows, one line per v (:func:`v_color`). ``outlines`` maps v -> (n, 2)
    particle contour, drawn as small insets (lower right, roundest first, line colour)."""
    title = ("rigid particles of revolution, same area (3D)" if is_axisymmetric(boundaries)
             else "rigid particles, same circumference")
    return _rigid_figure(boundaries, outlines, "gamma_fw_only", title, SIGMA,
                         f"{GAMMA} (full wrapping only)")


def same_area_figure(boundaries: pd.DataFrame,
                     outlines: Mapping[float, npt.ArrayLike] | None = None) -> Figure:
    """Paper Fig. S5: as :func:`rigid_wrapping_figure` for boundaries already mapped to the
    same-area convention by the caller (:func:`nlp.phases.same_area`). ``outlines`` are the
    same-circumference contours (as for Fig. 6); they are drawn scaled by 1/sqrt(v), i.e. at
    equal area."""
    if outlines:
        outlines = {v: np.asarray(xy, dtype=float) / math.sqrt(1.0 if _isnan(float(v)) else v)
                    for v, xy in outlines.items()}
    return _rigid_figure(boundaries, outlines, "gamma_fw_only", "rigid particles, same area",
                         f"{SIGMA} (same area)", f"{GAMMA} (same area, full wrapping only)")


def orientation_figure(boundaries: pd.DataFrame,
                       insets: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike]] | None = None,
                       ) -> Figure:
    """Orientation phase diagram of rigid rods (paper Fig. 7): ``gamma_perpendicular`` vs
    sigma-bar per v (k = inf rows; v without finite values skipped). Above a line the rod ends
    perpendicular. ``insets``: (title, particle_xy, membrane_xy) per configuration (e.g.
    parallel, perpendicular), drawn side by side in a strip under the plot (off the lines),
    at one scale, cropped +-3."""
    _require(boundaries, ["v", "k", "sigma", "gamma_perpendicular"], "boundaries")
    items = list(insets or [])
    fig = Figure(figsize=(6.4, 5.6 if items else 4.2), layout="constrained")
    if items:
        ax, strip = fig.subplots(2, 1, height_ratios=(3.0, 1.3))
        strip.axis("off")
    else:
        ax, strip = fig.add_subplot(), None
    drawn = _per_v_lines(ax, _rigid(boundaries), "gamma_perpendicular")
    if drawn:
        _figure_legend(fig, ax.get_legend_handles_labels()[0], title="reduced area")
    else:
        _empty(ax, "no reorientation")
    width = 1.0 / max(len(items), 1)
    boxes = []
    for i, (title, particle, membrane) in enumerate(items):
        ins = strip.inset_axes((i * width + 0.02, 0.0, width - 0.04, 0.85))
        boxes.append((ins, *_draw_state(ins, particle, membrane, 3.0, lw=0.9)))
        _bare(ins)
        ins.set_title(title, fontsize=7)
        ins.set_gid("configuration")
    height = max((zmax - zmin for _, _, zmin, zmax in boxes), default=0.0) + 0.4
    for ins, cx, zmin, zmax in boxes:  # same scale and box in every inset
        ins.set_xlim(cx - 3.0, cx + 3.0)
        zc = 0.5 * (zmin + zmax)
        ins.set_ylim(zc - 0.5 * height, zc + 0.5 * height)
        ins.set_aspect("equal", adjustable="box")
    ax.set_title("rigid rods: orientation", fontsize=10)
    ax.set_xlabel(SIGMA)
    ax.set_ylabel(f"{GAMMA} above which the rod ends perpendicular")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    return fig


# ---------------------------------------------------------------- phase maps


def _phase_codes(labels: pd.Series) -> np.ndarray:
    """Index into :data:`nlp.style.CATEGORIES` per label (NaN for no label)."""
    cats = list(style.CATEGORIES)
    return np.array([cats.index(c) if (c := style.phase_category(p)) else np.nan
                     for p in labels], dtype=float)


def _phase_cmap() -> tuple[ListedColormap, dict]:
    cmap = ListedColormap([PHASE_COLORS[c] for c in style.CATEGORIES])
    return cmap, {"cmap": cmap, "vmin": -0.5, "vmax": len(style.CATEGORIES) - 0.5}


def _text_cells(ax: Axes, text: str, nx: int, ny: int, fontsize: float) -> tuple[int, int]:
    """Half-width and half-height, in grid cells, of ``text`` written in ``ax``."""
    w_in, h_in = ax.get_position().width * ax.figure.get_figwidth(), \
        ax.get_position().height * ax.figure.get_figheight()
    tw, th = 0.6 * fontsize / 72 * len(text) + 0.05, 1.4 * fontsize / 72
    cw, ch = w_in / nx, h_in / ny  # one cell, inches; the text is centred on a cell
    return math.ceil(max(0.0, 0.5 * (tw - cw)) / cw), math.ceil(max(0.0, 0.5 * (th - ch)) / ch)


def _flood(codes: np.ndarray, seen: np.ndarray, r0: int, c0: int) -> np.ndarray:
    """The connected region (4-neighbours) of equal code around (r0, c0), marked in ``seen``."""
    ny, nx = codes.shape
    code, comp, stack = codes[r0, c0], np.zeros(codes.shape, bool), [(r0, c0)]
    seen[r0, c0] = comp[r0, c0] = True
    while stack:
        r, c = stack.pop()
        for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= rr < ny and 0 <= cc < nx and not seen[rr, cc] and codes[rr, cc] == code:
                seen[rr, cc] = comp[rr, cc] = True
                stack.append((rr, cc))
    return comp


def _label_spot(comp: np.ndarray, hw: int, hh: int) -> tuple[int, int] | None:
    """The cell nearest the region's centre where a text of half-size (hw, hh) cells fits
    inside the region ``comp``, or None."""
    ny, nx = comp.shape
    rows, cols = np.nonzero(comp)
    r_mid, c_mid = rows.mean(), cols.mean()
    for r, c in sorted(zip(rows, cols, strict=True),
                       key=lambda rc: (rc[0] - r_mid) ** 2 / ny ** 2
                       + (rc[1] - c_mid) ** 2 / nx ** 2):
        if r - hh < 0 or r + hh >= ny or c - hw < 0 or c + hw >= nx:
            continue
        if comp[r - hh:r + hh + 1, c - hw:c + hw + 1].all():
            return r, c
    return None


def _label_regions(ax: Axes, xs: np.ndarray, ys: np.ndarray, codes: np.ndarray,
                   fontsize: float = 7.0) -> None:
    """Name every connected region of equal category of the grid ``codes`` (rows y, columns
    x) by a text (gid ``phase_label``) where the text fits inside it, nearest its centre;
    regions too small for their name are left to the legend."""
    ny, nx = codes.shape
    seen = np.zeros(codes.shape, bool)
    for r0 in range(ny):
        for c0 in range(nx):
            if seen[r0, c0] or not np.isfinite(codes[r0, c0]):
                continue
            comp = _flood(codes, seen, r0, c0)
            name = style.CATEGORIES[int(codes[r0, c0])]
            hw, hh = _text_cells(ax, name, nx, ny, fontsize)
            best = _label_spot(comp, hw, hh)
            if best is not None:
                ax.text(xs[best[1]], ys[best[0]], name, ha="center", va="center",
                        fontsize=fontsize, gid="phase_label", clip_on=True)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres (half-way between neighbours; +-0.5 for one)."""
    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.r_[c - 0.5, c + 0.5]
    return np.r_[c[0] - 0.5 * (c[1] - c[0]), 0.5 * (c[1:] + c[:-1]), c[-1] + 0.5 * (c[-1] - c[-2])]


def _hatch_cells(ax: Axes, xe: np.ndarray, ye: np.ndarray, mask: np.ndarray) -> None:
    """Hatch the cells of ``mask`` (rows y, columns x; edges ``xe``, ``ye``), one rectangle per
    run of cells along x in a row (gid ``incomplete``)."""
    for i in range(mask.shape[0]):
        for j0, j1 in _runs(mask[i]):
            ax.add_patch(Rectangle((xe[j0], ye[i]), xe[j1 + 1] - xe[j0], ye[i + 1] - ye[i],
                                   fill=False, hatch="////", edgecolor="0.3", lw=0,
                                   gid="incomplete"))


def _phase_legend(fig: Figure, present: set[str], uncertain: bool, below: bool = True) -> None:
    handles: list[Patch | Line2D] = [
        Patch(facecolor=PHASE_COLORS[c], edgecolor="0.5", lw=0.5,
              label=style.phase_legend_label(c))
        for c in reversed(style.CATEGORIES) if c in present]
    if uncertain:
        handles.append(Patch(facecolor="white", hatch="////", edgecolor="0.3", lw=0.5,
                             label="incomplete profile (label ends in ?):\n"
                                   "the phase may change"))
    _figure_legend(fig, handles, title="phase (stable state first)", below=below)


@_naming
def phase_map_figure(phases: pd.DataFrame) -> Figure:
    """Phase at each (sigma-bar, gamma-bar) point: one panel per (v, k) with the same axes,
    categorical colours of :mod:`nlp.style` (every label to its category; a ``?`` suffix, i.e.
    an incomplete profile, marked with a small x). A full grid is drawn as cells (pcolormesh)
    with every region large enough named in it (gid ``phase_label``), scattered points as
    squares. With a single sigma-bar, one strip per (v, k) against gamma-bar instead. One
    legend for the figure, right, naming every category that occurs."""
    _require(phases, ["v", "k", "sigma", "gamma", "phase"], "phases")
    if len(_unique(phases["sigma"])) == 1:
        return _phase_strips(phases)
    groups = list(_groups(phases, ["v", "k"]))
    fig, axes = _panels(len(groups), panel=(3.8, 3.2), sharex=True, sharey=True)
    _, kw = _phase_cmap()
    present, uncertain = set(), False
    for i, (ax, ((v, k), g)) in enumerate(zip(axes, groups, strict=False)):
        code = _phase_codes(g["phase"])
        present |= {style.CATEGORIES[int(c)] for c in code[np.isfinite(code)]}
        table = pd.DataFrame({"sigma": g["sigma"].astype(float).to_numpy(),
                              "gamma": g["gamma"].astype(float).to_numpy(), "code": code})
        grid = table.pivot_table(index="gamma", columns="sigma", values="code", aggfunc="first")
        unsure = g["phase"].map(style.is_incomplete).to_numpy(bool)
        if grid.shape[0] >= 2 and grid.shape[1] >= 2 and len(table) == grid.size:
            xs, ys = grid.columns.to_numpy(), grid.index.to_numpy()
            ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid.to_numpy()),
                          shading="flat", **kw)
            _label_regions(ax, xs, ys, grid.to_numpy())
            unsure = table.assign(u=unsure.astype(float)).pivot_table(
                index="gamma", columns="sigma", values="u", aggfunc="first").to_numpy() > 0
            _hatch_cells(ax, _edges(xs), _edges(ys), unsure)
        else:
            ok = np.isfinite(table["code"])
            ax.scatter(table["sigma"][ok], table["gamma"][ok], c=table["code"][ok], marker="s",
                       s=30, lw=0, **kw)
            if unsure.any():
                ax.plot(table["sigma"][unsure], table["gamma"][unsure], ls="none", marker="x",
                        ms=3, mew=0.6, color="0.25")
        uncertain |= bool(unsure.any())
        ax.set_title(f"{v_label(v)}, {k_label(k)}", fontsize=10)
        ax.set_xlabel(SIGMA)
        if i % 3 == 0:
            ax.set_ylabel(GAMMA)
    if not groups:
        _empty(axes[0])
    _phase_legend(fig, present, uncertain)
    return fig


def _phase_strips(phases: pd.DataFrame) -> Figure:
    """:func:`phase_map_figure` for a single sigma-bar: x gamma-bar, one strip per (v, k)."""
    groups = list(_groups(phases, ["v", "k"]))
    sigma = float(phases["sigma"].iloc[0])
    fig = Figure(figsize=(7.5, 1.3 + 0.45 * len(groups)), layout="constrained")
    ax = fig.add_subplot()
    _, kw = _phase_cmap()
    present = set()
    gammas = np.array(_unique(phases["gamma"]))
    codes = np.full((len(groups), len(gammas)), np.nan)
    unsure = np.zeros(codes.shape, bool)
    for r, (_, g) in enumerate(groups):
        code = _phase_codes(g["phase"])
        present |= {style.CATEGORIES[int(c)] for c in code[np.isfinite(code)]}
        col = np.searchsorted(gammas, g["gamma"].astype(float).to_numpy())
        codes[r, col] = code
        unsure[r, col] = g["phase"].map(style.is_incomplete).to_numpy(bool)
    uncertain = bool(unsure.any())
    rows = np.arange(len(groups), dtype=float)
    if len(gammas) >= 2 and groups:
        ax.pcolormesh(_edges(gammas), _edges(rows), np.ma.masked_invalid(codes),
                      shading="flat", **kw)
        _label_regions(ax, gammas, rows, codes)
        _hatch_cells(ax, _edges(gammas), _edges(rows), unsure)
    else:
        _empty(ax)
    ax.set_yticks(rows, [f"{v_label(v)}, {k_label(k)}" for (v, k), _ in groups], fontsize=8)
    ax.set_ylim(-0.5, len(groups) - 0.5)
    ax.invert_yaxis()
    ax.set_xlabel(GAMMA)
    ax.set_title(f"phase against adhesion at {_sigma_label(sigma)}", fontsize=10)
    _phase_legend(fig, present, uncertain)
    return fig


# ---------------------------------------------------------------- output


def _metadata(fmt: str) -> dict[str, None]:
    """Metadata that keeps the bytes of a figure file deterministic (no dates, no versions)."""
    if fmt == "png":
        return {"Software": None}
    if fmt == "pdf":
        return {"Creator": None, "Producer": None, "CreationDate": None}
    return {"Creator": None, "Date": None}


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` atomically and close it; the format is the suffix (one of
    :data:`FORMATS`). PNG at :data:`DPI` dots per inch, less if a side would exceed
    :data:`MAX_PIXELS`. Rerunning gives the same bytes (no timestamps, fixed SVG ids).
    Returns ``path``."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    try:
        if fmt not in FORMATS:
            raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got "
                             f"{fmt or 'no suffix'!r} ({path.name})")
        side = max(fig.get_size_inches())
        dpi = min(DPI, math.floor(MAX_PIXELS / side)) if side > 0 else DPI
        with rc_context({"svg.hashsalt": "nlp", "svg.fonttype": "path"}):
            return write_atomic(path, lambda p: fig.savefig(p, dpi=dpi, format=fmt,
                                                            metadata=_metadata(fmt)))
    finally:
        if "matplotlib.pyplot" in sys.modules:
            sys.modules["matplotlib.pyplot"].close(fig)
        fig.clear()
