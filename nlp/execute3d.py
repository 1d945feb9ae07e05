"""One axisymmetric (3D) sweep point as a profile table and shapes (``geometry: axisymmetric``).

:func:`nlp.execute.compute_profile` dispatches here for points of an axisymmetric case. The
table is that of :func:`nlp.continuation3d.energy_profile3d` (the planar columns, energies in
units of pi kappa2, ``geometry``) plus the particle's identity (:data:`ID_COLUMNS`: ``shape``
sphere | spheroid | vesicle, ``family`` sphere | prolate | oblate, ``aspect_ratio`` q, or a
vesicle's (free shape's) height / width; k is the table's own column) and an unwrapped row at f
= 0 whose gamma_eq is the exact onset of wrapping: near f = 0 the cap is the pole's sphere of
curvature c, so gamma_eq(0+) = 4 (a c)^2 (4 for the sphere, Deserno's onset; times k / (k + 1)
for an elastic vesicle, nlp/elastic3d.py), whereas extrapolating the first rows misses it by
the f log f of the far field. Shapes (``wrapping.shapes_at``, nearest grid state of the lowest
branch, and the last resolved state) are meridian sections mirrored about the axis, in the
planar shapes format: part ``particle`` (closed contour) and ``membrane`` (from -R to R through
the contact cap), cropped to |x| <= :data:`SHAPE_WINDOW`, with ``geometry`` and the identity
columns.

This module, nlp/axisym.py and nlp/elastic3d.py are hashed into the cache key of axisymmetric
points (:func:`nlp.execute.solver_version3d`), never into that of planar points.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from .case import Case, SweepPoint
from .families3d import (
    LOWEST,
    SEED_F,
    SEP,
    lowest_over_families,
    reference_shift,
    seed_by_volume,
    seeded_families,
    wrapped_families,
)
from .stops import ProfileWarning
from .tables import SHAPE_COLUMNS

#: Identity columns of an axisymmetric particle in every table (after ``geometry``).
ID_COLUMNS = ["shape", "family", "aspect_ratio"]
#: Half-width (a) of the membrane kept in the shapes table.
SHAPE_WINDOW = 6.0


def particle3d_of(point: SweepPoint, family: str | None = None):
    """The particle of an axisymmetric sweep point: :class:`nlp.axisym.Particle3D` (rigid; a
    rigid vesicle of v = 1 is the sphere) or :class:`nlp.elastic3d.ElasticVesicle3D`, in the
    free-shape ``family`` (default the point's; needed for a ``lowest`` point)."""
    from .axisym import Particle3D
    from .elastic3d import ElasticVesicle3D

    family = family or point.family
    if family == LOWEST:
        raise ValueError("a family: lowest point is several particles: name the family")
    if family is not None:
        if math.isfinite(point.k):
            return ElasticVesicle3D(float(point.v), float(point.k), family)
        if point.v == 1.0:
            return Particle3D()
        return Particle3D.rigid_vesicle(float(point.v), family)
    return Particle3D(aspect_ratio=float(point.aspect_ratio))


def identity(point: SweepPoint, particle) -> dict[str, object]:
    """The identity columns of ``point``: shape, family, aspect_ratio."""
    if point.family is not None:
        return {"shape": "vesicle", "family": point.family,
                "aspect_ratio": float(particle.aspect_ratio)}
    q = float(point.aspect_ratio)
    family = "sphere" if q == 1.0 else "prolate" if q > 1.0 else "oblate"
    return {"shape": "sphere" if q == 1.0 else "spheroid", "family": family, "aspect_ratio": q}


def onset(particle) -> float:
    """gamma-bar at which wrapping from the lower pole starts: 4 (a c)^2, c the curvature at
    the pole (q / b for the spheroid (b, b, q b); the meridian's dpsi/ds there otherwise), times
    k / (k + 1) for an elastic vesicle (:func:`nlp.elastic3d.onset_elastic3d`); a rigid particle
    concave at its pole first touches along a ring: (c1 + c2)^2 there
    (:func:`nlp.ring3d.onset_ring3d`)."""
    from .axisym import Particle3D, pole_curvature
    from .elastic3d import onset_elastic3d
    from .ring3d import onset_ring3d

    if isinstance(particle, Particle3D) and particle.general and pole_curvature(particle) < 0.0:
        return onset_ring3d(particle)
    return onset_elastic3d(particle)


def _shape_rows(state, v: float, branch: str) -> list[dict]:
    from .elastic3d import section

    sec = section(state)
    k = float(state.particle.stiffness_ratio)
    part = sec["particle"]
    contour = np.r_[part, part[::-1][1:-1] * [-1.0, 1.0]]          # closed section
    cap, mem = sec["contact"], sec["membrane"]
    right = np.r_[cap, mem]
    line = np.r_[right[::-1] * [-1.0, 1.0], right[1:]]             # -R .. pole .. R
    line = line[np.abs(line[:, 0]) <= SHAPE_WINDOW]
    rows = []
    for name, xy in (("particle", contour[::2]), ("membrane", line)):
        rows += [{"v": v, "k": k, "sigma": state.sigma, "f": state.f, "branch": branch,
                  "piece": 0, "part": name, "x": float(x), "z": float(z)} for x, z in xy]
    return rows


def compute_profile3d(case: Case, point: SweepPoint) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(profile table, shapes) of one axisymmetric sweep point (no cache). A ``family:
    lowest`` vesicle point is the lowest over its families (:mod:`nlp.families3d`)."""
    if point.family == LOWEST:
        return _lowest_profile3d(case, point)
    particle = particle3d_of(point)
    table, states = _family_profile(case, point, particle)
    return _finish(case, table, states, identity(point, particle))


def _family_profile(case: Case, point: SweepPoint, particle, seed=None,
                    ) -> tuple[pd.DataFrame, dict]:
    """The profile table of one particle and its solved states by branch and f. Wrapped from
    its pole (no ``seed``) the table starts with the unwrapped row at f = 0, whose gamma_eq is
    the exact onset; from a ``seed`` (:func:`nlp.continuation3d.energy_profile3d`) it has no
    such row (no state joins it to f = 0)."""
    from .continuation3d import energy_profile3d

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ProfileWarning)    # said in the stop column
        prof = energy_profile3d(particle, point.sigma, f_start=case.wrapping.f_start,
                                f_step=case.wrapping.f_step, modes=case.numerics.modes,
                                seed=seed)
    table = prof.table.copy()
    table["stop"] = table["stop"].fillna("")
    start = table[table["lowest"].astype(bool)].sort_values("f").iloc[:1].copy()
    if len(start) and seed is None:
        start = start.assign(f=0.0, dE_el=0.0, gamma_eq=onset(particle), psi_left=0.0,
                             psi_right=0.0, full_wrap=False, residual=0.0, iterations=0,
                             solve_s=0.0, lowest=True, converged=True)
        table = pd.concat([start, table], ignore_index=True)
    return table, prof.states


def _lowest_profile3d(case: Case, point: SweepPoint) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The ``family: lowest`` point: the profile of every family of
    :func:`nlp.families3d.wrapped_families` (rigid: the reference only) and of
    :func:`nlp.families3d.seeded_families` (from a state continued in v), on one reference."""
    v = float(point.v)
    families = wrapped_families(v)
    if not families:
        raise ValueError(f"particle.family: lowest: no free shape of v = {v:g} is convex at "
                         f"its lower pole (every family would first touch along a ring)")
    seeded = seeded_families(v, point.k)
    modes = case.numerics.modes
    shifts = reference_shift(v, point.k, (*families, *seeded), modes, reference=families)
    tables, states = {}, {}
    for family in (f for f in families if f in shifts):
        _add(tables, states, family, _family_profile(case, point, particle3d_of(point, family)))
    missing = []
    for family in seeded:
        seed = _seed(case, point, family)
        try:
            if seed is None:
                raise RuntimeError("its continuation in v did not converge")
            _add(tables, states, family,
                 _family_profile(case, point, particle3d_of(point, family), seed))
        except RuntimeError as err:       # said in every stop: the lowest may be missed
            missing.append(f"family {family} not followed: no seeded state ({err})")
    reference = particle3d_of(point, min(families, key=lambda f: shifts.get(f, math.inf)))
    ident = {"shape": "vesicle", "family": LOWEST,
             "aspect_ratio": float(reference.aspect_ratio)}
    table = lowest_over_families(tables, {f: shifts[f] for f in tables})
    if missing:
        table["stop"] = table["stop"].astype(str) + "; " + "; ".join(missing)
    return _finish(case, table, states, ident)


def _add(tables: dict, states: dict, family: str, found: tuple[pd.DataFrame, dict]) -> None:
    tables[family] = found[0]
    states.update({f"{family}{SEP}{b}": s for b, s in found[1].items()})


def _seed(case: Case, point: SweepPoint, family: str):
    """The seed of a seeded family (:func:`nlp.families3d.seed_by_volume`) at the grid f
    nearest :data:`nlp.families3d.SEED_F`, or None."""
    from .axisym import Numerics3D

    w = case.wrapping
    f = w.f_start + w.f_step * round((SEED_F - w.f_start) / w.f_step)
    return seed_by_volume(float(point.v), point.k, point.sigma, family, float(f),
                          Numerics3D(modes=case.numerics.modes))


def _finish(case: Case, table: pd.DataFrame, states: dict,
            ident: dict[str, object]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(table, shapes) with the identity columns ``ident``."""
    table = table.assign(**ident)
    shapes = _shapes(case, table, states, float(table["v"].iloc[0]))
    if not shapes.empty:   # the identity, so that the shape galleries can name the particle
        shapes = shapes.assign(geometry="axisymmetric", **ident)
    return table, shapes


def _shapes(case: Case, table: pd.DataFrame, states: dict, v: float) -> pd.DataFrame:
    """Meridian sections at ``case.wrapping.shapes_at`` (nearest state of the lowest branch on
    the grid; ``states`` by branch and f) and at the last resolved state; empty without
    ``shapes_at``."""
    if not case.wrapping.shapes_at:
        return pd.DataFrame(columns=SHAPE_COLUMNS)
    low = table[table["lowest"].astype(bool) & ~table["full_wrap"].astype(bool)]
    found = [(str(b), float(f)) for b, f in zip(low["branch"], low["f"], strict=True)
             if float(f) in states.get(str(b), {})]
    if not found:
        return pd.DataFrame(columns=SHAPE_COLUMNS)
    fs = np.array([f for _, f in found])
    want = {int(np.argmin(np.abs(fs - f))) for f in case.wrapping.shapes_at} | {int(np.argmax(fs))}
    rows = []
    for i in sorted(want, key=lambda j: fs[j]):
        branch, f = found[i]
        rows += _shape_rows(states[branch][f], v, branch)
    return pd.DataFrame(rows, columns=SHAPE_COLUMNS)
