"""The Lagrangian Hessian of the plain elastic NLP in closed form, as a CasADi callback.

Ipopt spends most of a warm-started solve evaluating the Hessian of the Lagrangian; CasADi's
automatic one needs one sweep of the gradient graph per colour (~ modes colours, each a few
dense node-by-mode products without BLAS). Every tangent angle here is affine in the decision
variables, psi_r = P_r w + c_r at the nodes of region r, so the Hessian has the closed form

    H = sum_r P_r^T G_r P_r  +  (area: region 1 - region 3 rank-two coupling)
        + lam_f (sum_r b_r Q_r + tail'' t t^T),

with G_r a nodes x nodes matrix of the local terms (diagonal, plus the area's cumulative-x
coupling C), Q_r the constant Hessians of the bending quadratic forms and b_r their
coefficients. Evaluated with BLAS products it costs ~0.1-0.2 ms at modes = 80 against ~2 ms.

Scope: elastic particle, ``outer="tail"``, no non-penetration rows (the rigid, paper-basis and
contact variants keep CasADi's Hessian). The outer lengths are fixed by equal bounds there, so
their rows and columns are left out (Ipopt treats fixed variables as parameters).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .fourier import SineRegion

TWO_PI = 2.0 * math.pi


def _constant(expr, w: ca.MX) -> np.ndarray:
    """Value of an expression that does not depend on ``w`` or any parameter (an MX)."""
    return np.array(ca.Function("const", [w], [expr])(np.zeros(w.numel())))


class ElasticHessian(ca.Callback):
    """Callback (w, p, lam_f, lam_g) -> upper triangle of the Lagrangian Hessian.

    Args:
        name: CasADi name of the callback.
        w: the NLP's decision vector (MX symbol).
        n_p: length of the parameter vector; ``play``: its layout (``f``, ``k``, ``sigma``).
        reg: the regions' discretisation (all regions use the same one).
        psi: tangent angles at the nodes, ``{"3", "1", "L", "R"}`` -> MX affine in ``w``.
        quad: the bending quadratic forms (psil - psi0)^2 + sum j2 a_j^2 per region, in ``w``.
        beta: far-end angles (beta_L, beta_R) in ``w``; ``length``: outer lengths (len_L,
            len_R) in ``w``.
        rows: the constraint rows ``{"x", "z", "area"}`` present (indices into g), ``n_g``.
    """

    def __init__(self, name: str, w: ca.MX, n_p: int, play: dict[str, slice], reg: SineRegion,
                 psi: dict[str, ca.MX], quad: dict[str, ca.MX], beta: tuple, length: tuple,
                 rows: dict[str, int], n_g: int) -> None:
        ca.Callback.__init__(self)
        self.n_w, self.n_p, self.n_g = int(w.numel()), n_p, n_g
        self.i_f, self.i_k, self.i_sigma = (play[key].start for key in ("f", "k", "sigma"))
        self.rows = rows
        self.weights = reg.weights
        v = ca.MX.sym("v", len(reg.tau))
        self.cumulate = np.array(ca.Function("C", [v], [ca.jacobian(reg.cumulate(v), v)])(
            np.zeros(len(reg.tau))))
        self.maps = {}
        for r, expr in psi.items():
            jac = _constant(ca.jacobian(expr, w), w)
            cols = np.flatnonzero(np.abs(jac).sum(axis=0) > 0)
            self.maps[r] = (cols, np.ascontiguousarray(jac[:, cols]),
                            _constant(ca.substitute(expr, w, ca.DM.zeros(self.n_w)), w).ravel())
        self.quad = {}
        for r, expr in quad.items():
            q = _constant(ca.hessian(expr, w)[0], w)
            cols = np.flatnonzero(np.abs(q).sum(axis=0) > 0)
            self.quad[r] = (cols, q[np.ix_(cols, cols)])
        self.beta = [_constant(ca.jacobian(b, w), w).ravel() for b in beta]
        self.length = [_constant(ca.jacobian(b, w), w).ravel() for b in length]
        self.pattern = self._pattern()
        triplet = self.pattern.get_triplet()
        self.flat = np.array(triplet[0]) + self.n_w * np.array(triplet[1])
        self.construct(name, {})

    def _pattern(self) -> ca.Sparsity:
        """Upper-triangular nonzeros of H at two random points (generic values)."""
        rng = np.random.default_rng(1)
        mask = np.zeros((self.n_w, self.n_w), dtype=bool)
        for _ in range(2):
            p = np.zeros(self.n_p)
            p[self.i_f], p[self.i_k], p[self.i_sigma] = rng.uniform(0.2, 0.8, 3)
            x = rng.uniform(-1.0, 1.0, self.n_w)
            for lv in self.length:
                x[lv != 0] = 3.0                              # positive outer lengths
            mask |= self.hessian(x, p, 1.0, rng.uniform(0.5, 1.5, self.n_g)) != 0.0
        rows, cols = np.nonzero(np.triu(mask))
        return ca.Sparsity.triplet(self.n_w, self.n_w, rows.tolist(), cols.tolist())

    # -- the CasADi Callback interface
    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i: int) -> str:
        return "triu_hess_gamma_x_x"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((self.n_w, self.n_p, 1, self.n_g)[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.pattern

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        h = self.hessian(np.frombuffer(arg[0], dtype=float), np.frombuffer(arg[1], dtype=float),
                         float(np.frombuffer(arg[2], dtype=float)[0]),
                         np.frombuffer(arg[3], dtype=float))
        np.frombuffer(res[0], dtype=float)[:] = h.ravel(order="F").take(self.flat)
        return 0

    # -- the formula
    def hessian(self, x: np.ndarray, p: np.ndarray, lam_f: float,
                lam_g: np.ndarray) -> np.ndarray:
        """Dense Hessian of lam_f E + lam_g . g with respect to w at (x, p)."""
        f, k, sigma = p[self.i_f], p[self.i_k], p[self.i_sigma]
        l3, l1 = TWO_PI * f, TWO_PI * (1.0 - f)
        len_l, len_r = (float(lv @ x) for lv in self.length)
        lam_x = lam_g[self.rows["x"]]
        lam_z = lam_g[self.rows["z"]] if "z" in self.rows else 0.0
        lam_a = lam_g[self.rows["area"]] if "area" in self.rows else 0.0
        wq, cum = self.weights, self.cumulate
        trig = {}
        for r, (cols, jac, const) in self.maps.items():
            psi = jac @ x[cols] + const
            trig[r] = (np.cos(psi), np.sin(psi))
        (c3, s3), (c1, s1) = trig["3"], trig["1"]
        (c_l, _), (c_r, _) = trig["L"], trig["R"]
        x_r = l3 * (wq @ c3)
        # second-derivative coefficients at the nodes (d2/dpsi2 of each term), per region
        d3 = (lam_f * sigma / 2.0 - lam_x) * l3 * wq * c3 - lam_z * l3 * wq * s3
        d1 = -lam_x * l1 * wq * c1 - lam_z * l1 * wq * s1
        g3, g1 = d3, d1
        h = np.zeros((self.n_w, self.n_w))
        if lam_a != 0.0:
            g3, g1 = np.diag(d3), np.diag(d1)
            x3 = l3 * (cum @ c3)
            x1 = l1 * (cum @ c1) + x_r
            s1_int = l1 * (wq @ s1)
            g3 += np.diag(lam_a * (-l3 * wq * s3 * x3 - l3 * l3 * c3 * (cum.T @ (wq * s3))
                                   - s1_int * l3 * wq * c3))
            g1 += np.diag(lam_a * (-l1 * wq * s1 * x1 - l1 * l1 * c1 * (cum.T @ (wq * s1))))
            for g, c, s, length in ((g3, c3, s3, l3), (g1, c1, s1, l1)):
                m = lam_a * length * length * (wq * c)[:, None] * cum * (-s)[None, :]
                g += m + m.T
            # x_r (region 3) enters region 1's positions: rank-two coupling
            cols3, jac3, _ = self.maps["3"]
            cols1, jac1, _ = self.maps["1"]
            u = l1 * (jac1.T @ (wq * c1))
            v = l3 * (jac3.T @ (-wq * s3))
            h[np.ix_(cols1, cols3)] += lam_a * np.outer(u, v)
            h[np.ix_(cols3, cols1)] += lam_a * np.outer(v, u)
        d_l = lam_f * sigma / 2.0 * len_l * wq * c_l
        d_r = lam_f * sigma / 2.0 * len_r * wq * c_r
        for r, g in (("3", g3), ("1", g1), ("L", d_l), ("R", d_r)):
            cols, jac, _ = self.maps[r]
            gj = g[:, None] * jac if g.ndim == 1 else g @ jac
            h[np.ix_(cols, cols)] += jac.T @ gj
        coef = {"3": (k + 1.0) / 2.0 / l3, "1": k / 2.0 / l1, "L": 0.5 / len_l, "R": 0.5 / len_r}
        for r, (cols, q) in self.quad.items():
            h[np.ix_(cols, cols)] += lam_f * coef[r] * q
        for t in self.beta:
            beta = float(t @ x)
            h += lam_f * math.sqrt(2.0 * sigma) / 2.0 * math.cos(beta / 2.0) * np.outer(t, t)
        return h
