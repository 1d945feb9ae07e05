"""Wrapping phases and phase boundaries read off elastic-energy profiles (docs/model.md §7).

All quantities are dimensionless as in docs/model.md §1: f is the wrapping degree, energies are in
units of kappa2/a, gamma is gamma-bar = 2 gamma a^2/kappa2, sigma is sigma-bar. Nothing here
solves anything: the input is a profile table (one row per v, k, sigma, f, branch) as written by
the solver, and only its rows with ``lowest`` and ``converged`` True are used ("lowest branch").

For one (v, k, sigma) write g(f) = dE_el(f)/pi on [0, f_full], g(0) = 0, so that the total energy
is dE/pi = g(f) - gamma f (adhesion -pi gamma f). Its local minima on [0, f_full] are the states:

- ``no`` wrapping, f = 0: a local minimum iff gamma < g'(0+);
- ``partial`` wrapping: an interior f with g'(f) = gamma and g'' > 0;
- ``full`` wrapping, f = f_full (docs/model.md §6): a local minimum iff gamma > g'(f_full-).

As gamma grows, the five phases of the paper's Fig. 4 are, with the stable (lowest) state first:
``no``; ``partial``; ``partial+full`` (full wrapping metastable behind an energy barrier);
``full+partial`` (partial wrapping metastable); ``full`` (dE decreases all the way to f_full).
At large sigma the two coexistence phases vanish. Profiles with several barriers can give
longer labels (``no+full``, ``partial+partial+full``, ...): every local minimum is listed, in
increasing energy, without merging equal labels.

Public functions: :func:`boundaries` (the gamma values where the phase changes, docs/model.md §7),
:func:`phase_map` (the phase at given gammas), :func:`total_energy` (dE(f) at given gammas) and
:func:`same_area` (the same-area variant, docs/model.md §9).

Slopes are never finite-differenced: ``gamma_eq`` = (1/pi) d dE_el/df of each row is the exact
g'(f) from the solver's parameter multiplier (docs/model.md §5).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

__all__ = ["boundaries", "phase_map", "same_area", "total_energy"]

_KEYS = ["v", "k", "sigma"]
_REQUIRED = _KEYS + ["f", "branch", "lowest", "dE_el", "gamma_eq", "full_wrap", "converged"]
_BOUNDARY_COLUMNS = _KEYS + [
    "f_full", "gamma_pw_onset", "gamma_fw_metastable", "gamma_fw_stable", "gamma_fw_only",
    "gamma_perpendicular", "f_reorient", "f_end", "complete",
]
_NAN = math.nan
#: Hermite points per row interval in the hull of gamma_fw_stable.
_HULL_SAMPLES = 32


@dataclass(frozen=True)
class _Curve:
    """Lowest branch of one profile on [0, f_end], with the node f = 0 prepended.

    f: wrapping degrees, f[0] = 0. g: dE_el/pi, g[0] = 0. s: g' (= gamma_eq), s[0] = g'(0+)
    extrapolated. branch: branch name per node (node 0 copies node 1). complete: the last node
    is the full-wrapping row (f_end = f_full); otherwise it is just the last converged row.
    """

    f: np.ndarray
    g: np.ndarray
    s: np.ndarray
    branch: np.ndarray
    complete: bool


@dataclass(frozen=True)
class _Minimum:
    """A local minimum of dE/pi: its label, f, energy dE/pi and nearest row (node index)."""

    label: str
    f: float
    energy: float
    node: int


# ---------------------------------------------------------------- reading the table


def _groups(profiles: pd.DataFrame) -> Iterator[tuple[tuple[float, float, float], pd.DataFrame]]:
    """(v, k, sigma), rows for every group of the table; NaN v is a group of its own. Each row
    gets a ``curve``: its branch and piece (``branch#piece``), one continuous curve of states."""
    missing = [c for c in _REQUIRED if c not in profiles.columns]
    if missing:
        raise ValueError(f"profile table lacks columns {missing}")
    piece = profiles["piece"].fillna(0).astype(int).astype(str) if "piece" in profiles else "0"
    profiles = profiles.assign(curve=profiles["branch"].astype(str) + "#" + piece)
    for key, group in profiles.groupby(_KEYS, dropna=False, sort=True):
        yield (float(key[0]), float(key[1]), float(key[2])), group


def _branch_rows(group: pd.DataFrame, mask: pd.Series) -> pd.DataFrame:
    """Converged rows of ``group`` selected by ``mask``, f >= 0, sorted by f, one row per f
    (the lowest dE_el if a value of f appears twice, then the smallest slope: at f = 0 every
    curve has dE_el = 0 and the lowest just after it is the one of smallest onset)."""
    rows = group[mask & group["converged"].eq(True) & (group["f"] >= 0)]
    rows = rows.sort_values(["f", "dE_el", "gamma_eq"], kind="mergesort")
    return rows.drop_duplicates("f", keep="first")


def _curve_rows(group: pd.DataFrame, curve: str) -> pd.DataFrame:
    """The converged rows of one curve (branch#piece) with f > 0, by f."""
    return _branch_rows(group, group["curve"].eq(curve) & (group["f"] > 0))


def _name(curve: object) -> str:
    """The branch name of a curve key ``branch#piece``."""
    return str(curve).rsplit("#", 1)[0]


def _onset(f: np.ndarray, s: np.ndarray) -> float:
    """g'(0+): gamma_eq of the two smallest-f rows extrapolated linearly to f = 0 (one row:
    its own gamma_eq)."""
    if len(f) < 2:
        return float(s[0])
    return float(s[0] - f[0] * (s[1] - s[0]) / (f[1] - f[0]))


def _lowest_curve(group: pd.DataFrame) -> _Curve | None:
    """The lowest branch of one (v, k, sigma) group, cut at f_full; None if no usable row."""
    rows = _branch_rows(group, group["lowest"].eq(True))
    full = rows.loc[rows["full_wrap"].eq(True), "f"]
    if not full.empty:
        rows = rows[rows["f"] <= full.min()]
    start = rows[rows["f"] == 0]            # the unwrapped state, with the exact onset slope
    rows = rows[rows["f"] > 0]
    if rows.empty:
        return None
    f = rows["f"].to_numpy(float)
    s = rows["gamma_eq"].to_numpy(float)
    g = rows["dE_el"].to_numpy(float) / math.pi
    branch = rows["curve"].to_numpy(object)
    f, g, s, branch = _with_switches(group, f, g, s, branch)
    onset = float(start["gamma_eq"].iloc[0]) if len(start) else _onset(f, s)
    first = start["curve"].to_numpy(object) if len(start) else branch[:1]
    return _Curve(
        f=np.r_[0.0, f],
        g=np.r_[0.0, g],
        s=np.r_[onset, s],
        branch=np.r_[first, branch],
        complete=not full.empty,
    )


def _with_switches(group: pd.DataFrame, f, g, s, branch):
    """Insert, where the lowest branch changes from A to B between two rows, the point where
    their energies cross, twice: with A's slope and with B's (a kink of g). Without it the
    slope of A up to the crossing, which may exceed both rows' slopes, would be lost."""
    out = [[], [], [], []]
    for j in range(len(f)):
        if j and branch[j] != branch[j - 1]:
            a, b = branch[j - 1], branch[j]
            x = _crossing(group, float(f[j - 1]), float(f[j]), a, b)
            sa, sb = _slope_at(group, a, x), _slope_at(group, b, x)
            ga = _value_at(group, a, x)
            if f[j - 1] < x < f[j] and all(map(math.isfinite, (sa, sb, ga))):
                for slope, name in ((sa, a), (sb, b)):
                    for lst, val in zip(out, (x, ga, slope, name), strict=True):
                        lst.append(val)
        for lst, val in zip(out, (f[j], g[j], s[j], branch[j]), strict=True):
            lst.append(val)
    return (np.array(out[0], float), np.array(out[1], float), np.array(out[2], float),
            np.array(out[3], object))


def _value_at(group: pd.DataFrame, name: str, x: float) -> float:
    """dE_el/pi of curve ``name`` linearly interpolated at f = x; NaN outside its rows (a curve
    is one piece: its rows are consecutive grid points, so nothing is bridged)."""
    rows = _curve_rows(group, name)
    f = rows["f"].to_numpy(float)
    if not len(f) or not f[0] <= x <= f[-1]:
        return _NAN
    return float(np.interp(x, f, rows["dE_el"].to_numpy(float))) / math.pi


# ---------------------------------------------------------------- boundaries


def _hermite(c: _Curve, j: int, t: npt.ArrayLike) -> np.ndarray:
    """g at f_j + t (f_{j+1} - f_j), 0 <= t <= 1: cubic Hermite on the nodes' values and exact
    slopes if both nodes are on the same branch, linear across a change of branch (a kink)."""
    t = np.asarray(t, dtype=float)
    g0, g1 = c.g[j], c.g[j + 1]
    if c.branch[j] != c.branch[j + 1]:
        return g0 + t * (g1 - g0)
    h = c.f[j + 1] - c.f[j]
    return ((2 * t**3 - 3 * t**2 + 1) * g0 + (t**3 - 2 * t**2 + t) * h * c.s[j]
            + (-2 * t**3 + 3 * t**2) * g1 + (t**3 - t**2) * h * c.s[j + 1])


def _fw_stable(c: _Curve) -> float:
    """Slope of the last segment of the lower convex hull of g on [0, f_full].

    That slope is the largest secant (g_R - g(x))/(f_R - x) to R = (f_full, g_full): for gamma
    above it g_R - gamma f_R lies below the whole curve. The points x are the nodes (0 and the
    rows) and, between rows on the same branch, _HULL_SAMPLES - 1 points of the cubic Hermite
    interpolant. Never below g'(f_full-), the secant's limit as x -> f_full (full wrapping must
    first be a local minimum).
    """
    t = np.linspace(0.0, 1.0, _HULL_SAMPLES + 1)[1:-1]
    x, g = [c.f[:-1]], [c.g[:-1]]
    for j in range(len(c.f) - 1):
        if c.branch[j] == c.branch[j + 1]:
            x.append(c.f[j] + t * (c.f[j + 1] - c.f[j]))
            g.append(_hermite(c, j, t))
    secants = (c.g[-1] - np.concatenate(g)) / (c.f[-1] - np.concatenate(x))
    return float(max(secants.max(), c.s[-1]))


def _reorientation(group: pd.DataFrame, c: _Curve) -> tuple[float, float]:
    """(f_reorient, gamma_perpendicular) of a rigid rod; (NaN, NaN) without a switch of the
    lowest branch from ``parallel`` to ``perpendicular``."""
    f, curve = c.f[1:], c.branch[1:]
    names = np.array([_name(x) for x in curve], dtype=object)
    par = np.flatnonzero(names == "parallel")
    perp = np.flatnonzero(names == "perpendicular")
    perp = perp[perp > par[0]] if len(par) else perp[:0]
    if not len(perp):
        return _NAN, _NAN
    p = int(perp[0])
    a = int(par[par < p][-1])
    f_r = _crossing(group, float(f[a]), float(f[p]), curve[a], curve[p])
    gamma_perp = float(c.s[c.f < f_r].max())
    if p == a + 1:  # parallel right up to the switch: include its slope at f_reorient
        gamma_perp = max(gamma_perp, _slope_at(group, curve[a], f_r))
    return f_r, gamma_perp


def _crossing(group: pd.DataFrame, fa: float, fb: float, first: str, second: str) -> float:
    """f in [fa, fb] where dE_el(first) - dE_el(second) of two curves changes from <= 0 to
    > 0, linear between the f values where both curves have converged rows (exact match of
    f); (fa + fb)/2 if they have no such pair there."""
    par = _curve_rows(group, first)
    perp = _curve_rows(group, second)
    both = par.merge(perp, on="f", suffixes=("_par", "_perp"))
    both = both[(both["f"] >= fa) & (both["f"] <= fb)]
    x = both["f"].to_numpy(float)
    d = (both["dE_el_par"] - both["dE_el_perp"]).to_numpy(float)
    for j in range(len(x) - 1):
        if d[j] <= 0.0 <= d[j + 1] and d[j + 1] > d[j]:
            return float(x[j] + (x[j + 1] - x[j]) * (-d[j]) / (d[j + 1] - d[j]))
    return 0.5 * (fa + fb)


def _slope_at(group: pd.DataFrame, name: str, x: float) -> float:
    """gamma_eq of curve ``name`` linearly interpolated at f = x; -inf outside its rows."""
    rows = _curve_rows(group, name)
    f = rows["f"].to_numpy(float)
    if not len(f) or not f[0] <= x <= f[-1]:
        return -math.inf
    return float(np.interp(x, f, rows["gamma_eq"].to_numpy(float)))


def _boundary_row(group: pd.DataFrame) -> dict[str, float | bool]:
    """The boundary columns (except v, k, sigma) of one group."""
    out: dict[str, float | bool] = dict.fromkeys(_BOUNDARY_COLUMNS[3:], _NAN)
    out["complete"] = False
    c = _lowest_curve(group)
    if c is None:
        return out
    f_r, gamma_perp = _reorientation(group, c)
    out.update(gamma_pw_onset=float(c.s[0]), f_reorient=f_r, gamma_perpendicular=gamma_perp,
               f_end=float(c.f[-1]), complete=c.complete)
    if c.complete:
        fw_stable = _fw_stable(c)
        fw_only = max(_max_slope(c), fw_stable)     # the only minimum is the lowest one
        if not math.isnan(gamma_perp):
            fw_only = max(fw_only, gamma_perp)
        out.update(f_full=float(c.f[-1]), gamma_fw_metastable=float(c.s[-1]),
                   gamma_fw_stable=fw_stable, gamma_fw_only=fw_only)
    return out


def _max_slope(c: _Curve) -> float:
    """The largest g' the rows show: their gamma_eq and the secants between neighbouring rows
    (g' reaches each secant somewhere between them, by the mean value theorem; a steep
    segment the rows do not resolve, e.g. an axisymmetric neck closing before f = 1, shows
    only in its secant)."""
    df = np.diff(c.f)
    secants = np.diff(c.g)[df > 0] / df[df > 0]   # a branch switch is inserted twice, at one f
    return float(max(c.s.max(), secants.max(initial=-np.inf)))


def boundaries(profiles: pd.DataFrame) -> pd.DataFrame:
    """Phase boundaries of every (v, k, sigma) profile (docs/model.md §7), one row per group.

    Uses the lowest branch (rows with ``lowest`` and ``converged`` True), g = dE_el/pi,
    g' = gamma_eq, on [0, f_full] with g(0) = 0. Columns (gammas are gamma-bar):

    - ``f_full``: f of the lowest branch's first ``full_wrap`` row.
    - ``gamma_pw_onset`` = g'(0+): gamma_eq of the two smallest-f rows extrapolated linearly to
      f = 0 (error -g'''(0) f1 f2 / 2 for a smooth g; one row: its gamma_eq). Above it no
      wrapping is not a local minimum.
    - ``gamma_fw_metastable`` = g'(f_full-): gamma_eq at the full-wrapping row.
    - ``gamma_fw_stable``: slope of the last segment of the lower convex hull of g through
      (0, 0), the rows and (f_full, g_full), i.e. the largest secant to f_full, and at least
      gamma_fw_metastable. Refined: between two rows on the same branch, g is also sampled at
      31 points of the cubic Hermite interpolant of (dE_el, gamma_eq), which makes the hull
      O(h^4) accurate for a smooth g (row spacing h) and consistent with the energies of
      :func:`phase_map`; across a change of branch (a kink, e.g. reorientation) rows only.
      Above it full wrapping is the global minimum.
    - ``gamma_fw_only`` = max g' on [0, f_full]: max of gamma_pw_onset, the rows' gamma_eq, the
      secants between neighbouring rows (g' reaches each somewhere between them),
      gamma_perpendicular (when defined) and gamma_fw_stable (the only minimum is the lowest).
      Not refined between rows otherwise (interpolating slopes would overshoot at kinks); a
      smooth interior maximum is underestimated by <= h^2 |g'''| / 8. Above it dE decreases
      monotonically and full wrapping is the only minimum.
    - ``f_reorient`` (rigid rods: a lowest row ``parallel`` followed by a lowest row
      ``perpendicular``): crossing of the two branches' dE_el, linear between rows where both
      exist, within the last-parallel/first-perpendicular interval; its midpoint if the
      branches have no common rows there.
    - ``gamma_perpendicular``: sup of g' of the lowest branch on [0, f_reorient): max of
      gamma_pw_onset, the gamma_eq of lowest rows with f < f_reorient and, if parallel is the
      lowest right up to the switch, the parallel gamma_eq interpolated at f_reorient. Above it
      dE decreases all the way to the perpendicular state (paper Fig. 7). NaN for elastic
      particles or without reorientation.
    - ``f_end``: last f used (= f_full if complete). ``complete``: False if the lowest branch
      has no full_wrap row; then f_full and the gamma_fw_* columns are NaN.

    A group without usable rows gets NaN everywhere and complete False.
    """
    rows = [{"v": v, "k": k, "sigma": sigma, **_boundary_row(group)}
            for (v, k, sigma), group in _groups(profiles)]
    return pd.DataFrame(rows, columns=_BOUNDARY_COLUMNS)


# ---------------------------------------------------------------- minima of dE at given gamma


def _minima(c: _Curve, gamma: float) -> list[_Minimum]:
    """Local minima of dE/pi = g - gamma f on [0, f_end], lowest energy first; for gamma <= 0
    only ``no`` wrapping.

    With d = g' - gamma at the nodes (d = 0 counts as increasing): f = 0 if d(0) >= 0; an
    interior minimum in each interval where d goes from < 0 to >= 0, at the zero of d linearly
    interpolated, energy from :func:`_hermite`; f_end if d(f_end) < 0. A zero landing exactly
    on f_end is the ``full`` state. Never empty.
    """
    if gamma <= 0.0:
        # without adhesion nothing holds the membrane on the particle: dE = dE_el >= 0 = dE(no)
        # everywhere, and a partial minimum would need the contact to pull on the membrane
        return [_Minimum("no", 0.0, 0.0, 0)]
    d = c.s - gamma
    last = len(c.f) - 1
    found = []
    if d[0] >= 0:
        found.append(_Minimum("no", 0.0, 0.0, 0))
    for j in np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0)):
        t = float(-d[j] / (d[j + 1] - d[j]))
        x = float(c.f[j] + t * (c.f[j + 1] - c.f[j]))
        label = "full" if (j + 1 == last and t == 1.0) else "partial"
        node = max(int(j) + 1 if t >= 0.5 else int(j), 1)
        found.append(_Minimum(label, x, float(_hermite(c, j, t)) - gamma * x, node))
    if d[last] < 0:
        found.append(_Minimum("full", float(c.f[last]), float(c.g[last] - gamma * c.f[last]),
                              last))
    return sorted(found, key=lambda m: m.energy)


def _gamma_values(gammas: npt.ArrayLike) -> np.ndarray:
    """gammas (a number or any array-like) as a flat float array."""
    return np.atleast_1d(np.asarray(gammas, dtype=float)).ravel()


def phase_map(profiles: pd.DataFrame, gammas: npt.ArrayLike) -> pd.DataFrame:
    """Wrapping phase of every (v, k, sigma) profile at each gamma-bar in ``gammas``.

    Columns ``v, k, sigma, gamma, phase, stable_f, metastable_f``. ``phase`` joins the labels
    of all local minima of dE/pi = g - gamma f on the lowest branch (see the module docstring)
    by ``+``, stable (lowest energy) first, then metastable ones in increasing energy; equal
    labels are not merged (two partial minima give ``partial+partial``). Interior minima: the
    zero of gamma_eq - gamma interpolated linearly between rows; their energy from the cubic
    Hermite interpolant of dE_el (values and exact slopes) between the two rows, linear if the
    rows are on different branches. Equality g' = gamma counts as dE increasing.
    ``stable_f``: f of the stable state (0 for no wrapping); ``metastable_f``: f of the lowest
    metastable minimum, NaN if none.

    Incomplete profiles (no full_wrap row): the last converged f stands in for f_full (label
    ``full``) and the phase gets the suffix ``?``, since states beyond it are unknown. Groups
    without usable rows: phase None, NaN f.
    """
    rows = []
    for key, group in _groups(profiles):
        c = _lowest_curve(group)
        for gamma in _gamma_values(gammas):
            if c is None:
                rows.append((*key, gamma, None, _NAN, _NAN))
                continue
            found = _minima(c, gamma)
            phase = "+".join(m.label for m in found) + ("" if c.complete else "?")
            meta = found[1].f if len(found) > 1 else _NAN
            rows.append((*key, gamma, phase, found[0].f, meta))
    return pd.DataFrame(rows, columns=_KEYS + ["gamma", "phase", "stable_f", "metastable_f"])


def total_energy(profiles: pd.DataFrame, gammas: npt.ArrayLike) -> pd.DataFrame:
    """Total energy change dE(f) = dE_el - pi gamma f (units kappa2/a) along the lowest branch.

    Columns ``v, k, sigma, gamma, f, dE, local_min``; per group and gamma one row at f = 0
    (dE = 0) and one per lowest-branch row up to f_full (or the last converged f). ``local_min``
    marks the minima of :func:`phase_map`: f = 0 for no wrapping, the last row for full
    wrapping, and for an interior minimum the row nearest to it (never the f = 0 row).
    """
    frames = []
    for (v, k, sigma), group in _groups(profiles):
        c = _lowest_curve(group)
        if c is None:
            continue
        for gamma in _gamma_values(gammas):
            local = np.zeros(len(c.f), dtype=bool)
            for m in _minima(c, gamma):
                local[m.node] = True
            frames.append(pd.DataFrame({
                "v": v, "k": k, "sigma": sigma, "gamma": gamma, "f": c.f,
                "dE": math.pi * (c.g - gamma * c.f), "local_min": local,
            }))
    columns = _KEYS + ["gamma", "f", "dE", "local_min"]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)


# ---------------------------------------------------------------- variants


def same_area(b: pd.DataFrame) -> pd.DataFrame:
    """Boundaries for particles of the same area instead of the same circumference (docs/model.md
    §9): (gamma, sigma) -> (v gamma, v sigma).

    Multiplies ``sigma`` and every column named ``gamma`` or ``gamma_*`` by v; rows with NaN v
    (no area constraint, the circle) are unchanged. Returns a copy; f columns are untouched.
    Example: (15.34, 2) at v = 0.8 -> (12.272, 1.6).
    """
    out = b.copy()
    scale = out["v"].where(out["v"].notna(), 1.0)
    for col in [c for c in out.columns if c == "gamma" or str(c).startswith("gamma_")]:
        out[col] = out[col] * scale
    out["sigma"] = out["sigma"] * scale
    return out
