"""The lowest state over the free-shape families of one elastic vesicle particle (3D).

An elastic vesicle of reduced volume v and stiffness ratio k is one particle whatever shape it
starts from: prolate and oblate are families of its *states*, not two particles. Each family's
profile (:func:`nlp.continuation3d.energy_profile3d`) measures dE_el from its own free shape,
so the families are compared by their whole elastic energy k B_free(family) + dE_el (units
pi kappa2). :func:`lowest_over_families` puts the profiles of the families on one reference,
the least-bending free shape among those wrapped from the pole, and marks the lowest state at
every f over all of them; that is the profile of ``family: lowest`` (cases/vesicle3d.yaml).

Families whose free shape is convex at its lower pole are wrapped from it
(:func:`wrapped_families`). A biconcave free shape (the oblate one from v ~ 0.88 down) first
touches the membrane along a ring, which the elastic model does not wrap; its wrapped states
with a flattened contact face exist all the same and are reached by continuation in v from
v = 0.95 (:func:`seed_by_volume`, :func:`seeded_families`).

Public: :data:`LOWEST`, :data:`CANDIDATES`, :func:`wrapped_families`,
:func:`reference_shift`, :func:`seeded_families`, :func:`seed_by_volume`,
:func:`lowest_over_families`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from .lowest import violations

#: The ``family`` of a vesicle sweep point that is the lowest over :func:`wrapped_families`
#: and :func:`seeded_families`.
LOWEST = "lowest"
#: The free-shape families a ``family: lowest`` point may be wrapped from (the stomatocyte
#: wraps only to its rim, and a soft one relaxes at once onto the oblate's seeded state:
#: docs/findings.md).
CANDIDATES = ("prolate", "oblate")
#: Two families' states at the same f are the same state within this (pi kappa2): a soft
#: vesicle reached from either free shape is one state (test_families3d), and the lowest flag
#: then goes to the family of least free bending.
SAME = 1e-6
#: Separator of a family and its branch in a combined table's ``branch`` (``oblate:flattened``).
SEP = ":"


def wrapped_families(v: float) -> tuple[str, ...]:
    """The families of :data:`CANDIDATES` whose free shape at reduced volume v is convex at its
    lower pole (dpsi/ds >= 0 there), in that order; ``("prolate",)`` at v = 1 (the sphere)."""
    if v == 1.0:
        return CANDIDATES[:1]
    from .axisym import pole_curvature  # the solver side, loaded only when solving
    from .elastic3d import ElasticVesicle3D

    return tuple(fam for fam in CANDIDATES
                 if pole_curvature(ElasticVesicle3D(v, 1.0, fam).rigid) >= 0.0)


def reference_shift(v: float, k: float, families: tuple[str, ...], modes: int,
                    reference: tuple[str, ...] | None = None) -> dict[str, float]:
    """family -> k (B_free(family) - B_ref) (pi kappa2): what to add to that family's dE_el to
    measure it from the reference, the family of least free bending B_free (units pi kappa1,
    at ``modes``) among ``reference`` (default ``families``: those wrapped from the pole, whose
    unwrapped state starts the profile). Rigid (k = inf): 0 for the reference, which is then
    the only family (a rigid particle is one frozen shape)."""
    from .elastic3d import ElasticVesicle3D

    reference = reference or families
    bending = {fam: ElasticVesicle3D(v, 1.0, fam).free_bending(modes)
               for fam in dict.fromkeys((*families, *reference))}
    ref = min(reference, key=bending.get)
    if not np.isfinite(k):
        return {ref: 0.0}
    return {fam: k * (bending[fam] - bending[ref]) for fam in families}


#: Families seeded by continuation in v (:func:`seed_by_volume`) start from this reduced volume,
#: where every family of :data:`CANDIDATES` is convex at its pole, at this wrapping degree
#: (their contact face is flattened there, so the states exist where the free shape is
#: biconcave), in steps of at most SEED_DV.
SEED_VOLUME = 0.95
SEED_F = 0.3
SEED_DV = 0.01


def seeded_families(v: float, k: float) -> tuple[str, ...]:
    """The families of :data:`CANDIDATES` an elastic vesicle of reduced volume v is wrapped in
    by :func:`seed_by_volume` (biconcave at v, so not wrapped from the pole, and v below
    :data:`SEED_VOLUME`); none for a rigid particle."""
    if not np.isfinite(k) or v >= SEED_VOLUME:
        return ()
    return tuple(fam for fam in CANDIDATES if fam not in wrapped_families(v))


def seed_by_volume(v: float, k: float, sigma: float, family: str, f: float, numerics):
    """A wrapped state of the elastic vesicle (v, k, ``family``) at wrapping degree f, found by
    continuation: in f from :data:`SEED_VOLUME`'s free shape (f = 0.05, 0.1, ..., f), then in
    v down to v in steps of at most :data:`SEED_DV` (warm starts; dE_el of each step from that
    v's free shape). None if a step does not converge."""
    from .elastic3d import ElasticVesicle3D, solve_elastic3d

    st = None
    for g in (*np.arange(0.05, f - 1e-9, 0.05), f):
        st = solve_elastic3d(ElasticVesicle3D(SEED_VOLUME, k, family), sigma, float(g),
                             numerics=numerics, guess=st)
        if not st.converged:
            return None
    steps = max(1, int(np.ceil((SEED_VOLUME - v) / SEED_DV - 1e-9)))
    for u in np.linspace(SEED_VOLUME, v, steps + 1)[1:]:
        st = solve_elastic3d(ElasticVesicle3D(float(u), k, family), sigma, f,
                             numerics=numerics, guess=st)
        if not st.converged:
            return None
    return st


def lowest_over_families(tables: Mapping[str, pd.DataFrame],
                         shifts: Mapping[str, float]) -> pd.DataFrame:
    """One profile table of several families' profile tables of the same particle and tension.

    Args:
        tables: family -> its profile table (the columns of nlp.execute3d, one ``full_wrap``
            row at f = 1, ``lowest`` within the family).
        shifts: family -> what to add to its dE_el (:func:`reference_shift`).

    Returns:
        The rows of every family, dE_el on the common reference, ``branch`` prefixed with the
        family (``prolate:axisymmetric``), ``lowest`` re-marked over all families: a row is
        lowest where no other family's lowest curve (interpolated in f where it has no row)
        lies below it (within :data:`SAME`, a tie, the family of the smaller shift wins).
        Of the enveloped rows only that of the family of the lowest state at the largest f
        below 1 is kept, with gamma_eq the slope of the straight join from that state
        (dE_el' = 2 gamma_eq), and on its branch. Violations of the combined lowest curve
        (nlp.lowest) are appended to the stops (:func:`_report`).
    """
    parts = {}
    for fam, table in tables.items():
        t = table.copy()
        t["dE_el"] = t["dE_el"] + shifts[fam]
        t["branch"] = fam + SEP + t["branch"].astype(str)
        parts[fam] = t
    curves = {fam: _curve(t) for fam, t in parts.items()}
    order = sorted(parts, key=lambda fam: shifts[fam])      # the reference first
    for i, fam in enumerate(order):
        t = parts[fam]
        t["lowest"] = _below_others(t, {o: curves[o] for o in order[:i]}, first=False)
        t["lowest"] &= _below_others(t, {o: curves[o] for o in order[i + 1:]}, first=True)
    rows = pd.concat(list(parts.values()), ignore_index=True)
    return _report(_one_enveloped_row(rows))


def _curve(t: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(f, dE_el) of a family's lowest states below f = 1, sorted in f."""
    low = t[t["lowest"].astype(bool) & ~t["full_wrap"].astype(bool)].sort_values("f")
    return low["f"].to_numpy(float), low["dE_el"].to_numpy(float)


def _below_others(t: pd.DataFrame, others: Mapping[str, tuple[np.ndarray, np.ndarray]],
                  first: bool) -> pd.Series:
    """The ``lowest`` flags of one family's rows against the lowest curves of ``others``: a
    row stays lowest unless another curve lies below it by more than :data:`SAME` (``first``:
    this family wins a tie) or at all, within SAME (the others win ties)."""
    keep = t["lowest"].astype(bool) & ~t["full_wrap"].astype(bool)
    f = t["f"].to_numpy(float)
    tie = -SAME if first else SAME
    for fs, es in others.values():
        if not len(fs):
            continue
        inside = (f >= fs[0] - 1e-12) & (f <= fs[-1] + 1e-12)
        lower = inside & (np.interp(f, fs, es) < t["dE_el"].to_numpy(float) + tie)
        keep &= ~lower
    return keep | t["full_wrap"].astype(bool)


def _one_enveloped_row(rows: pd.DataFrame) -> pd.DataFrame:
    """``rows`` with one full_wrap row, that of the family of the lowest state at the largest
    f below 1 (the neck that closes is that state's), joined to it."""
    full = rows["full_wrap"].astype(bool)
    low = rows[rows["lowest"].astype(bool) & ~full]
    last = low.loc[low["f"].idxmax()]
    family = str(last["branch"]).split(SEP)[0]
    mine = full & rows["branch"].astype(str).str.startswith(family + SEP)
    best = rows.loc[mine if mine.any() else full, "dE_el"].idxmin()
    rows = rows[~full | (rows.index == best)].copy()
    e_full = float(rows.loc[best, "dE_el"])
    rows.loc[best, "gamma_eq"] = (e_full - float(last["dE_el"])) / (2.0 * (1.0 - last["f"]))
    rows.loc[best, "branch"] = last["branch"]
    rows.loc[best, "stop"] = last["stop"]
    return rows.sort_values(["f", "branch"], kind="stable").reset_index(drop=True)


def _report(rows: pd.DataFrame) -> pd.DataFrame:
    """``rows`` with the violations of the combined lowest curve (:func:`nlp.lowest.violations`:
    e.g. a family's lowest branch that ends, unresolved, below the other's) appended to the
    stop of every branch that is lowest somewhere, as each family's profile does for its own."""
    found = violations(rows)
    if not found:
        return rows
    note = "; unresolved: " + "; ".join(v.describe() for v in found)
    low = rows["branch"].isin(set(rows.loc[rows["lowest"].astype(bool), "branch"]))
    rows = rows.copy()
    rows.loc[low, "stop"] = rows.loc[low, "stop"].astype(str) + note
    return rows
