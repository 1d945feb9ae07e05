"""Membrane wrapping of elastic and rigid 2D nanoparticles (Yi & Gao, PRE 89, 062712 (2014)).

Public API: :class:`Particle`, :func:`solve_state` (one wrapping state as a CasADi/Ipopt NLP),
:class:`State`, :class:`Numerics`, :func:`free_shape`, :func:`energy_profile` (a profile with its
branches, :class:`Profile`) and :mod:`phases` (boundaries and phase maps from profile tables).
"""

import os

# The linear algebra here is small and dense; threaded BLAS only contends with the solver and
# with parallel sweeps (measured: a 160 x 160 Cholesky took 80 ms with 2 OpenBLAS threads on a
# busy 2-core machine, 0.08 ms with one). Set before numpy loads; the user's setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import importlib  # noqa: E402

# Loaded on first use (PEP 562): `import nlp.figures` and `nlp plot` must not load CasADi.
_LAZY = {"phases": ".phases", "Profile": ".continuation", "energy_profile": ".continuation",
         "FreeShape": ".free_shape", "free_shape": ".free_shape", "Particle": ".particle",
         "Numerics": ".numerics", "State": ".state", "solve_state": ".state"}

__all__ = ["FreeShape", "Numerics", "Particle", "Profile", "State", "energy_profile",
           "free_shape", "phases", "solve_state"]


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'nlp' has no attribute {name!r}")
    module = importlib.import_module(_LAZY[name], __name__)
    value = module if name == "phases" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
