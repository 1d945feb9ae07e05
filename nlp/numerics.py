"""Discretisation choices of the planar state NLP (light: no CasADi, so a validated case holds
one). :mod:`nlp.state` builds one CasADi solver per distinct :class:`Numerics`."""

from __future__ import annotations

from dataclasses import dataclass

from .validation import check_ipopt, check_modes


@dataclass(frozen=True)
class Numerics:
    """Discretisation choices (one CasADi solver per distinct value, see :func:`nlp.state.problem`).

    Attributes:
        modes: sine modes N per region (the paper: 80).
        nodes: Gauss-Legendre nodes per region (default N + 16 for ``tail``, 2 N + 20 for
            ``paper``; see docs/numerics.md).
        outer: ``"tail"`` or ``"paper"`` (the docstring of :mod:`nlp.state`).
        outer_length: length of each Fourier near segment for ``outer="tail"`` (a).
        projection: horizontal projection of each outer membrane for ``outer="paper"`` (a).
        hessian: where the Lagrangian Hessian comes from: ``"analytic"``: in closed form
            (:mod:`nlp.hessian`; for a rigid particle the rows of its rotation and contact
            position from CasADi), ``"casadi"``: CasADi's automatic one, ``"auto"``
            (default): analytic for elastic particles and for rigid ones from
            ``nlp.state.RIGID_ANALYTIC_MODES`` modes (``RIGID_CONTACT_ANALYTIC_MODES`` for the
            non-penetration NLPs; below, the rigid hybrid's Python overhead
            outweighs CasADi's small Hessian: bench/README.md). The paper's basis
            (``outer="paper"``) always uses CasADi's.
        ipopt: Ipopt options replacing the defaults of :func:`nlp.state.ipopt_options` (a mapping or
            (name, value) pairs; kept as sorted pairs, so a ``Numerics`` stays hashable):
            names and ranges in ``nlp.validation.IPOPT_SETTABLE``; empty: the defaults.
    """

    modes: int = 80
    nodes: int | None = None
    outer: str = "tail"
    outer_length: float = 3.0
    projection: float = 20.0
    hessian: str = "auto"
    ipopt: tuple[tuple[str, float | int], ...] = ()

    def __post_init__(self) -> None:
        check_modes(self.modes)
        object.__setattr__(self, "ipopt", check_ipopt(self.ipopt))
        if self.nodes is None:
            # the long outer segment of the paper's basis needs twice the nodes (aliasing of its
            # high modes, weakly penalised by bending over 20 a, lets the solve run away)
            nodes = self.modes + 16 if self.outer == "tail" else 2 * self.modes + 20
            object.__setattr__(self, "nodes", nodes)
        if self.outer not in ("tail", "paper"):
            raise ValueError(f"outer must be 'tail' or 'paper', got {self.outer!r}")
        if self.hessian not in ("auto", "analytic", "casadi"):
            raise ValueError(f"hessian must be 'auto', 'analytic' or 'casadi', got "
                             f"{self.hessian!r}")
        if not self.outer_length > 0 or not self.projection > 0:
            raise ValueError("outer_length and projection must be > 0")
