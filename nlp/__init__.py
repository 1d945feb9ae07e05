"""Membrane wrapping of elastic and rigid 2D nanoparticles (Yi & Gao, PRE 89, 062712 (2014)).

Public API: :class:`Particle`, :func:`solve_state` (one wrapping state as a CasADi/Ipopt NLP),
:class:`State`, :class:`Numerics`, :func:`free_shape`.
"""

from .free_shape import FreeShape, free_shape
from .particle import Particle
from .state import Numerics, State, solve_state

__all__ = ["FreeShape", "Numerics", "Particle", "State", "free_shape", "solve_state"]
