"""The lowest curve of an energy profile and the invariant it must obey.

The minimum of ΔE_el over every state that exists at f is a continuous function of f (the value
of a minimisation whose constraints move continuously with f). Where one state stays the lowest,
its step between two grid points is π ∫ gamma_eq df (docs/model.md §5), and where the lowest
state changes (a crossing of two curves, a kink) π times the integral of one slope and then the
other: in both cases the step lies between π f-step times the smallest and the largest slope of
the curves involved at the two grid points (exact for slopes monotone between grid points).
A step outside these bounds means that a lower state was missed: a drop, the lowest curve
falling below where it can come from; a rise, a curve that ends while it is the lowest (a state
cannot end at a fold while it is the global minimum); or a gap, a grid point with no state at all.

This module reads tables only (no solver): :func:`lowest_rows` picks the lowest converged row at
every grid f of one profile, :func:`violations` tests its steps, :func:`check_table` runs over a
whole profiles table (all (v, k, sigma) groups), and ``python -m nlp.lowest DIR...`` checks the
``profiles.csv`` of results folders.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["Violation", "check_table", "lowest_rows", "slope_factor", "violations"]

#: Absolute tolerance of a step (kappa2/a): the solver's own accuracy is ~1e-8, the trapezoid
#: rule's error on smooth curves at f-steps up to 0.02 is below 1e-3 (measured on the committed
#: results), so anything beyond this is a missed state, not noise.
STEP_TOL = 2e-3
#: Relative tolerance of a step (of its largest bound).
STEP_REL = 0.02


@dataclass(frozen=True)
class Violation:
    """A step of the lowest curve that no continuous minimum can make.

    kind: ``"drop"`` (falls below the lowest bound), ``"rise"`` (above the highest bound) or
    ``"gap"`` (a step of the lowest curve wider than 1.5 times its median step and the f
    spacing of the curves it joins: grid points without any converged state). f_lo, f_hi:
    the two grid points.
    excess: how far the step lies outside its bounds (kappa2/a; negative for a drop).
    """

    kind: str
    f_lo: float
    f_hi: float
    excess: float

    def describe(self) -> str:
        """One line for people (as written to the stops of a profile)."""
        if self.kind == "gap":
            return f"no state between f = {self.f_lo:.4f} and {self.f_hi:.4f}"
        return (f"lowest curve {self.kind}s by {abs(self.excess):.3g} between "
                f"f = {self.f_lo:.4f} and {self.f_hi:.4f}")


def _curve_key(df: pd.DataFrame) -> pd.Series:
    """One label per continuous curve: branch and piece (piece 0 when the column is absent)."""
    piece = df["piece"] if "piece" in df else pd.Series(0, index=df.index)
    return df["branch"].astype(str) + "#" + piece.fillna(0).astype(int).astype(str)


def slope_factor(group: pd.DataFrame) -> float:
    """dΔE_el/df per unit gamma_eq: π in the planar geometry (energies in κ2/a), 2 in the
    axisymmetric one (energies in πκ2, docs/axisymmetric.md)."""
    geometry = group["geometry"].iloc[0] if "geometry" in group and len(group) else "planar"
    return 2.0 if geometry == "axisymmetric" else math.pi


def lowest_rows(group: pd.DataFrame) -> pd.DataFrame:
    """The lowest converged row at every f of one profile (full-wrapping rows, which lie off the
    grid, and f = 0 rows excluded), sorted by f, with a column ``curve`` (branch#piece)."""
    rows = group[group["converged"].astype(bool) & ~group["full_wrap"].astype(bool)
                 & (group["f"] > 0)].copy()
    rows["curve"] = _curve_key(rows)
    rows["f"] = rows["f"].round(9)
    rows = rows.sort_values(["f", "dE_el"], kind="mergesort")
    return rows.drop_duplicates("f", keep="first").reset_index(drop=True)


def violations(group: pd.DataFrame, *, tol: float = STEP_TOL,
               rel: float = STEP_REL) -> list[Violation]:
    """The steps of one profile's lowest curve that break continuity or dΔE_el/df = π gamma_eq.

    Args:
        group: the rows of one (v, k, sigma) profile (columns f, branch, [piece], dE_el,
            gamma_eq, converged, full_wrap).
        tol: absolute tolerance of a step (kappa2/a).
        rel: relative tolerance of a step (of its largest bound).

    Returns:
        The violations in increasing f (empty for a sound profile).
    """
    low = lowest_rows(group)
    if len(low) < 2:
        return []
    rows = group[group["converged"].astype(bool) & ~group["full_wrap"].astype(bool)].copy()
    rows["curve"] = _curve_key(rows)
    rows["f"] = rows["f"].round(9)
    slope = rows.set_index(["curve", "f"])["gamma_eq"]
    slope = slope[~slope.index.duplicated()]
    f = low["f"].to_numpy(float)
    step = float(np.median(np.diff(f)))
    spacing = _spacings(rows, step)
    scale = slope_factor(group)
    out = []
    for i in range(len(low) - 1):
        a, b = low.iloc[i], low.iloc[i + 1]
        df = b["f"] - a["f"]
        if df > 1.5 * max(step, spacing[a["curve"]], spacing[b["curve"]]):
            out.append(Violation("gap", float(a["f"]), float(b["f"]), math.nan))
            continue
        de = b["dE_el"] - a["dE_el"]
        s = [slope.get((c, x)) for c in {a["curve"], b["curve"]} for x in (a["f"], b["f"])]
        s = [float(x) for x in s if x is not None and math.isfinite(x)]
        lo, hi = scale * min(s) * df, scale * max(s) * df
        slack = tol + rel * max(abs(lo), abs(hi))
        if de < lo - slack:
            out.append(Violation("drop", float(a["f"]), float(b["f"]), float(de - lo)))
        elif de > hi + slack:
            out.append(Violation("rise", float(a["f"]), float(b["f"]), float(de - hi)))
    return out


def _spacings(rows: pd.DataFrame, default: float) -> dict[str, float]:
    """curve -> its median f spacing (``default`` for a curve of fewer than three rows): a
    gap is a step of the lowest curve wider than both the lowest curve's median step and the
    spacing of the curves it joins (so that a dense curve, the ring branch of a biconcave
    particle, does not make the grid's steps look like gaps)."""
    out = {}
    for curve, g in rows.groupby("curve"):
        fs = np.unique(g["f"].to_numpy(float))
        out[curve] = float(np.median(np.diff(fs))) if len(fs) >= 3 else default
    return out


def check_table(profiles: pd.DataFrame, **kw: float) -> list[tuple[tuple, Violation]]:
    """:func:`violations` of every (v, k, sigma) profile of a table: ((v, k, sigma), violation)."""
    out = []
    for key, group in profiles.groupby(["v", "k", "sigma"], dropna=False, sort=True):
        out += [(key, v) for v in violations(group, **kw)]
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m nlp.lowest DIR...``: check the profiles.csv of results folders; exit 1 if any
    lowest curve violates the invariant."""
    paths = [Path(p) for p in (sys.argv[1:] if argv is None else argv)]
    bad = 0
    for path in paths:
        fn = path / "profiles.csv" if path.is_dir() else path
        if not fn.is_file():
            continue
        found = check_table(pd.read_csv(fn))
        for (v, k, s), viol in found:
            print(f"{fn}: v={v} k={k} sigma={s}: {viol.describe()}")
        bad += len(found)
    print(f"{bad} violation(s) in {len(paths)} table(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
