"""The design question: the smallest reduced area v (planar) or reduced volume v
(axisymmetric vesicle particles) at which a particle is fully wrapped.

For one stiffness ratio k, reduced tension sigma-bar and reduced adhesion gamma-bar (docs/model.md
§1, or physical inputs via ``units:``, §10), :func:`design_scan` evaluates the elastic energy
profile at a coarse grid of v (a case's ``design:`` block), classifies the wrapping phase at
gamma-bar with :func:`nlp.phases.phase_map` (docs/model.md §7), and bisects in v for two thresholds:

- ``fw_only``: the smallest v at which full wrapping is the only stable state (phase ``full``);
- ``fw_stable``: the smallest v at which full wrapping is the stable (lowest) state (the phase
  label starts with ``full``: ``full`` or ``full+partial``).

Both assume that the phase improves with v (slender particles are harder to wrap, the paper's
Figs. 5-6). Every v evaluated, coarse or bisection, is a full profile computed by
:func:`nlp.execute.run_sweep`, so it is cached in ``out_dir/.cache`` under the same key as
``nlp run`` would use. Incomplete profiles (phase label ending in ``?``) never count as fully
wrapped.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from . import phases, plots, style
from .case import Case, DesignSpec
from .execute import ProfileResult, run_sweep
from .store import write_csv_atomic

__all__ = ["CRITERIA", "DesignResult", "Threshold", "boundary_crossing", "design_figure",
           "design_scan", "fully_wrapped_only", "fully_wrapped_stable"]

COLUMNS = ["v", "k", "sigma", "gamma", "phase", "stable_f", "gamma_fw_only", "gamma_fw_stable"]
#: The v axis of design.png, by the case's geometry.
V_LABELS = {"planar": "reduced area v", "axisymmetric": "reduced volume v"}
#: Bisection rounds never exceed this (each halves the bracket).
MAX_ROUNDS = 60


def fully_wrapped_only(phase: object) -> bool:
    """Full wrapping is the only stable state: the phase label is exactly ``full``."""
    return phase == "full"


def fully_wrapped_stable(phase: object) -> bool:
    """Full wrapping is the stable (lowest) state: the first label is ``full`` (no ``?``)."""
    return isinstance(phase, str) and phase.split("+")[0] == "full"


#: name -> (description, predicate on the phase label)
CRITERIA: dict[str, tuple[str, Callable[[object], bool]]] = {
    "fw_only": ("full wrapping the only stable state", fully_wrapped_only),
    "fw_stable": ("full wrapping the stable state", fully_wrapped_stable),
}


@dataclass(frozen=True)
class Threshold:
    """The bracket (lo, hi] of one threshold in v: the criterion fails at v = lo and holds at
    v = hi and at every evaluated v above. NaN ends mean no bracket; ``note`` says why."""

    name: str
    lo: float
    hi: float
    note: str = ""

    @property
    def value(self) -> float:
        """Best estimate of the threshold v: the bracket's midpoint (NaN without a bracket)."""
        return 0.5 * (self.lo + self.hi)

    @property
    def width(self) -> float:
        """Bracket width hi - lo in v (NaN without a bracket)."""
        return self.hi - self.lo

    @property
    def found(self) -> bool:
        """True if the criterion changes inside the interval searched."""
        return math.isfinite(self.value)


@dataclass
class DesignResult:
    """What :func:`design_scan` found. ``table``: the rows of design.csv (one per evaluated v,
    sorted by v); ``fw_only``, ``fw_stable``: the thresholds; ``written``: files by name;
    ``computed`` / ``cached``: profiles solved / read from the cache; ``seconds``: solve time."""

    case: Case
    table: pd.DataFrame
    fw_only: Threshold
    fw_stable: Threshold
    written: dict[str, Path] = field(default_factory=dict)
    computed: int = 0
    cached: int = 0
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """A few lines for the terminal: inputs used, phase at each v, the two thresholds."""
        case, spec = self.case, self.case.design
        k = case.particles[0].stiffness_ratios[0]
        stiff = "rigid" if math.isinf(k) else f"k = {k:g}"
        lines = [f"design {case.name}: {stiff}, sigma-bar = {case.tensions[0]:.4f}, "
                 f"gamma-bar = {case.outputs.adhesion[0]:.4f}; "
                 f"v in [{spec.v_start:g}, {spec.v_stop:g}],"
                 f" tolerance {spec.tolerance:g}; {len(self.table)} profiles "
                 f"({self.computed} computed, {self.cached} cached)"]
        u = case.units
        if u is not None:
            adhesion = f"gamma = {u.adhesion_of(case.outputs.adhesion[0]):.4g} kBT/nm^2"
            if u.ligand_density_per_um2 is not None and u.bond_energy_kBT is not None:
                adhesion += (f" (xi_L = {u.ligand_density_per_um2[0]:g} um^-2 x e_RL = "
                             f"{u.bond_energy_kBT[0]:g} kBT)")
            lines.append(f"  physical inputs: a = {u.radius_nm:g} nm, kappa2 = {u.kappa_kBT:g} "
                         f"kBT, sigma = {u.tension_of(case.tensions[0]):.4g} mN/m, {adhesion}, "
                         f"T = {u.temperature_K:g} K")
        lines.append("  phase at v: " + ", ".join(
            f"{v:.4g} {p}" for v, p in zip(self.table["v"], self.table["phase"], strict=True)))
        for t in (self.fw_only, self.fw_stable):
            what = CRITERIA[t.name][0]
            if t.found:
                cross = boundary_crossing(self.table, "gamma_" + t.name)
                check = "" if math.isnan(cross) else (
                    f"; cross-check: gamma_{t.name}(v) = gamma-bar at v ~ {cross:.4f}")
                lines.append(f"  {what}: v >= {t.value:.4f} (bracket {t.lo:.4f}..{t.hi:.4f}, "
                             f"width {t.width:.4f}{check})")
            else:
                lines.append(f"  {what}: no threshold in the interval ({t.note})")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


# ---------------------------------------------------------------- classification


def _profile_rows(res: ProfileResult) -> pd.DataFrame:
    """The profile table of one result, as :mod:`nlp.phases` wants it (rows with an f; an
    axisymmetric table in the energy units of nlp.phases, so its gamma-bar are the case's)."""
    t = res.table.dropna(subset=["f"]).copy()
    for col in ("lowest", "full_wrap", "converged"):
        t[col] = t[col].astype(bool)
    if res.point.geometry == "axisymmetric":
        from .continuation3d import for_phases

        t = for_phases(t)
    return t


def classify(case: Case, res: ProfileResult) -> dict[str, object]:
    """The design.csv row of one profile: phase and stable f at the case's gamma-bar
    (:func:`nlp.phases.phase_map`) and the gamma_fw_* boundaries of the profile."""
    point, gamma = res.point, case.outputs.adhesion[0]
    row: dict[str, object] = {"v": point.v, "k": point.k, "sigma": point.sigma, "gamma": gamma,
                              "phase": None, "stable_f": math.nan,
                              "gamma_fw_only": math.nan, "gamma_fw_stable": math.nan}
    t = _profile_rows(res)
    if not t.empty:
        pm = phases.phase_map(t, [gamma]).iloc[0]
        b = phases.boundaries(t).iloc[0]
        row.update(phase=pm["phase"], stable_f=float(pm["stable_f"]),
                   gamma_fw_only=float(b["gamma_fw_only"]),
                   gamma_fw_stable=float(b["gamma_fw_stable"]))
    row.update(case.physical_columns(point.sigma, gamma))
    return row


def bracket(vs: Sequence[float], phase_labels: Sequence[object], name: str) -> Threshold:
    """The threshold ``name`` (a key of :data:`CRITERIA`) from phases at sorted v values: the
    last v where the criterion fails and the next v (where it holds)."""
    ok = [CRITERIA[name][1](p) for p in phase_labels]
    if not any(ok):
        return Threshold(name, vs[-1], math.nan, f"not reached up to v = {vs[-1]:g}")
    if all(ok):
        return Threshold(name, math.nan, vs[0], f"already at v = {vs[0]:g}, the start")
    i = max(j for j, x in enumerate(ok) if not x)
    if i == len(vs) - 1:
        return Threshold(name, vs[-1], math.nan,
                         f"fails again at v = {vs[-1]:g}, the stop (phase not monotonic in v)")
    note = "" if not any(ok[:i]) else "phase not monotonic in v: the last change is reported"
    return Threshold(name, vs[i], vs[i + 1], note)


def boundary_crossing(table: pd.DataFrame, column: str) -> float:
    """v at which the boundary ``column`` (gamma_fw_only or gamma_fw_stable, per evaluated v)
    falls to the table's gamma-bar: linear between the last pair of evaluated v where it goes
    from above to at or below; NaN if it never does. An independent estimate of the threshold
    from :func:`nlp.phases.boundaries` (it resolves the slope at a reorientation kink, which
    :func:`nlp.phases.phase_map` interpolates across)."""
    t = table.sort_values("v")
    v = t["v"].to_numpy(float)
    d = t[column].to_numpy(float) - t["gamma"].to_numpy(float)
    cross = math.nan
    for j in range(len(v) - 1):
        if d[j] > 0.0 >= d[j + 1]:
            cross = float(v[j] + (v[j + 1] - v[j]) * d[j] / (d[j] - d[j + 1]))
    return cross


# ---------------------------------------------------------------- the scan


def _at(case: Case, vs: Sequence[float]) -> Case:
    """The design case with its one particle block's v values set to ``vs`` (an axisymmetric
    vesicle block: with its family, and no aspect ratio, at each)."""
    block = case.particles[0]
    vs = tuple(float(v) for v in vs)
    if block.families:
        block = dataclasses.replace(block, aspect_ratios=(None,) * len(vs),
                                    families=(block.families[0],) * len(vs))
    return dataclasses.replace(case, particles=(dataclasses.replace(block, reduced_areas=vs),))


def _bisection_steps(spec: DesignSpec) -> int:
    """Halvings that take one coarse v interval below the tolerance."""
    spacing = (spec.v_stop - spec.v_start) / (spec.grid - 1)
    return max(0, math.ceil(math.log2(spacing / spec.tolerance))) if spacing > spec.tolerance \
        else 0


def design_scan(case: Case, out_dir: str | Path, *, workers: int = 1, fresh: bool = False,
                report: Callable[[int, int, ProfileResult], None] | None = None,
                ) -> DesignResult:
    """Phase against v and the two full-wrapping thresholds of a design case.

    Args:
        case: a validated case with a ``design:`` block (one k, sigma-bar, gamma-bar).
        out_dir: where design.csv, design.png and the profile cache (``.cache``) go.
        workers: processes for the coarse grid and for the bisection points of a round.
        fresh: recompute profiles, ignoring (and overwriting) the cache.
        report: called as ``report(done, total, result)`` after each profile; ``total`` is an
            estimate (coarse grid plus the bisection steps), raised if exceeded.

    Each bisection round evaluates the midpoint of every threshold's bracket wider than the
    tolerance (the two brackets may coincide); the points do not depend on ``workers``.
    """
    spec = case.design
    if spec is None:
        raise ValueError("the case has no design: block")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = spec.grid_points()
    counter = {"done": 0, "total": len(grid) + 2 * _bisection_steps(spec)}
    rows: dict[float, dict[str, object]] = {}
    result = DesignResult(case, pd.DataFrame(columns=COLUMNS), Threshold("fw_only", math.nan,
                          math.nan), Threshold("fw_stable", math.nan, math.nan))

    def tick(_done: int, _total: int, res: ProfileResult) -> None:
        counter["done"] += 1
        counter["total"] = max(counter["total"], counter["done"])
        if report:
            report(counter["done"], counter["total"], res)

    def evaluate(vs: Sequence[float]) -> None:
        for res in run_sweep(_at(case, vs), out / ".cache", workers=workers, fresh=fresh,
                             report=tick):
            rows[float(res.point.v)] = classify(case, res)
            result.cached += int(res.cached)
            result.computed += int(not res.cached)
            result.seconds += res.seconds

    def thresholds() -> dict[str, Threshold]:
        vs = sorted(rows)
        labels = [rows[v]["phase"] for v in vs]
        return {name: bracket(vs, labels, name) for name in CRITERIA}

    evaluate(grid)
    for _ in range(MAX_ROUNDS):
        mids = sorted({round(t.value, 12) for t in thresholds().values()
                       if t.found and t.width > spec.tolerance} - set(rows))
        if not mids:
            break
        brackets = {(t.lo, t.hi) for t in thresholds().values()
                    if t.found and t.width > spec.tolerance}  # coinciding ones count once
        counter["total"] = counter["done"] + sum(
            max(1, math.ceil(math.log2((hi - lo) / spec.tolerance))) for lo, hi in brackets)
        evaluate(mids)
    found = thresholds()
    result.fw_only, result.fw_stable = found["fw_only"], found["fw_stable"]
    table = pd.DataFrame([rows[v] for v in sorted(rows)])
    result.table = table
    unsure = [f"{v:g}" for v, p in zip(table["v"], table["phase"], strict=True)
              if not isinstance(p, str) or p.endswith("?")]
    if unsure:
        result.notes.append("incomplete profiles (counted as not fully wrapped) at v = "
                            + ", ".join(unsure))
    result.notes += [f"{CRITERIA[t.name][0]}: {t.note}" for t in found.values()
                     if t.found and t.note]
    result.written["design.csv"] = write_csv_atomic(table, out / "design.csv")
    result.written["design.png"] = plots.save(
        design_figure(table, result.fw_only, result.fw_stable, title=case.name,
                      v_label=V_LABELS[case.geometry]),
        out / "design.png")
    return result


# ---------------------------------------------------------------- figure


def design_figure(table: pd.DataFrame, fw_only: Threshold | None = None,
                  fw_stable: Threshold | None = None, title: str = "",
                  v_label: str = "reduced area v") -> Figure:
    """Phase against v (top: a categorical strip, one cell per evaluated v, coloured by the
    one phase rule of :mod:`nlp.style`, as in every figure; incomplete profiles hatched) and
    the boundaries gamma_fw_only(v), gamma_fw_stable(v) against the adhesion gamma-bar used
    (bottom). Thresholds: vertical lines, solid for
    ``fw_only``, dashed for ``fw_stable``, with their brackets shaded; ``v_label`` names the
    v axis."""
    t = table.sort_values("v")
    v = t["v"].to_numpy(float)
    fig = Figure(figsize=(8.0, 4.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2.4))
    edges = np.r_[v[0], 0.5 * (v[1:] + v[:-1]), v[-1]] if len(v) > 1 else np.r_[v, v]
    cats = [c for c in style.CATEGORIES if c in {style.phase_category(p) for p in t["phase"]}]
    for j, phase in enumerate(t["phase"]):
        c = style.phase_category(phase)
        if c is not None:
            top.axvspan(edges[j], edges[j + 1], facecolor=style.PHASE_COLORS[c], lw=0,
                        hatch="xx" if style.is_incomplete(phase) else None, edgecolor="0.4")
    top.plot(v, np.full(len(v), 0.5), ls="none", marker="|", color="0.2", ms=8)
    top.set_yticks([])
    top.set_ylim(0, 1)
    top.set_title(f"{title}: phase at {plots.GAMMA} = {t['gamma'].iloc[0]:g}" if title else
                  f"phase at {plots.GAMMA} = {t['gamma'].iloc[0]:g}", fontsize=10)
    bottom.plot(v, t["gamma_fw_only"], "o-", color="k", ms=3, lw=1,
                label="gamma_fw_only: above, full wrapping only")
    bottom.plot(v, t["gamma_fw_stable"], "s--", color="0.45", ms=3, lw=1,
                label="gamma_fw_stable: above, full wrapping stable")
    bottom.axhline(t["gamma"].iloc[0], color="#d7191c", lw=0.8,
                   label=f"{plots.GAMMA} used = {t['gamma'].iloc[0]:g}")
    for thr, ls, what in ((fw_only, "-", "only"), (fw_stable, "--", "stable")):
        if thr is None or not thr.found:
            continue
        for ax in (top, bottom):
            ax.axvspan(thr.lo, thr.hi, color="0.3", alpha=0.15, lw=0)
            ax.axvline(thr.value, color="0.1", ls=ls, lw=1)
        bottom.annotate(f"full {what}: v = {thr.value:.3f}", (thr.value, 1.0),
                        xycoords=("data", "axes fraction"), xytext=(3, -12 if ls == "-" else -24),
                        textcoords="offset points", fontsize=7)
    bottom.set_xlabel(v_label)
    bottom.set_ylabel(plots.GAMMA)
    handles = [Patch(facecolor=style.PHASE_COLORS[c], label=style.phase_legend_label(c))
               for c in cats]
    if any(style.is_incomplete(p) for p in t["phase"]):
        handles.append(Patch(facecolor="white", hatch="xx", edgecolor="0.4",
                             label="incomplete profile: phase may change"))
    handles += bottom.get_legend_handles_labels()[0]
    fig.legend(handles=handles, fontsize=7, frameon=False, loc="outside right upper")
    return fig
