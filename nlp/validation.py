"""Checks of user input, run before anything touches CasADi.

Each check returns the value as a plain Python number and raises ``ValueError`` naming the
parameter, the value and the allowed range.
"""

from __future__ import annotations

import math
import numbers


def _number(name: str, value: object, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number ({allowed}), got {value!r}")
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{name} must be a number ({allowed}), got nan")
    return value


def check_reduced_area(v: object) -> float:
    """v = A/(pi a^2) in (0, 1]."""
    allowed = "reduced area v in (0, 1]"
    x = _number("reduced_area", v, allowed)
    if not 0.0 < x <= 1.0:
        raise ValueError(f"reduced_area must be in (0, 1], got {v!r}")
    return x


def check_stiffness_ratio(k: object) -> float:
    """k = kappa1/kappa2 > 0; math.inf is the rigid limit."""
    x = _number("stiffness_ratio", k, "k = kappa1/kappa2 > 0, or inf for rigid")
    if not x > 0.0:
        raise ValueError(f"stiffness_ratio must be > 0 (or inf for rigid), got {k!r}")
    return x


def check_tension(sigma: object) -> float:
    """sigma-bar = 2 sigma a^2 / kappa2 > 0 (finite)."""
    x = _number("sigma", sigma, "tension sigma-bar > 0")
    if not (x > 0.0 and math.isfinite(x)):
        raise ValueError(f"sigma (tension sigma-bar) must be finite and > 0, got {sigma!r}")
    return x


def check_wrapping_degree(f: object) -> float:
    """f = l3 / L in (0, 1)."""
    x = _number("f", f, "wrapping degree f in (0, 1)")
    if not 0.0 < x < 1.0:
        raise ValueError(f"f (wrapping degree) must be in (0, 1), got {f!r}")
    return x


def check_modes(modes: object) -> int:
    """Number of Fourier modes per region, an integer >= 2."""
    if isinstance(modes, bool) or not isinstance(modes, numbers.Integral):
        raise ValueError(f"modes must be an integer >= 2, got {modes!r}")
    if modes < 2:
        raise ValueError(f"modes must be an integer >= 2, got {modes!r}")
    return int(modes)
