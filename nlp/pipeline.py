"""A case end to end: sweep -> profile tables -> phases -> figures, written to one directory.

Data flows one way. Only :func:`nlp.execute.run_sweep` solves; everything after it reads
tables. Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from . import figures, phases
from .case import Case
from .continuation import COLUMNS, SHAPE_COLUMNS, symmetry_window
from .execute import ProfileResult, run_inputs, run_sweep
from .families3d import SEP
from .store import FLOAT_FORMAT, OutputSet, check_output_folder, write_csv_atomic
from .units import energy_kBT_per_nm

#: Columns that say which model and particle a row belongs to, after the planar columns of
#: every table: ``geometry`` (planar | axisymmetric) and, for axisymmetric particles, the
#: identity of nlp/execute3d.py (shape, family, aspect_ratio).
GEOMETRY_COLUMNS = ["geometry"]
ID_COLUMNS_3D = ["shape", "family", "aspect_ratio"]


def _geometry(case: Case) -> str:
    return getattr(case, "geometry", "planar")


def _id_columns(case: Case) -> list[str]:
    return GEOMETRY_COLUMNS + (ID_COLUMNS_3D if _geometry(case) == "axisymmetric" else [])


def _with_geometry(case: Case, table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with its ``geometry`` column (cached planar tables lack it: planar)."""
    if "geometry" not in table.columns:
        table = table.assign(geometry=_geometry(case))
    return table


def _per_particle(case: Case, profiles: pd.DataFrame, fn: Callable[[pd.DataFrame],
                                                                   pd.DataFrame]) -> pd.DataFrame:
    """``fn`` (a table of nlp.phases, keyed by v, k, sigma) per particle (the identity columns),
    with those columns appended. Axisymmetric tables go through
    :func:`nlp.continuation3d.for_phases` (their energies are in pi kappa2), so gamma_* are the
    paper's gamma-bar."""
    ids = _id_columns(case)
    frames = []
    for key, group in profiles.groupby(ids, dropna=False, sort=False):
        if _geometry(case) == "axisymmetric":
            from .continuation3d import for_phases

            group = for_phases(group)
        out = fn(group.drop(columns=ids))
        key = key if isinstance(key, tuple) else (key,)
        for col, value in zip(ids, key, strict=True):
            out[col] = value
        frames.append(out)
    frames = [f for f in frames if not f.empty]
    if not frames:
        return fn(profiles.drop(columns=ids)).assign(**dict.fromkeys(ids))
    return pd.concat(frames, ignore_index=True)


def _thin(shapes: pd.DataFrame, every: int = 2, decimals: int = 5) -> pd.DataFrame:
    """The shapes table as written: every ``every``-th point of each curve (ends kept), x and z
    rounded to ``decimals`` (1e-5 a: far below what a figure shows; keeps the CSVs small)."""
    if shapes.empty:
        return shapes
    keys = ["v", "k", "sigma", "f", "branch", "part"]
    pos = shapes.groupby(keys, dropna=False, sort=False).cumcount()
    size = shapes.groupby(keys, dropna=False, sort=False)["x"].transform("size")
    out = shapes[(pos % every == 0) | (pos == size - 1)].copy()
    out[["x", "z"]] = out[["x", "z"]].round(decimals)
    return out.reset_index(drop=True)


def _summary(results: list[ProfileResult], ids: list[str]) -> pd.DataFrame:
    """One row per (v, k, sigma, branch, piece): its f range, full wrapping and why it ended
    (then the identity columns ``ids``)."""
    rows = []
    for res in results:
        t = res.table
        keys = ["branch", "piece"] if "piece" in t else ["branch"]
        for (branch, *piece), g in t.groupby(keys, sort=False, dropna=False):
            full = g[g["full_wrap"].fillna(False).astype(bool)] if "full_wrap" in g else g[:0]
            rows.append({
                "v": math.nan if res.point.v is None else res.point.v, "k": res.point.k,
                "sigma": res.point.sigma, "branch": branch,
                "piece": piece[0] if piece else 0,
                "f_min": g["f"].min(), "f_max": g["f"].max(),
                "f_full": full["f"].iloc[0] if len(full) else math.nan,
                "rows": int(g["f"].notna().sum()), "stop": g["stop"].iloc[0],
                **{c: g[c].iloc[0] for c in ids if c in g},
            })
    return pd.DataFrame(rows)


def _symmetry_windows(profiles: pd.DataFrame, ids: list[str] = ()) -> pd.DataFrame:
    """First and last f where the lowest branch is asymmetric (elastic) or tilted (rigid), per
    (v, k, sigma) and the identity columns ``ids``."""
    rows = []
    keys = ["v", "k", "sigma", *ids]
    for key, g in profiles.groupby(keys, dropna=False, sort=False):
        start, end = symmetry_window(g) or (math.nan, math.nan)
        rows.append({**dict(zip(keys, key, strict=True)), "f_asym_start": start,
                     "f_asym_end": end})
    cols = ["v", "k", "sigma", "f_asym_start", "f_asym_end", *ids]
    return pd.DataFrame(rows, columns=cols)


def _with_units(case: Case, df: pd.DataFrame) -> pd.DataFrame:
    """Physical-unit columns next to the reduced ones, when the case has a ``units:`` block:
    tension (mN/m), temperature (K), adhesion (k_BT/nm^2), the adhesion thresholds of
    boundaries.csv (``gamma_*_kBT_per_nm2``, k_BT/nm^2), and energies (``dE_el``, ``dE``) in
    k_BT per nm of out-of-plane length (``*_kBT_per_nm``; axisymmetric: in k_BT, ``*_kBT``,
    from units of pi kappa2)."""
    if case.units is None or df.empty or "sigma" not in df:
        return df
    extra = pd.DataFrame([case.physical_columns(s, g) for s, g in
                          zip(df["sigma"], df["gamma"] if "gamma" in df else [None] * len(df),
                              strict=True)])
    for col in ("dE_el", "dE"):
        if col in df and _geometry(case) == "axisymmetric":
            extra[f"{col}_kBT"] = [math.pi * case.units.kappa_kBT * e for e in df[col]]
        elif col in df:
            extra[f"{col}_kBT_per_nm"] = [energy_kBT_per_nm(e, case.units.radius_nm,
                                                            case.units.kappa_kBT)
                                          for e in df[col]]
    for col in [c for c in df.columns if c.startswith("gamma_") and c != "gamma_eq"]:
        extra[f"{col}_kBT_per_nm2"] = [case.units.adhesion_of(g) for g in df[col]]
    return pd.concat([df.reset_index(drop=True), extra], axis=1)


def _metastable3d(profiles: pd.DataFrame, bounds: pd.DataFrame) -> pd.DataFrame:
    """Axisymmetric boundaries: ``gamma_fw_metastable`` is the least gamma_eq of the lowest
    branch beyond its maximum, on its last family's stretch (:func:`_last_family`). This is
    Deserno's "enveloped state metastable down to", 2.738 at sigma-bar = 2: gamma_eq rises
    again as the neck closes, so the enveloped or nearly enveloped state is a local minimum
    above that value. (The slope at the full_wrap row, the planar definition, is the straight
    join's, which depends on the last resolved f.)"""
    keys = ["v", "k", "sigma", *ID_COLUMNS_3D]
    out = bounds.copy()
    for i, row in out.iterrows():
        if not bool(row["complete"]):
            continue
        sel = profiles
        for col in keys:
            sel = sel[sel[col].isna()] if pd.isna(row[col]) else sel[sel[col] == row[col]]
        sel = sel[sel["lowest"] & sel["converged"] & ~sel["full_wrap"] & (sel["f"] > 0)]
        if sel.empty:
            continue
        sel = _last_family(sel.sort_values("f"))
        top = int(sel["gamma_eq"].to_numpy(float).argmax())
        out.loc[i, "gamma_fw_metastable"] = float(sel["gamma_eq"].iloc[top:].min())
    return out


def _last_family(low: pd.DataFrame) -> pd.DataFrame:
    """The rows of a lowest curve (sorted in f) from where its last free-shape family took
    over (branches ``family:branch`` of a ``family: lowest`` profile, nlp/families3d.py); all
    rows otherwise. Where the lowest state changes family the curve has a corner, not a
    maximum of gamma_eq that a nearly enveloped state of the last family lies beyond."""
    family = low["branch"].astype(str).str.split(SEP).str[0].to_numpy()
    if not low["branch"].astype(str).str.contains(SEP, regex=False).any():
        return low
    changed = np.flatnonzero(family[1:] != family[:-1])
    return low.iloc[int(changed[-1]) + 1:] if len(changed) else low


def run_case(case: Case, out_dir: Path | None = None, *, workers: int | None = None,
             fresh: bool = False, scheduler: object | None = None,
             report: Callable[[int, int, ProfileResult], None] | None = None,
             plot: bool = True, fmt: str = "png") -> dict[str, Path]:
    """Run ``case`` and write its tables and figures to ``out_dir`` (default results/<name>/).

    ``scheduler``: a Dask scheduler address or Client (see :func:`nlp.execute.run_sweep`).
    ``plot``: draw the figures (:func:`nlp.figures.draw_figures`) as ``fmt`` (png, pdf, svg).
    Returns the written files by name.
    """
    out = check_output_folder(Path(out_dir) if out_dir is not None else case.output_dir)
    results = run_sweep(case, out / ".cache", workers=workers or case.execution.workers or 1,
                        fresh=fresh, report=report, scheduler=scheduler)
    with OutputSet(out, run_inputs(case)) as staged:  # all files or none, manifest last
        return staged.commit(_write_outputs(case, staged.folder, results, workers, plot, fmt))


def _write_outputs(case: Case, out: Path, results: list[ProfileResult], workers: int | None,
                   plot: bool, fmt: str) -> dict[str, Path]:
    """Every table and figure of ``results``, written into the (staging) folder ``out``."""
    written: dict[str, Path] = {}

    def csv(name: str, df: pd.DataFrame) -> None:
        written[name] = write_csv_atomic(_with_units(case, df), out / f"{name}.csv",
                                         float_format=FLOAT_FORMAT)

    ids = _id_columns(case)
    columns = COLUMNS + ids
    tables = [_with_geometry(case, r.table).dropna(subset=["f"]) for r in results]
    profiles = pd.concat(tables, ignore_index=True)[columns] if tables else pd.DataFrame(
        columns=columns)
    profiles["lowest"] = profiles["lowest"].astype(bool)
    profiles["full_wrap"] = profiles["full_wrap"].astype(bool)
    profiles["converged"] = profiles["converged"].astype(bool)
    shapes = pd.concat([r.shapes for r in results if not r.shapes.empty] or
                       [pd.DataFrame(columns=SHAPE_COLUMNS)], ignore_index=True)
    shapes = shapes.astype({c: float for c in ("v", "k", "sigma", "f", "x", "z")})
    csv("profiles", profiles)
    csv("shapes", _thin(shapes))
    csv("summary", _summary([dataclasses.replace(r, table=_with_geometry(case, r.table))
                             for r in results], ids))
    csv("symmetry", _symmetry_windows(profiles, ids))
    bounds = _per_particle(case, profiles, phases.boundaries)
    if _geometry(case) == "axisymmetric":
        bounds = _metastable3d(profiles, bounds)
    csv("boundaries", bounds)
    energy = None
    if case.outputs.adhesion:
        energy = _per_particle(case, profiles,
                               lambda t: phases.total_energy(t, case.outputs.adhesion))
        if _geometry(case) == "axisymmetric":  # back from the units of nlp.phases to pi kappa2
            energy["dE"] = energy["dE"] * (2.0 / math.pi)
    if energy is not None:
        csv("energy", energy)
    gammas = case.outputs.phase_gammas
    phase_table = (_per_particle(case, profiles, lambda t: phases.phase_map(t, gammas))
                   if gammas else None)
    if phase_table is not None:
        csv("phases", phase_table)
    if plot:
        tables = figures.ResultTables(profiles, _thin(shapes), bounds, energy, phase_table)
        written.update(figures.draw_figures(tables, out, fmt=fmt,
                                            workers=workers or case.execution.workers or 1))
    return written

