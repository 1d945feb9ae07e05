"""One rule for the wrapping phases in every figure: label -> category -> colour and name.

A phase label of :func:`nlp.phases.phase_map` lists every local minimum of the total energy,
the stable (lowest) one first: ``no``, ``partial``, ``partial+full``, ``full+partial``, ``full``
(the five phases of the paper's Fig. 4) and, for profiles with several barriers, longer labels
such as ``partial+partial`` or ``no+partial+partial``. A trailing ``?`` marks an incomplete
profile (full wrapping not reached), whose phase may still change.

:func:`phase_category` maps a label to one of :data:`CATEGORIES`: the stable state, and which
states are metastable when that matters for wrapping (is full wrapping among them?). The
Fig. 4 phase of a label (:func:`fig4_phase`) is read from its category. The
colours (:data:`PHASE_COLORS`) and readable names (:data:`PHASE_NAMES`) are used by
:mod:`nlp.plots` and :mod:`nlp.design` alike. Nothing here imports the solver.
"""

from __future__ import annotations

import math

__all__ = ["CATEGORIES", "FIG4_PHASES", "PHASE_COLORS", "PHASE_NAMES", "fig4_phase",
           "is_incomplete", "phase_category", "phase_legend_label"]

#: The five phases of the paper's Fig. 4, in order of increasing adhesion.
FIG4_PHASES = ("no", "partial", "partial+full", "full+partial", "full")
#: Every colour category, in order of increasing adhesion (``other``: an unreadable label).
CATEGORIES = ("no", "no+partial", "partial", "partial+partial", "partial+full",
              "full+partial", "full", "other")
PHASE_COLORS: dict[str, str] = {
    "no": "#dcdcdc",
    "no+partial": "#c3d6ea",
    "partial": "#8fb4d9",
    "partial+partial": "#4f86c0",
    "partial+full": "#fdd49e",
    "full+partial": "#f4874b",
    "full": "#41ab5d",
    "other": "#9a9a9a",
}
PHASE_NAMES: dict[str, str] = {
    "no": "no wrapping",
    "no+partial": "no wrapping, partial metastable",
    "partial": "partial wrapping",
    "partial+partial": "partial, another partial (or no) state metastable",
    "partial+full": "partial, full wrapping metastable",
    "full+partial": "full, partial wrapping metastable",
    "full": "full wrapping only",
    "other": "unclassified label",
}


def is_incomplete(phase: object) -> bool:
    """True for a label of an incomplete profile (ends in ``?``)."""
    return isinstance(phase, str) and phase.endswith("?")


def phase_category(phase: object) -> str | None:
    """The colour category (one of :data:`CATEGORIES`) of a phase label; None for no label.

    The stable state decides, refined by the metastable ones: ``full`` alone -> ``full``, with
    anything after it -> ``full+partial``; stable ``partial`` with full wrapping among the
    others -> ``partial+full``, with only partial/no states -> ``partial+partial``, alone ->
    ``partial``; stable ``no`` alone -> ``no``, else ``no+partial``. A trailing ``?`` is
    ignored here (see :func:`is_incomplete`); anything else is ``other``.
    """
    if phase is None or (isinstance(phase, float) and math.isnan(phase)):
        return None
    if not isinstance(phase, str) or not phase.rstrip("?"):
        return "other"
    stable, *rest = phase.rstrip("?").split("+")
    if not {stable, *rest} <= {"no", "partial", "full"}:
        return "other"
    if stable == "full":
        return "full+partial" if rest else "full"
    if stable == "partial":
        if "full" in rest:
            return "partial+full"
        return "partial+partial" if rest else "partial"
    return "no+partial" if rest else "no"


#: The Fig. 4 phase of each colour category that is not one itself (the stable state decides).
_TO_FIG4 = {"no+partial": "no", "partial+partial": "partial"}


def fig4_phase(phase: object) -> str | None:
    """The phase of the paper's Fig. 4 (one of :data:`FIG4_PHASES`) that a label belongs to:
    its :func:`phase_category`, with ``no+partial`` -> ``no`` and ``partial+partial`` ->
    ``partial``; ``other`` for an incomplete profile (``?``) or an unreadable label; None for
    no label."""
    category = phase_category(phase)
    if category is None:
        return None
    return "other" if is_incomplete(phase) else _TO_FIG4.get(category, category)


def phase_legend_label(category: str) -> str:
    """Legend text of a category: its label and its readable name."""
    return f"{category}: {PHASE_NAMES[category]}"
