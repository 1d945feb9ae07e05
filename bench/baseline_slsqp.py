"""Baseline: the same discretised NLP minimised with scipy's SLSQP instead of Ipopt.

The symmetric half-size NLP of the elastic particle (area constraint), v = 0.8, k = 1,
sigma-bar = 1, f = 0.3, modes = 20, 40, 80. The objective and the equality constraints are the
Problem's own CasADi Functions; SLSQP gets CasADi gradients/Jacobians built on fresh symbols
("careful" user) or finite differences (``jac`` not given: "naive", modes = 20 only), the
variables as they are (no scaling), the same bounds, and the same starting points as Ipopt:

* cold: the free shape with the exact free-membrane tails (what a cold ``solve_state`` uses);
* warm: the converged state at f = 0.29.

Ipopt (the bare ``prob.solver`` call from the same point, without constraint multipliers, so both
get the same information) is timed in the same run; SLSQP's ``ftol`` is swept until its energy
matches Ipopt's to 1e-8. Writes the section "SLSQP baseline" of bench/README.md.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/baseline_slsqp.py [--repeats N] [--no-readme]``
(needs scipy).
"""

from __future__ import annotations

# isort: off
import _common as C  # first: pins BLAS/OpenMP threads to 1 before numpy/casadi load
# isort: on

import argparse
import time

import casadi as ca
import numpy as np
from scipy.optimize import Bounds, minimize

import nlp
from nlp import state as nstate

FTOLS = (1e-6, 1e-8, 1e-10, 1e-12)
#: "Equal accuracy": |E_slsqp - E_ipopt| and the constraint residual below this.
MATCH = 1e-8
#: Give up on an SLSQP solve after this long (s): careful / naive.
BUDGET = {"careful": 120.0, "naive": 60.0}
MAXITER = 10000
#: Above this many modes also try the cold guess of the PAD_FROM-mode NLP, zero-padded.
PAD_FROM = 40


class _Timeout(Exception):
    pass


def slsqp(prob, args: dict, variant: str, ftol: float) -> dict:
    """One SLSQP solve; returns time, counters, energy and residual (or a timeout)."""
    p = args["p"]
    deadline = time.perf_counter() + BUDGET[variant]
    count = {"f": 0, "g": 0, "jac": 0, "t_cb": 0.0}

    def check() -> None:
        if time.perf_counter() > deadline:
            raise _Timeout

    if variant == "careful":
        w, pp = ca.MX.sym("w", prob.n_w), ca.MX.sym("p", prob.n_p)
        e, g = prob.objective(w, pp), prob.constraints(w, pp)
        fgrad = ca.Function("f_grad", [w, pp], [e, ca.gradient(e, w)])
        jac = ca.Function("jac_g", [w, pp], [ca.jacobian(g, w)])

        def fun(x):
            check()
            t0 = time.perf_counter()
            val, grad = fgrad(x, p)
            count["f"] += 1
            out = float(val), grad.full().ravel()
            count["t_cb"] += time.perf_counter() - t0
            return out

        def cjac(x):
            t0 = time.perf_counter()
            count["jac"] += 1
            out = jac(x, p).full()
            count["t_cb"] += time.perf_counter() - t0
            return out
    else:
        def fun(x):
            check()
            t0 = time.perf_counter()
            count["f"] += 1
            out = float(prob.objective(x, p))
            count["t_cb"] += time.perf_counter() - t0
            return out

        cjac = None

    def cfun(x):
        t0 = time.perf_counter()
        count["g"] += 1
        out = prob.constraints(x, p).full().ravel()
        count["t_cb"] += time.perf_counter() - t0
        return out

    cons = {"type": "eq", "fun": cfun}
    if cjac is not None:
        cons["jac"] = cjac
    t0 = time.perf_counter()
    try:
        res = minimize(fun, args["x0"], jac=variant == "careful", method="SLSQP",
                       bounds=Bounds(args["lbx"], args["ubx"]), constraints=[cons],
                       options={"ftol": ftol, "maxiter": MAXITER})
    except _Timeout:
        return {"timeout": True, "t": time.perf_counter() - t0, **count}
    t = time.perf_counter() - t0
    resid = float(np.abs(prob.constraints(res.x, p).full()).max())
    return {"timeout": False, "t": t, "nit": res.nit, "E": float(res.fun), "resid": resid,
            "x": res.x, "status": res.message, "success": bool(res.success), **count}


def padded_cold_x0(prob, coarse: int = PAD_FROM) -> np.ndarray:
    """The cold guess of the ``coarse``-mode NLP with zero higher amplitudes: a well-behaved
    starting point where the fine NLP's own cold guess is not (see README)."""
    small = C.build(coarse, prob.symmetric)
    xs = nstate._cold_guess(small, C.shape(), C.SIGMA, C.F, C.S_C)
    x = np.zeros(max(sl.stop for sl in prob.layout.values()))
    for name, sl in prob.layout.items():
        src = small.layout[name]
        x[sl.start:sl.start + (src.stop - src.start)] = xs[src]
    return prob.reduce @ x


def run_case(modes: int, start: str, variant: str, repeats: int) -> list[dict]:
    prob = C.build(modes, True)
    num = nlp.Numerics(modes=modes)
    if start == "cold":
        x0 = C.cold_x0(prob)
    elif start == "cold-padded":
        x0 = padded_cold_x0(prob)
    else:
        prev = nlp.solve_state(C.PARTICLE, C.SIGMA, C.F_PREV, symmetric=True, numerics=num)
        x0 = prob.reduce @ prev.x_full
    args = C.ipopt_args(prob, x0)
    t_ip, sol = C.timed(lambda: prob.solver(**args), repeats)
    stats = prob.solver.stats()
    e_ip, w_ip = float(sol["f"]), np.array(sol["x"]).ravel()
    e_x0 = float(prob.objective(x0, args["p"]))
    resid_ip = float(np.abs(prob.constraints(w_ip, args["p"]).full()).max())
    rows = []
    for ftol in FTOLS:
        runs = [slsqp(prob, args, variant, ftol)]
        # repeat while cheap (the first run tells how long one takes)
        while not runs[0]["timeout"] and len(runs) < repeats and sum(r["t"] for r in runs) < 20:
            runs.append(slsqp(prob, args, variant, ftol))
        last = runs[-1]
        row = {"variant": variant, "modes": modes, "n_w": prob.n_w, "start": start,
               "ftol": ftol, "t_ipopt": C.med(t_ip), "it_ipopt": int(stats["iter_count"]),
               "E_ipopt": e_ip, "resid_ipopt": resid_ip, "E_x0": e_x0, "n_runs": len(runs),
               "t": C.med([r["t"] for r in runs]), **{k: last[k] for k in
                                                        ("timeout", "f", "g", "jac", "t_cb")}}
        if not last["timeout"]:
            row.update(nit=last["nit"], dE=abs(last["E"] - e_ip), resid=last["resid"],
                       dx=float(np.abs(last["x"] - w_ip).max()), status=last["status"],
                       success=last["success"])
        rows.append(row)
        print(_line(row), flush=True)
        if last["timeout"]:
            break                                   # tighter tolerances take longer still
    return rows


def _line(r: dict) -> str:
    head = (f"{r['variant']:7s} modes {r['modes']:3d} {r['start']} ftol {r['ftol']:.0e}: "
            f"ipopt {C.ms(r['t_ipopt'])} ms ({r['it_ipopt']} it)")
    if r["timeout"]:
        return head + f", SLSQP > {r['t']:.0f} s (stopped)"
    return head + (f", SLSQP {C.ms(r['t'])} ms ({r['nit']} it, {r['f']} f), "
                   f"|dE| {r['dE']:.1e}, resid {r['resid']:.1e}, {r['status']}")


def _exit(r: dict) -> str:
    return "ok" if r.get("success") else str(r.get("status", ""))


def matched(r: dict) -> bool:
    return not r["timeout"] and r["dE"] <= MATCH and r["resid"] <= MATCH


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--modes", type=int, nargs="*", default=list(C.MODES))
    ap.add_argument("--no-readme", action="store_true")
    args = ap.parse_args()
    info = C.machine()
    rows = []
    for modes in args.modes:
        starts = ("cold", "cold-padded", "warm") if modes > PAD_FROM else ("cold", "warm")
        for start in starts:
            rows += run_case(modes, start, "careful", args.repeats)
    if 20 in args.modes:
        for start in ("cold", "warm"):
            rows += run_case(20, start, "naive", args.repeats)

    def fmt_t(r: dict) -> str:
        return f"> {r['t']:.0f} s (stopped)" if r["timeout"] else C.ms(r["t"])

    sweep_rows = []
    for r in rows:
        if r["timeout"]:
            sweep_rows.append([r["variant"], r["modes"], r["start"], f"{r['ftol']:.0e}",
                               fmt_t(r), "", r["f"], "", "", "", "", "time limit"])
            continue
        sweep_rows.append([r["variant"], r["modes"], r["start"], f"{r['ftol']:.0e}", fmt_t(r),
                           r["nit"], r["f"], f"{r['dE']:.1e}", f"{r['resid']:.1e}",
                           f"{100 * r['t_cb'] / r['t']:.0f} %",
                           f"{r['t'] / r['t_ipopt']:.1f}", _exit(r)])
    sweep = C.md_table(["SLSQP", "modes", "start", "ftol", "SLSQP ms", "SLSQP it", "f evals",
                        "abs(E − E_ipopt)", "max abs g", "in callbacks", "t / t_ipopt", "exit"],
                       sweep_rows)
    summary_rows = []
    for variant in ("careful", "naive"):
        for modes in sorted({r["modes"] for r in rows if r["variant"] == variant}):
            for start in ("cold", "cold-padded", "warm"):
                group = [r for r in rows if (r["variant"], r["modes"], r["start"])
                         == (variant, modes, start)]
                if not group:
                    continue
                ref = group[0]
                head = [variant, modes, start, f"{ref['E_x0']:.4g}", C.ms(ref["t_ipopt"]),
                        ref["it_ipopt"]]
                hit = next((r for r in group if matched(r)), None)
                if hit is not None:
                    summary_rows.append(head + [f"{hit['ftol']:.0e}", C.ms(hit["t"]),
                                                hit["nit"], f"{hit['dE']:.1e}",
                                                f"{hit['t'] / hit['t_ipopt']:.1f}", ""])
                    continue
                done = [r for r in group if not r["timeout"]]
                best = min(done, key=lambda r: r["dE"]) if done else group[-1]
                why = ("stopped at the time limit" if best["timeout"] else
                       f"{best['status']} (ftol {best['ftol']:.0e})")
                summary_rows.append(head + ["not reached", fmt_t(best), best.get("nit", ""),
                                            f"{best['dE']:.1e}" if "dE" in best else "", "–",
                                            why])
    summary = C.md_table(["SLSQP", "modes", "start", "E(x0)", "Ipopt ms", "Ipopt it",
                          "ftol needed", "SLSQP ms", "SLSQP it", "abs(E − E_ipopt)",
                          "t_slsqp / t_ipopt", "note"], summary_rows)
    print()
    print(summary)
    print()
    print(sweep)
    resid_ip = max(r["resid_ipopt"] for r in rows)
    text = f"""
Measured by `bench/baseline_slsqp.py`. The symmetric half-size NLP (elastic, area constraint;
v = 0.8, k = 1, σ̄ = 1, f = 0.3, n_w = number of variables), minimised by
`scipy.optimize.minimize(method="SLSQP")` with the Problem's own `objective` and `constraints`
CasADi Functions, the same bounds (the outer lengths fixed by equal bounds) and the same
starting points as Ipopt: **cold** = the cold `solve_state` guess
(`prob.reduce @ _cold_guess(..., s_c = π/2)`), **warm** = the converged state at f = 0.29;
for modes > {PAD_FROM} also **cold-padded** = the cold guess of the {PAD_FROM}-mode NLP with
zero higher amplitudes (E(x0) = the objective E_el at the starting point; at the optimum it is
≈ 5.43).

- **careful**: objective value and gradient from one CasADi Function (`ca.gradient` on fresh
  MX symbols, `jac=True`), constraint Jacobian from `ca.jacobian`; the variables as they are
  (no scaling). **naive**: finite-difference gradient and Jacobian (no `jac`), modes = 20 only.
- **Ipopt**: the bare `prob.solver(...)` call from the same point, without multipliers (SLSQP
  gets none either), timed in the same run (median of {args.repeats}); SLSQP: median of up to
  {args.repeats} runs (fewer when one takes long). Ipopt's constraint residual is
  ≤ {resid_ip:.0e}.
- "Equal accuracy": the loosest `ftol` of {', '.join(f'{x:.0e}' for x in FTOLS)} at which
  |E_slsqp − E_ipopt| ≤ {MATCH:.0e} and max |g| ≤ {MATCH:.0e} (the threshold at which
  `solve_state` calls a state converged). maxiter = {MAXITER}; a solve is stopped after
  {BUDGET['careful']:.0f} s (careful) / {BUDGET['naive']:.0f} s (naive).
- "in callbacks": the share of SLSQP's time spent evaluating the CasADi Functions (the rest is
  SLSQP itself and scipy's wrapping).

{C.machine_md(info)}

At equal accuracy:

{summary}

All runs:

{sweep}
"""
    if not args.no_readme:
        C.update_readme("slsqp", text)


if __name__ == "__main__":
    main()
