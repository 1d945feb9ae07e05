"""The Fourier/quadrature building blocks against exact integrals."""

import casadi as ca
import numpy as np
import pytest

from nlp.fourier import SineRegion, gauss_legendre, integration_matrix


def test_gauss_weights_integrate_polynomials_exactly():
    tau, w = gauss_legendre(10)
    for p in range(20):
        assert w @ tau**p == pytest.approx(1.0 / (p + 1), rel=1e-13)


def test_integration_matrix_gives_antiderivative_of_polynomials():
    n = 30
    tau, _ = gauss_legendre(n)
    c = integration_matrix(n)
    for p in (0, 1, 5, 17, 29):
        assert np.max(np.abs(c @ tau**p - tau ** (p + 1) / (p + 1))) < 1e-13


def test_integration_matrix_on_smooth_function():
    tau, _ = gauss_legendre(40)
    c = integration_matrix(40)
    assert np.max(np.abs(c @ np.cos(5 * tau) - np.sin(5 * tau) / 5)) < 1e-13


def test_bending_closed_form_matches_quadrature_of_psi_dot_squared():
    reg = SineRegion(12, 200)
    rng = np.random.default_rng(1)
    amps = rng.normal(size=12) / np.arange(1, 13) ** 2
    psi0, psil, length = 0.3, -1.1, 2.7
    exact = float(reg.bending(psi0, psil, ca.DM(amps), length))
    # independent: differentiate the series analytically and integrate with many nodes
    tau, w = gauss_legendre(400)
    j = np.arange(1, 13)
    dpsi = ((psil - psi0) + np.cos(np.pi * np.outer(tau, j)) @ (np.pi * j * amps)) / length
    assert exact == pytest.approx(length * (w @ dpsi**2), rel=1e-12)
