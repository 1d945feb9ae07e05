"""What solving costs: one Ipopt solve's record (:class:`Solve`) and a profile's totals
(:class:`ProfileStats`), shared by the planar (nlp.state, nlp.continuation) and the
axisymmetric (nlp.axisym, nlp.elastic3d, nlp.continuation3d) solvers. No CasADi here.

Public: :class:`Solve`, :class:`ProfileStats`, :class:`SolvedVariant`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class SolvedVariant(Protocol):
    """Which NLP a solve used (:class:`nlp.state.Variant`, :class:`nlp.axisym.Variant3D`):
    anything that says whether its non-penetration rows were on."""

    contact: bool


@dataclass(frozen=True)
class Solve:
    """One Ipopt solve of a state's NLP: its variant, iterations and wall times (s): the solver
    call (``ipopt_s``; of it, Ipopt's Lagrangian Hessian ``hessian_s``, 0 where not timed) and
    the decoding of its solution (``decode_s``: geometry and the crossing check)."""

    variant: SolvedVariant
    iterations: int
    ipopt_s: float
    decode_s: float
    hessian_s: float = 0.0


@dataclass(frozen=True)
class ProfileStats:
    """What computing a profile cost (like PyBaMM's ``Solution`` counters): the states solved
    (:func:`nlp.solve_state` calls; in 3D :func:`nlp.elastic3d.solve_any3d` calls) and how many
    did not converge, every Ipopt solve they took (:class:`Solve`, in order), the seconds spent
    building NLPs (first use of a variant in this process), the profile's wall time (s), and
    the second-order stability tests of symmetric states
    (:func:`nlp.stability.symmetric_state_unstable`: how many, and their seconds; 0 in 3D)."""

    states: int
    failed: int
    solves: tuple[Solve, ...]
    build_s: float
    wall_s: float
    stability_tests: int = 0
    stability_s: float = 0.0

    def count(self, contact: bool | None = None) -> int:
        """Ipopt solves (``contact``: only those with / without non-penetration rows)."""
        return len(self._of(contact))

    def iterations(self, contact: bool | None = None) -> int:
        """Ipopt iterations, summed (``contact`` as for :meth:`count`)."""
        return sum(s.iterations for s in self._of(contact))

    def seconds(self, part: str = "ipopt_s", contact: bool | None = None) -> float:
        """Summed time of one part of the solves: ``ipopt_s``, ``hessian_s`` or ``decode_s``."""
        if part not in ("ipopt_s", "hessian_s", "decode_s"):
            raise ValueError(f"part must be ipopt_s, hessian_s or decode_s, got {part!r}")
        return float(sum(getattr(s, part) for s in self._of(contact)))

    def _of(self, contact: bool | None) -> list[Solve]:
        return [s for s in self.solves if contact is None or s.variant.contact == contact]
