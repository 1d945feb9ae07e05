"""The figures of the paper (Figs. 2-7, S3, S5), drawn from result tables only.

Every function takes pandas tables with the documented columns (profiles, shapes, boundaries,
phases, energy; see the README) and returns a :class:`matplotlib.figure.Figure`; nothing here
solves anything. Figures are built with ``Figure`` directly (no pyplot, no GUI backend), and
:func:`save` writes one to PNG atomically.

Colours are fixed per value so that figures can be compared: :func:`k_color` for the rigidity
ratio k = kappa1/kappa2 (rigid = black), :func:`v_color` for the reduced area v and
:data:`PHASE_COLORS` for the wrapping phases. Red is reserved for the asymmetric/tilted
segments of Fig. 2. NaN v means "no area constraint"; k = inf means rigid.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap, to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from nlp.store import write_atomic

__all__ = [
    "PHASE_COLORS", "coexistence_figure", "k_color", "k_label", "orientation_figure",
    "phase_diagram_figure", "phase_map_figure", "profiles_figure", "rigid_wrapping_figure",
    "same_area_figure", "save", "shapes_figure", "total_energy_figure", "v_color", "v_label",
]

SIGMA = "σ̄"
GAMMA = "γ̄"
EL_LABEL = r"$\Delta E_\mathrm{el}$ ($\kappa_2/a$)"
TOTAL_LABEL = r"$\Delta E$ ($\kappa_2/a$)"
#: Branches drawn bold red in :func:`profiles_figure` (broken mirror symmetry).
ASYMMETRIC_BRANCHES = frozenset({"asymmetric", "tilted"})
#: The five phases of the paper's Fig. 4, in order of increasing adhesion.
PHASES = ("no", "partial", "partial+full", "full+partial", "full")
PHASE_COLORS: dict[str, str] = {
    "no": "#cddbe8",
    "partial": "#8fb4d9",
    "partial+full": "#fdd49e",
    "full+partial": "#f4874b",
    "full": "#41ab5d",
    "other": "#9a9a9a",
}
ASYM_COLOR = "#d7191c"
MEMBRANE_COLOR = "#1f3b73"
PARTICLE_EDGE = "#b2182b"
PARTICLE_FACE = "#f4c7c3"

_K_COLORS = {0.1: "#1f77b4", 1.0: "#2ca02c", 5.0: "#9467bd", 10.0: "#8c564b"}
_V_COLORS = {1.0: "#000000", 0.95: "#1f77b4", 0.8: "#2ca02c", 0.6: "#d62728"}
_PANEL = (3.8, 3.1)  # inches per panel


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
    """``no area constraint`` for NaN v, else ``v = 0.8``."""
    return "no area constraint" if math.isnan(float(v)) else f"v = {float(v):g}"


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
            panel: tuple[float, float] = _PANEL) -> tuple[Figure, list[Axes]]:
    """A figure with ``n`` panels on a grid (at most 3 columns unless given); unused hidden."""
    n = max(n, 1)
    if nrows is None:
        ncols = ncols or min(n, 3)
        nrows = math.ceil(n / ncols)
    else:
        ncols = ncols or math.ceil(n / nrows)
    fig = Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False)
    axes = list(grid.ravel())
    for ax in axes[n:]:
        fig.delaxes(ax)
    return fig, axes[:n]


def _empty(ax: Axes, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.5")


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


def profiles_figure(profiles: pd.DataFrame, *, other_branches: bool = True,
                    converged_only: bool = True) -> Figure:
    """Elastic energy dE_el(f) (paper Fig. 2a-c): one panel per (v, sigma), rows sigma, columns
    v (NaN v last); one line per k (:func:`k_color`).

    The lowest branch (``lowest`` rows) is a thin line (gid ``lowest``); where it is
    asymmetric/tilted it is overdrawn bold red (gid ``asymmetric``, each run extended half-way
    to the neighbouring rows); its first ``full_wrap`` row is an open triangle (gid
    ``full_wrap``). With ``other_branches`` every branch is also drawn faint dotted (gid
    ``branch``). ``converged_only`` drops rows with ``converged`` False.
    """
    _require(profiles, ["v", "k", "sigma", "f", "branch", "lowest", "dE_el", "full_wrap"],
             "profiles")
    df = profiles
    if converged_only and "converged" in df.columns:
        df = df[df["converged"].astype(bool)]
    vs, sigmas = _unique(profiles["v"]), _unique(profiles["sigma"])
    fig, axes = _panels(len(vs) * len(sigmas), ncols=len(vs), nrows=len(sigmas))
    for r, sigma in enumerate(sigmas):
        for c, v in enumerate(vs):
            ax = axes[r * len(vs) + c]
            ax.set_title(f"{v_label(v)}, {_sigma_label(sigma)}", fontsize=10)
            ax.set_xlabel("f")
            ax.set_ylabel(EL_LABEL)
            ax.set_xlim(0, 1)
            sel = df[df["v"].map(lambda x, v=v: _same(x, v)) & (df["sigma"] == sigma)]
            if sel.empty:
                _empty(ax)
                continue
            _profile_panel(ax, sel, other_branches)
    return fig


def _profile_panel(ax: Axes, sel: pd.DataFrame, other_branches: bool) -> None:
    """Lines of one (v, sigma) panel of :func:`profiles_figure`."""
    handles: list[Line2D] = []
    any_asym = any_full = False
    for (k,), group in _groups(sel, ["k"]):
        colour = k_color(k)
        if other_branches:
            for _, br in _groups(group, ["branch"]):
                br = br.sort_values("f")
                (line,) = ax.plot(br["f"], br["dE_el"], ls=":", lw=0.9, color=colour,
                                  alpha=0.55)
                line.set_gid("branch")
        low = group[group["lowest"].astype(bool)].sort_values("f")
        if low.empty:
            continue
        f, y = low["f"].to_numpy(float), low["dE_el"].to_numpy(float)
        f, y = np.r_[0.0, f], np.r_[0.0, y]  # dE_el -> 0 as f -> 0
        (line,) = ax.plot(f, y, lw=1.3, color=colour, label=k_label(k))
        line.set_gid("lowest")
        handles.append(line)
        asym = np.r_[False, low["branch"].isin(ASYMMETRIC_BRANCHES).to_numpy()]
        for i, j in _runs(asym):
            xs, ys = _bold_segment(f, y, i, j)
            (bold,) = ax.plot(xs, ys, lw=3.2, color=ASYM_COLOR, solid_capstyle="butt",
                              zorder=3)
            bold.set_gid("asymmetric")
            any_asym = True
        full = low[low["full_wrap"].astype(bool)]
        if not full.empty:
            row = full.iloc[0]
            (tri,) = ax.plot([row["f"]], [row["dE_el"]], ls="none", marker="^", ms=8,
                             mfc="none", mec=colour, mew=1.4, zorder=4)
            tri.set_gid("full_wrap")
            any_full = True
    if any_asym:
        handles.append(Line2D([], [], lw=3.2, color=ASYM_COLOR, label="asymmetric"))
    if any_full:
        handles.append(Line2D([], [], ls="none", marker="^", mfc="none", mec="0.3",
                              label="full wrapping"))
    ax.legend(handles=handles, fontsize=8, loc="upper left", frameon=False)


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


def shapes_figure(shapes: pd.DataFrame, f_values: Sequence[float] | None = None, *,
                  crop: float = 3.0, panel: float = 1.9) -> Figure:
    """Snapshots of wrapping states (paper Fig. 2d-f): rows (v, k, sigma, branch), columns f.

    Columns: with ``f_values``, for each the row's nearest available f; without, the j-th
    smallest f of each row (rows may have different f, e.g. at full wrapping). Every panel is
    titled with its actual f, cropped to the particle centre +- ``crop`` in x, equal aspect,
    same box size in all panels; the row is named on the left. Membrane dark blue, particle
    red outline on pink.
    """
    _require(shapes, ["v", "k", "sigma", "f", "branch", "part", "x", "z"], "shapes")
    rows = list(_groups(shapes, ["v", "k", "sigma", "branch"]))
    row_fs = []
    for _, g in rows:
        fs = sorted(set(g["f"].astype(float)))
        if f_values is not None:
            fs = [min(fs, key=lambda x, t=t: abs(x - t)) for t in f_values]
        row_fs.append(fs)
    ncols = max((len(fs) for fs in row_fs), default=1)
    nrows = max(len(rows), 1)
    width, height = panel * ncols + 0.6, panel * nrows * 0.85 + 0.3
    # fixed margins (in inches): a constrained layout of hundreds of panels costs seconds
    fig = Figure(figsize=(width, height))
    grid = fig.subplots(nrows, ncols, squeeze=False, gridspec_kw={
        "left": 0.6 / width, "right": 1.0 - 0.05 / width, "bottom": 0.05 / height,
        "top": 1.0 - 0.25 / height, "wspace": 0.08, "hspace": 0.3})
    boxes = []
    for r, ((v, k, sigma, branch), g) in enumerate(rows):
        for c in range(ncols):
            ax = grid[r, c]
            _bare(ax)
            if c == 0:
                ax.set_ylabel(f"{v_label(v)}, {k_label(k)}\n{_sigma_label(sigma)}, {branch}",
                              fontsize=7)
            if c >= len(row_fs[r]):
                continue
            f = row_fs[r][c]
            snap = g[np.isclose(g["f"].astype(float), f, rtol=0, atol=1e-12)]
            part = snap[snap["part"] == "particle"][["x", "z"]].to_numpy(float)
            memb = snap[snap["part"] == "membrane"][["x", "z"]].to_numpy(float)
            boxes.append((ax, *_draw_state(ax, part, memb, crop)))
            ax.set_title(f"f = {f:.3g}", fontsize=8)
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


def total_energy_figure(energy: pd.DataFrame, phases: pd.DataFrame | None = None) -> Figure:
    """Total energy dE(f) (paper Fig. 4): one panel per (v, k, sigma), one line per gamma-bar
    (viridis, labelled), local minima solid circles (gid ``local_min``), the last row of each
    curve (full wrapping, or the last f reached) an open square (gid ``full_end``).

    ``phases`` (optional, a :func:`nlp.phases.phase_map` table at the same gammas) adds the
    phase name to each label.
    """
    _require(energy, ["v", "k", "sigma", "gamma", "f", "dE", "local_min"], "energy")
    groups = list(_groups(energy, ["v", "k", "sigma"]))
    fig, axes = _panels(len(groups), panel=(4.6, 3.6))
    for ax, ((v, k, sigma), group) in zip(axes, groups, strict=False):
        gammas = _unique(group["gamma"])
        cmap = colormaps["viridis"]
        for i, gamma in enumerate(gammas):
            curve = group[group["gamma"] == gamma].sort_values("f")
            colour = cmap(0.85 * i / max(len(gammas) - 1, 1))
            label = f"{GAMMA} = {gamma:g}"
            if phases is not None:
                name = _phase_at(phases, v, k, sigma, gamma)
                if name:
                    label += f" ({name})"
            ax.plot(curve["f"], curve["dE"], color=colour, lw=1.4, label=label)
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
        ax.set_ylabel(TOTAL_LABEL)
        ax.set_title(f"{v_label(v)}, {k_label(k)}, {_sigma_label(sigma)}", fontsize=10)
        ax.legend(fontsize=7, frameon=False, loc="best")
    if not groups:
        _empty(axes[0])
    return fig


def _phase_at(phases: pd.DataFrame, v: float, k: float, sigma: float, gamma: float) -> str:
    sel = phases[phases["v"].map(lambda x: _same(x, v)) & (phases["k"] == k)
                 & (phases["sigma"] == sigma) & np.isclose(phases["gamma"], gamma)]
    return "" if sel.empty or sel.iloc[0]["phase"] is None else str(sel.iloc[0]["phase"])


# ---------------------------------------------------------------- Fig. 5: phase diagrams


def _select_v(df: pd.DataFrame, v: float | Sequence[float] | None) -> pd.DataFrame:
    if v is None:
        return df
    wanted = [v] if isinstance(v, int | float) else list(v)
    return df[df["v"].map(lambda x: any(_same(float(x), float(w)) for w in wanted))]


def phase_diagram_figure(boundaries: pd.DataFrame, v: float | Sequence[float] | None = None, *,
                         coexistence: bool = True) -> Figure:
    """Wrapping phase diagram (paper Fig. 5): one panel per v (``v`` selects some; NaN = no
    area constraint), x sigma-bar, y gamma-bar. Per k (:func:`k_color`): dashed
    ``gamma_pw_onset`` (no -> partial, gid ``onset``), solid ``gamma_fw_only`` (-> full only,
    gid ``fw_only``), small dots on the points, NaN gaps; with ``coexistence`` a faint band
    between ``gamma_fw_metastable`` and ``gamma_fw_only``. Legend per panel: k, line styles.
    """
    _require(boundaries, ["v", "k", "sigma", "gamma_pw_onset", "gamma_fw_only"], "boundaries")
    b = _select_v(boundaries, v)
    vs = _unique(b["v"])
    fig, axes = _panels(len(vs), ncols=min(len(vs), 4) or 1)
    for ax, vv in zip(axes, vs, strict=False):
        sel = b[b["v"].map(lambda x, vv=vv: _same(x, vv))]
        handles = []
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
            handles.append(line)
            if coexistence and "gamma_fw_metastable" in g.columns:
                meta = g["gamma_fw_metastable"].to_numpy(float)
                ok = np.isfinite(meta) & np.isfinite(only) & (only > meta)
                if ok.any():
                    ax.fill_between(s, meta, only, where=ok, color=colour, alpha=0.1, lw=0,
                                    interpolate=False)
        handles += [Line2D([], [], ls="--", color="0.4", label="no | partial"),
                    Line2D([], [], ls="-", color="0.4", label="partial | full")]
        ax.legend(handles=handles, fontsize=7, frameon=False, loc="upper left")
        ax.set_title(v_label(vv), fontsize=10)
        ax.set_xlabel(SIGMA)
        ax.set_ylabel(GAMMA)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
    if not vs:
        _empty(axes[0])
    return fig


# ---------------------------------------------------------------- Fig. S3: coexistence

_COEX_LINES = (  # column, style, name; the phases lie between consecutive lines
    ("gamma_pw_onset", "--", "onset"),
    ("gamma_fw_metastable", ":", "fw_metastable"),
    ("gamma_fw_stable", "-.", "fw_stable"),
    ("gamma_fw_only", "-", "fw_only"),
)


def coexistence_figure(boundaries: pd.DataFrame, sigma_max: float | None = None) -> Figure:
    """Coexistence phase diagrams (paper Fig. S3): one panel per (v, k) with sigma-bar <=
    ``sigma_max``; the lines gamma_pw_onset (dashed), gamma_fw_metastable (dotted),
    gamma_fw_stable (dash-dot), gamma_fw_only (solid), gid = the name after ``gamma_``.
    The regions between consecutive lines are filled with :data:`PHASE_COLORS` (no / partial /
    partial+full / full+partial / full from below) and, where wide enough (>= 7 % of the
    panel height), named by a text (gid ``phase_label``) where widest, away from the edges.
    One legend for the figure (phases and line styles), right.
    """
    _require(boundaries, ["v", "k", "sigma"] + [c for c, _, _ in _COEX_LINES], "boundaries")
    b = boundaries if sigma_max is None else boundaries[boundaries["sigma"] <= sigma_max]
    groups = list(_groups(b, ["v", "k"]))
    fig, axes = _panels(len(groups), panel=(4.0, 3.3))
    for ax, ((v, k), g) in zip(axes, groups, strict=False):
        g = g.sort_values("sigma")
        s = g["sigma"].to_numpy(float)
        ys = [g[c].to_numpy(float) for c, _, _ in _COEX_LINES]
        finite = np.concatenate([y[np.isfinite(y)] for y in ys])
        top = 1.2 * float(finite.max()) if finite.size else 1.0
        bounds = [np.zeros_like(s), *ys, np.full_like(s, top)]
        for (_, ls, gid), y in zip(_COEX_LINES, ys, strict=True):
            (line,) = ax.plot(s, y, ls=ls, lw=1.3, color="0.15")
            line.set_gid(gid)
        span = float(s.max() - s.min()) if s.size else 0.0
        inner = (s >= s.min() + 0.12 * span) & (s <= s.max() - 0.12 * span) if s.size else s
        for name, lo, hi in zip(PHASES, bounds[:-1], bounds[1:], strict=True):
            ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
            if not ok.any():
                continue
            ax.fill_between(s, lo, hi, where=ok, color=PHASE_COLORS[name], alpha=0.7, lw=0)
            where = ok & inner if (ok & inner).any() else ok
            gap = np.where(where, hi - lo, -np.inf)
            i = int(np.argmax(gap))
            if gap[i] >= 0.07 * top:
                ax.text(s[i], 0.5 * (lo[i] + hi[i]), name, ha="center", va="center",
                        fontsize=8, gid="phase_label")
        if s.size > 1:
            ax.set_xlim(float(s.min()), float(s.max()))
        ax.set_ylim(0, top)
        ax.set_title(f"{v_label(v)}, {k_label(k)}", fontsize=10)
        ax.set_xlabel(SIGMA)
        ax.set_ylabel(GAMMA)
    if not groups:
        _empty(axes[0])
    handles: list[Patch | Line2D] = [
        Patch(facecolor=PHASE_COLORS[p], alpha=0.7, edgecolor="0.5", lw=0.5, label=p)
        for p in reversed(PHASES)]
    handles += [Line2D([], [], ls=ls, color="0.15", label=col.replace("gamma_", ""))
                for col, ls, _ in reversed(_COEX_LINES)]
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False)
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


def _rigid_figure(boundaries: pd.DataFrame, outlines: Mapping[float, npt.ArrayLike] | None,
                  column: str, title: str, xlabel: str, ylabel: str) -> Figure:
    _require(boundaries, ["v", "k", "sigma", column], "boundaries")
    fig = Figure(figsize=(5.2, 4.2), layout="constrained")
    ax = fig.add_subplot()
    drawn = _per_v_lines(ax, _rigid(boundaries), column)
    if not drawn:
        _empty(ax, "no rigid rows")
    else:
        ax.legend(fontsize=8, frameon=False, loc="upper left")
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
    return _rigid_figure(boundaries, outlines, "gamma_fw_only",
                         "rigid particles, same circumference", SIGMA,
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
    parallel, perpendicular), drawn as small axes in the lower right, cropped +-3."""
    _require(boundaries, ["v", "k", "sigma", "gamma_perpendicular"], "boundaries")
    fig = Figure(figsize=(5.2, 4.2), layout="constrained")
    ax = fig.add_subplot()
    drawn = _per_v_lines(ax, _rigid(boundaries), "gamma_perpendicular")
    if drawn:
        ax.legend(fontsize=8, frameon=False, loc="upper left")
    else:
        _empty(ax, "no reorientation")
    items = list(insets or [])
    width = 0.27 if len(items) <= 2 else 0.54 / len(items)
    boxes = []
    for i, (title, particle, membrane) in enumerate(items):
        ins = ax.inset_axes((0.99 - (len(items) - i) * (width + 0.02), 0.05, width, 0.3))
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
    ax.set_ylabel(f"{GAMMA} (perpendicular)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    return fig


# ---------------------------------------------------------------- phase maps


def _category(phase: object) -> str | None:
    """The colour category of a phase label: one of :data:`PHASES`, ``other``, or None."""
    if phase is None or (isinstance(phase, float) and math.isnan(phase)):
        return None
    name = str(phase).rstrip("?")
    return name if name in PHASES else "other"


def phase_map_figure(phases: pd.DataFrame) -> Figure:
    """Phase at each (sigma-bar, gamma-bar) point: one panel per (v, k), categorical colours
    :data:`PHASE_COLORS` (labels outside the five phases grey; a ``?`` suffix, i.e. an
    incomplete profile, marked with a small x). A full grid is drawn as cells (pcolormesh),
    scattered points as squares. One legend for the figure, right."""
    _require(phases, ["v", "k", "sigma", "gamma", "phase"], "phases")
    groups = list(_groups(phases, ["v", "k"]))
    fig, axes = _panels(len(groups), panel=(3.8, 3.2))
    cats = [*PHASES, "other"]
    cmap = ListedColormap([PHASE_COLORS[c] for c in cats])
    present, uncertain = set(), False
    for ax, ((v, k), g) in zip(axes, groups, strict=False):
        code = g["phase"].map(lambda p: cats.index(c) if (c := _category(p)) else np.nan)
        present |= {cats[int(c)] for c in code.dropna()}
        table = pd.DataFrame({"sigma": g["sigma"].astype(float),
                              "gamma": g["gamma"].astype(float), "code": code.astype(float)})
        grid = table.pivot_table(index="gamma", columns="sigma", values="code", aggfunc="first")
        if grid.shape[0] >= 2 and grid.shape[1] >= 2 and len(table) == grid.size:
            ax.pcolormesh(grid.columns.to_numpy(), grid.index.to_numpy(),
                          np.ma.masked_invalid(grid.to_numpy()), cmap=cmap, vmin=-0.5,
                          vmax=len(cats) - 0.5, shading="nearest")
        else:
            ok = table["code"].notna()
            ax.scatter(table["sigma"][ok], table["gamma"][ok], c=table["code"][ok], cmap=cmap,
                       vmin=-0.5, vmax=len(cats) - 0.5, marker="s", s=30, lw=0)
        unsure = g["phase"].map(lambda p: isinstance(p, str) and p.endswith("?")).to_numpy()
        if unsure.any():
            uncertain = True
            ax.plot(table["sigma"][unsure], table["gamma"][unsure], ls="none", marker="x",
                    ms=3, mew=0.6, color="0.25")
        ax.set_title(f"{v_label(v)}, {k_label(k)}", fontsize=10)
        ax.set_xlabel(SIGMA)
        ax.set_ylabel(GAMMA)
    if not groups:
        _empty(axes[0])
    handles = [Patch(facecolor=PHASE_COLORS[c], edgecolor="0.5", lw=0.5, label=c)
               for c in cats if c in PHASES or c in present]
    if uncertain:
        handles.append(Line2D([], [], ls="none", marker="x", color="0.25",
                              label="? (incomplete)"))
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False,
               title="phase", title_fontsize=8)
    return fig


# ---------------------------------------------------------------- output


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (PNG, 150 dpi) atomically and close it. Returns ``path``."""
    try:
        return write_atomic(path, lambda p: fig.savefig(p, dpi=150))
    finally:
        if "matplotlib.pyplot" in sys.modules:
            sys.modules["matplotlib.pyplot"].close(fig)
        fig.clear()
