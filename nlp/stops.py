"""Why a piece of a branch ended, as data (like SciPy's ``OptimizeResult``: ``status`` apart from
``message``): a :class:`Stop` has a reason from a fixed vocabulary, the f where and the
direction of the continuation; :meth:`Stop.text` and :func:`describe_stops` write it as the
line of a profile table's ``stop`` column and of ``summary.csv``."""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The reasons a piece ends, and what each means.
STOP_REASONS: dict[str, str] = {
    "full": "full wrapping (f located to continuation.F_TOL)",
    "end": "the end of the f range",
    "fold": "a fold: the smallest continuation step still jumps",
    "snap": "a fold where the state snaps through to a lower one (it seeds a piece of its own)",
    "merged": "merges into another piece",
    "failed": "the solver failed at the smallest step",
    "no-start": "no converged symmetric state at the first grid point f",
    "crosses": "a piece of the f = 0 row alone: its state crosses into another below f",
    "none": "no asymmetric state found anywhere",
}
_WITH_F = ("fold", "snap", "merged", "failed", "no-start", "crosses")


class ProfileWarning(UserWarning):
    """A profile with a defect its table also records: no branch reached full wrapping, or
    the lowest curve stays unresolved (the ``stop`` column says where and why)."""


@dataclass(frozen=True)
class Stop:
    """Why a piece ended: ``reason`` (a key of ``STOP_REASONS``), ``f`` where (None for
    ``full``, ``end`` and ``none``) and ``direction`` of the continuation that ended (+1
    forward, -1 backward)."""

    reason: str
    f: float | None = None
    direction: int = 1

    def __post_init__(self) -> None:
        if self.reason not in STOP_REASONS:
            raise ValueError(f"Stop.reason must be one of {', '.join(STOP_REASONS)}, "
                             f"got {self.reason!r}")
        if (self.f is None) == (self.reason in _WITH_F):
            raise ValueError(f"Stop.f must be {'a number' if self.f is None else 'None'} "
                             f"for reason {self.reason!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"Stop.direction must be 1 or -1, got {self.direction!r}")

    def text(self) -> str:
        """The line written in the ``stop`` column."""
        way = "forward" if self.direction > 0 else "backward"
        fixed = {"full": "full wrapping", "end": "end of f range",
                 "none": "no asymmetric state found"}
        if self.reason in fixed:
            return fixed[self.reason]
        at = f"f = {self.f:.4f}"
        return {"fold": f"ends at a fold near {at} ({way})",
                "snap": f"ends at a fold near {at} ({way}): snaps through to a lower state",
                "merged": f"merges into another branch near {at} ({way})",
                "failed": f"solver failed near {at} ({way} continuation)",
                "no-start": f"no converged symmetric state at {at}",
                "crosses": f"crosses into another state below {at}"}[self.reason]


@dataclass(frozen=True)
class PieceStop:
    """How one piece of a branch ended: its number within the branch, its f range (NaN when
    it has no state) and its :class:`Stop` (None if neither continuation set one)."""

    piece: int
    f_range: tuple[float, float]
    stop: Stop | None


def stop_text(stop: Stop | None) -> str:
    """:meth:`Stop.text`, ``"?"`` for a piece without one."""
    return "?" if stop is None else stop.text()


def describe_stops(pieces: tuple[PieceStop, ...]) -> str:
    """One line for the pieces of a branch: the stop of a lone piece, else ``piece p (f0-f1):
    stop`` joined by ``"; "``."""
    if len(pieces) == 1:
        return stop_text(pieces[0].stop)
    return "; ".join(f"piece {p.piece} ({p.f_range[0]:.3f}-{p.f_range[1]:.3f}): "
                     f"{stop_text(p.stop)}" for p in pieces)


def no_piece(reason: str = "none") -> tuple[PieceStop, ...]:
    """The stops of a branch without any piece (``reason`` a key of ``STOP_REASONS``)."""
    return (PieceStop(0, (math.nan, math.nan), Stop(reason)),)
