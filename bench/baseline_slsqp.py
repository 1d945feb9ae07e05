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
matches Ipopt's to 1e-8.

Per profile (``--profile-modes``, default 20 30 40 80): the flat-side symmetric branch along the
f values of ``energy_profile(..., f_start=0.01, f_step=0.01, branches="symmetric")`` (its grid
rows and its full-wrapping f), the plain symmetric NLP solved by a warm-started loop of bare
Ipopt calls and by a warm-started loop of careful SLSQP solves (one ftol for the whole profile,
chosen by the same equal-accuracy rule), against the wall time of that ``energy_profile`` call;
plus the counts of a ``branches="auto"`` profile and an *estimate* (not a run) of what SLSQP
would take for it. Writes every number to bench/baseline_slsqp.json (``--data``) and prints
the tables of bench/README.md's "SLSQP baseline" (whose prose is written by hand).

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/baseline_slsqp.py [--repeats N]
[--profile-modes 20 30 40 80] [--profile-repeats N] [--data PATH]`` (needs scipy); about
5 minutes, most of it the SLSQP profiles at modes = 80.
"""

from __future__ import annotations

# isort: off
import _common as C  # first: pins BLAS/OpenMP threads to 1 before numpy/casadi load
# isort: on

import argparse
import math
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import Bounds, minimize

import nlp
from nlp import continuation as ncont
from nlp import state as nstate

FTOLS = (1e-6, 1e-8, 1e-10, 1e-12)
#: "Equal accuracy": |E_slsqp - E_ipopt| and the constraint residual below this.
MATCH = 1e-8
#: Give up on an SLSQP solve after this long (s): careful / naive.
BUDGET = {"careful": 120.0, "naive": 60.0}
MAXITER = 10000
#: Above this many modes also try the cold guess of the PAD_FROM-mode NLP, zero-padded.
PAD_FROM = 40
#: Where a run's numbers are written.
DATA = Path(__file__).with_name("baseline_slsqp.json")


class _Timeout(Exception):
    pass


_CAREFUL: dict[int, tuple] = {}


def careful_functions(prob) -> tuple[ca.Function, ca.Function]:
    """(w, p) -> (E, dE/dw) and (w, p) -> dg/dw, built once per Problem on fresh MX symbols
    from the Problem's ``objective`` and ``constraints`` (what a careful user writes)."""
    if id(prob) not in _CAREFUL:
        w, pp = ca.MX.sym("w", prob.n_w), ca.MX.sym("p", prob.n_p)
        e, g = prob.objective(w, pp), prob.constraints(w, pp)
        _CAREFUL[id(prob)] = (prob, ca.Function("f_grad", [w, pp], [e, ca.gradient(e, w)]),
                              ca.Function("jac_g", [w, pp], [ca.jacobian(g, w)]))
    return _CAREFUL[id(prob)][1:]


def slsqp(prob, args: dict, variant: str, ftol: float, deadline: float | None = None) -> dict:
    """One SLSQP solve; returns time, counters, energy and residual (or a timeout). The
    derivative Functions of "careful" are built outside the timed call (and reused)."""
    p = args["p"]
    if deadline is None:
        deadline = time.perf_counter() + BUDGET[variant]
    count = {"f": 0, "g": 0, "jac": 0, "t_cb": 0.0}

    def check() -> None:
        if time.perf_counter() > deadline:
            raise _Timeout

    if variant == "careful":
        fgrad, jac = careful_functions(prob)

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
    xs = nstate.cold_guess(small, C.shape(), C.SIGMA, C.F, C.S_C)
    x = np.zeros(prob.layout.size)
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


# ----------------------------------------------------------------------------- whole profiles
#: Profiles: v = 0.8, k = 1, sigma-bar = 1, flat-side symmetric branch on this f grid.
PROFILE_MODES = (20, 30, 40, 80)
F_START, F_STEP = 0.01, 0.01
#: Stop one SLSQP profile (one ftol) after this long (s); later ftols are then skipped.
PROFILE_BUDGET = 180.0
#: Repeat the matched SLSQP profile while the repeats so far took less than this (s).
PROFILE_REPEAT_BUDGET = 60.0


def _profile_run(modes: int, branches: str) -> dict:
    """One ``energy_profile`` run: its wall time and its Ipopt solves by NLP and stability
    tests, all read from ``Profile.stats`` (nothing in nlp/ wrapped)."""
    num = nlp.Numerics(modes=modes)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        prof = ncont.energy_profile(C.PARTICLE, C.SIGMA, f_start=F_START, f_step=F_STEP,
                                    numerics=num, branches=branches)
        wall = time.perf_counter() - t0
    st = prof.stats
    solves = {"sym": sum(s.variant.symmetric for s in st.solves),
              "full": sum(not s.variant.symmetric for s in st.solves),
              "contact": st.count(contact=True), "stab": st.stability_tests,
              "t_stab": st.stability_s}
    return {"wall": wall, "prof": prof, "calls": st.states, "solves": solves,
            "warnings": [str(w.message) for w in caught]}


def _row_states(prof) -> list:
    """The solved state of each row of a profile's table (``Profile.states``; None for an
    unwrapped f = 0 row)."""
    t = prof.table
    return [prof.states[(b, int(p))].get(float(f))
            for b, p, f in zip(t["branch"], t["piece"], t["f"], strict=True)]


def _binding_rows(modes: int, states: list) -> np.ndarray:
    """Per row of the symmetric profile: does a non-penetration row bind at its state (gap
    below 1e-7, ``nlp.state.binding_pairs``)? Then the plain NLP is a different problem."""
    variant = nstate.Variant.of(C.PARTICLE, symmetric=True, contact=True)
    prob_c = nstate.problem(variant, nlp.Numerics(modes=modes))
    out = []
    for st in states:
        if st is None:
            out.append(False)
            continue
        pairs = nstate.binding_pairs(prob_c, st, st.assignment) if st.assignment else {}
        out.append(any(len(v) for v in pairs.values()))
    return np.array(out)


def ipopt_chain(prob, fs, ps, bounds, x0) -> dict:
    """The bare ``prob.solver`` along fs, each call started from the previous solution (x only,
    no multipliers, as SLSQP); per-state wall times of the solver calls."""
    x, ts, es, its, ok, xs = x0, [], [], 0, True, []
    zeros = np.zeros(prob.n_g)
    for p, (lb, ub) in zip(ps, bounds, strict=True):
        t0 = time.perf_counter()
        sol = prob.solver(x0=x, p=p, lbx=lb, ubx=ub, lbg=zeros, ubg=zeros)
        ts.append(time.perf_counter() - t0)
        stats = prob.solver.stats()
        its += int(stats["iter_count"])
        ok &= bool(stats["success"])
        x = np.array(sol["x"]).ravel()
        xs.append(x)
        es.append(float(sol["f"]))
    resid = max(float(np.abs(prob.constraints(w, p).full()).max())
                for w, p in zip(xs, ps, strict=True))
    return {"t": np.array(ts), "E": np.array(es), "it": its, "ok": ok, "resid": resid}


def slsqp_chain(prob, fs, ps, bounds, x0, ftol: float) -> dict:
    """SLSQP ("careful") along fs, each state started from the previous SLSQP solution."""
    deadline = time.perf_counter() + PROFILE_BUDGET
    x, ts, es, rs, its, fails = x0, [], [], [], 0, 0
    for p, (lb, ub) in zip(ps, bounds, strict=True):
        r = slsqp(prob, dict(x0=x, p=p, lbx=lb, ubx=ub), "careful", ftol, deadline)
        if r["timeout"]:
            return {"timeout": True, "ftol": ftol, "done": len(ts),
                    "t_total": sum(ts) + r["t"]}
        ts.append(r["t"])
        es.append(r["E"])
        rs.append(r["resid"])
        its += r["nit"]
        fails += int(not r["success"])
        x = r["x"]
    return {"timeout": False, "ftol": ftol, "t": np.array(ts), "t_total": float(sum(ts)),
            "E": np.array(es), "resid": np.array(rs), "it": its, "fails": fails}


def full_state_cost(modes: int, repeats: int) -> dict:
    """SLSQP ("careful") on the full (asymmetric) NLP at f = 0.3, warm from the full state at
    f = 0.29, at the loosest ftol matching Ipopt (the per-state cost behind the estimate for
    the asymmetric search)."""
    prob = C.build(modes, False)
    prev = nlp.solve_state(C.PARTICLE, C.SIGMA, C.F_PREV, symmetric=False,
                           numerics=nlp.Numerics(modes=modes))
    args = C.ipopt_args(prob, prob.reduce @ prev.x_full)
    t_ip, sol = C.timed(lambda: prob.solver(**args), repeats)
    e_ip = float(sol["f"])
    careful_functions(prob)
    best = None
    for ftol in FTOLS:
        runs = [slsqp(prob, args, "careful", ftol)]
        if runs[0]["timeout"]:
            break
        while len(runs) < repeats and sum(r["t"] for r in runs) < 20:
            runs.append(slsqp(prob, args, "careful", ftol))
        r = runs[-1]
        row = {"ftol": ftol, "t": C.med([x["t"] for x in runs]), "nit": r["nit"],
               "dE": abs(r["E"] - e_ip), "resid": r["resid"], "t_ipopt": C.med(t_ip),
               "n_w": prob.n_w}
        if best is None or row["dE"] < best["dE"]:
            best = row
        if row["dE"] <= MATCH and row["resid"] <= MATCH:
            return {**row, "matched": True}
    return {**(best or {"t": float("nan")}), "matched": False}


def run_profile(modes: int, repeats: int) -> dict:
    """The symmetric profile: energy_profile (timed), then Ipopt and SLSQP along its f values."""
    nstate.problem.cache_clear()
    first = _profile_run(modes, "symmetric")    # from empty caches: incl. builds
    table = first["prof"].table
    walls = [_profile_run(modes, "symmetric")["wall"] for _ in range(repeats)]
    binding = _binding_rows(modes, _row_states(first["prof"]))
    fs = table["f"].to_numpy()
    e0 = C.PARTICLE.stiffness_ratio * C.shape().bending
    e_prof = table["dE_el"].to_numpy() + e0
    prob = C.build(modes, True)
    ps = [nstate.parameters(prob, C.PARTICLE, sigma=C.SIGMA, f=float(f), contact_center=C.S_C)
          for f in fs]
    bounds = [nstate.bounds(prob)] * len(fs)
    x0 = C.cold_x0(prob, f=float(fs[0]))
    ip_runs = [ipopt_chain(prob, fs, ps, bounds, x0) for _ in range(repeats)]
    ip = sorted(ip_runs, key=lambda r: r["t"].sum())[(len(ip_runs) - 1) // 2]
    t_build = time.perf_counter()
    careful_functions(prob)
    t_build = time.perf_counter() - t_build
    sweep, hit = [], None
    for ftol in FTOLS:
        ch = slsqp_chain(prob, fs, ps, bounds, x0, ftol)
        if not ch["timeout"]:
            ch["dE"] = float(np.abs(ch["E"] - ip["E"]).max())
            ch["g"] = float(ch["resid"].max())
            ch["matched"] = ch["dE"] <= MATCH and ch["g"] <= MATCH and not ch["fails"]
        sweep.append(ch)
        print(f"  SLSQP profile modes {modes} ftol {ftol:.0e}: " + (
            f"stopped after {ch['done']} states, {ch['t_total']:.0f} s" if ch["timeout"] else
            f"{ch['t_total']:.2f} s, {ch['it']} it, max |dE| {ch['dE']:.1e}, "
            f"max |g| {ch['g']:.1e}, {ch['fails']} not successful"), flush=True)
        if ch["timeout"]:
            break
        if hit is None and ch["matched"]:
            hit = ch
    chosen = hit or min((c for c in sweep if not c["timeout"]), key=lambda c: c["dE"],
                        default=None)
    runs = [chosen] if chosen else []
    while chosen and len(runs) < repeats and sum(r["t_total"] for r in runs) \
            < PROFILE_REPEAT_BUDGET:
        runs.append(slsqp_chain(prob, fs, ps, bounds, x0, chosen["ftol"]))
    runs = [r for r in runs if not r["timeout"]]
    med_run = sorted(runs, key=lambda r: r["t_total"])[(len(runs) - 1) // 2] if runs else None
    free = ~binding
    out = {"modes": modes, "n_w": prob.n_w, "states": len(fs), "f_full": float(fs[-1]),
           "n_binding": int(binding.sum()), "f_binding_max": float(fs[binding].max())
           if binding.any() else float("nan"),
           "t_prof_first": first["wall"], "t_prof": C.med(walls), "prof_walls": walls,
           "prof_solves": first["solves"]["sym"], "prof_contact": first["solves"]["contact"],
           "warnings": first["warnings"], "t_ip": float(ip["t"].sum()), "it_ip": ip["it"],
           "ip_ok": ip["ok"], "ip_resid": ip["resid"],
           "ip_walls": [float(r["t"].sum()) for r in ip_runs],
           "dE_ip_prof": float(np.abs(ip["E"] - e_prof)[free].max()),
           "dE_ip_prof_binding": float(np.abs(ip["E"] - e_prof)[binding].max())
           if binding.any() else float("nan"),
           "t_build_slsqp": t_build, "sweep": sweep, "matched": hit is not None}
    if med_run is not None:
        out.update(
            ftol=med_run["ftol"], t_s=med_run["t_total"], it_s=med_run["it"],
            s_walls=[r["t_total"] for r in runs], fails=med_run["fails"],
            dE=float(np.abs(med_run["E"] - ip["E"]).max()), g=float(med_run["resid"].max()),
            dE_prof=float(np.abs(med_run["E"] - e_prof)[free].max()),
            t_s_free=float(med_run["t"][free].sum()), t_ip_free=float(ip["t"][free].sum()),
            t_s_state=float(med_run["t"].mean()))
    return out


def run_auto(modes: int) -> dict:
    """What ``branches="auto"`` adds: Ipopt solves by NLP and the stability tests (one counted
    run after an uncounted one that builds the full NLPs), for the SLSQP estimate."""
    _profile_run(modes, "auto")
    r = _profile_run(modes, "auto")
    return {"wall": r["wall"], **r["solves"], "rows": len(r["prof"].table), "calls": r["calls"]}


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


def _profile_line(r: dict) -> str:
    if "t_s" not in r:
        return f"modes {r['modes']}: SLSQP did not finish a profile"
    return (f"modes {r['modes']}: {r['states']} states; SLSQP {r['t_s']:.2f} s (ftol "
            f"{r['ftol']:.0e}, max |dE| {r['dE']:.1e}), Ipopt loop {r['t_ip']:.3f} s, "
            f"energy_profile {r['t_prof']:.2f} s; SLSQP / Ipopt {r['t_s'] / r['t_ip']:.1f}, "
            f"SLSQP / energy_profile {r['t_s'] / r['t_prof']:.1f}")


def _estimate(r: dict) -> tuple[float, float] | None:
    """Estimated SLSQP time of the branches="auto" profile (s) and its ratio to the measured
    auto wall: every Ipopt solve of the auto run replaced by one SLSQP solve of the same NLP
    size (per-state costs measured here), plus the stability tests as measured."""
    a, full = r["auto"], r["full_state"]
    if "t_s_state" not in r or not math.isfinite(full.get("t", math.nan)):
        return None
    est = a["sym"] * r["t_s_state"] + a["full"] * full["t"] + a["t_stab"]
    return est, est / a["wall"]


def equal_accuracy(rows: list[dict]) -> list[dict]:
    """Per (variant, modes, start): the first (loosest) ftol whose run matches Ipopt, else the
    closest run that finished (``hit`` False) with why none matched."""
    out = []
    for key in dict.fromkeys((r["variant"], r["modes"], r["start"]) for r in rows):
        group = [r for r in rows if (r["variant"], r["modes"], r["start"]) == key]
        hit = next((r for r in group if matched(r)), None)
        done = [r for r in group if not r["timeout"]]
        best = hit or (min(done, key=lambda r: r["dE"]) if done else group[-1])
        note = "" if hit else ("stopped at the time limit" if best["timeout"] else
                               f"{best['status']} (ftol {best['ftol']:.0e})")
        out.append({**best, "hit": hit is not None, "note": note})
    return out


def _t(r: dict) -> str:
    return f"> {r['t']:.0f} s (stopped)" if r["timeout"] else C.ms(r["t"])


def _e(key: str, fmt: str = ".1e") -> C.Cell:
    """A cell showing ``r[key]`` in ``fmt``, empty where the run has no such value."""
    return lambda r: format(r[key], fmt) if key in r else ""


#: The printed tables (bench/README.md shows them); every number is also in the data file.
STATE_COLUMNS: list[tuple[str, C.Cell]] = [
    ("SLSQP", lambda r: r["variant"]), ("modes", lambda r: r["modes"]),
    ("start", lambda r: r["start"]), ("E(x0)", _e("E_x0", ".4g")),
    ("Ipopt ms", lambda r: C.ms(r["t_ipopt"])), ("Ipopt it", lambda r: r["it_ipopt"]),
    ("ftol", lambda r: f"{r['ftol']:.0e}" if r.get("hit", True) else "not reached"),
    ("SLSQP ms", _t), ("SLSQP it", lambda r: r.get("nit", "")),
    ("abs(E − E_ipopt)", _e("dE")), ("max abs g", _e("resid")),
    ("t / t_ipopt", lambda r: "–" if r["timeout"] else f"{r['t'] / r['t_ipopt']:.1f}"),
    ("exit", lambda r: r.get("note", _exit(r)) if not r["timeout"] else "time limit"),
]
PROFILE_COLUMNS: list[tuple[str, C.Cell]] = [
    ("modes", lambda r: r["modes"]), ("n_w", lambda r: r["n_w"]),
    ("states", lambda r: r["states"]),
    ("ftol needed", lambda r: f"{r['ftol']:.0e}" + ("" if r["matched"] else " (not matched)")),
    ("SLSQP s", _e("t_s", ".2f")), ("SLSQP it", lambda r: r["it_s"]),
    ("Ipopt loop s", _e("t_ip", ".3f")), ("Ipopt it", lambda r: r["it_ip"]),
    ("energy_profile s", _e("t_prof", ".2f")),
    ("energy_profile s (incl. builds)", _e("t_prof_first", ".2f")),
    ("SLSQP / Ipopt loop", lambda r: f"{r['t_s'] / r['t_ip']:.1f}"),
    ("SLSQP / energy_profile", lambda r: f"{r['t_s'] / r['t_prof']:.1f}"),
    ("max abs(E − E_ipopt)", _e("dE")), ("states with a binding contact row",
                                         lambda r: r["n_binding"]),
]
ESTIMATE_COLUMNS: list[tuple[str, C.Cell]] = [
    ("modes", lambda r: r["modes"]), ("auto profile s (measured)", lambda r: f"{r['wall']:.2f}"),
    ("Ipopt solves sym / full", lambda r: f"{r['sym']} / {r['full']}"),
    ("stability tests", lambda r: f"{r['stab']} ({r['t_stab']:.2f} s)"),
    ("SLSQP auto profile s (estimate)", lambda r: f"~{r['estimate']:.1f}" if r["estimate"]
     else ""),
    ("ratio (estimate)", lambda r: f"~{r['estimate'] / r['wall']:.1f}" if r["estimate"]
     else ""),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--modes", type=int, nargs="*", default=list(C.MODES))
    ap.add_argument("--profile-modes", type=int, nargs="*", default=list(PROFILE_MODES),
                    help="modes of the per-profile comparison (none: skip it)")
    ap.add_argument("--profile-repeats", type=int, default=3)
    ap.add_argument("--data", type=Path, default=DATA, help=f"data file (default {DATA.name})")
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
    profiles = []
    for modes in args.profile_modes:
        print(f"profile, modes {modes}:", flush=True)
        r = run_profile(modes, args.profile_repeats)
        r["full_state"] = full_state_cost(modes, args.repeats)
        r["auto"] = run_auto(modes)
        est = _estimate(r)
        r["auto"]["estimate"] = est[0] if est else None
        profiles.append(r)
        print(_profile_line(r), flush=True)
    settings = {"ftols": FTOLS, "match": MATCH, "budget_s": BUDGET, "maxiter": MAXITER,
                "pad_from": PAD_FROM, "repeats": args.repeats, "f_start": F_START,
                "f_step": F_STEP, "profile_budget_s": PROFILE_BUDGET,
                "profile_repeats": args.profile_repeats}
    C.write_json(args.data, {"machine": info, "settings": settings, "states": rows,
                             "equal_accuracy": equal_accuracy(rows), "profiles": profiles})
    print(f"\nwrote {args.data}\n\nAt equal accuracy:\n")
    print(C.table(equal_accuracy(rows), STATE_COLUMNS))
    print("\nAll single-state runs:\n")
    print(C.table(rows, STATE_COLUMNS))
    ok = [r for r in profiles if "t_s" in r]
    if ok:
        print("\nPer profile:\n")
        print(C.table(ok, PROFILE_COLUMNS))
        print("\nWith the asymmetric search (estimate):\n")
        print(C.table([{"modes": r["modes"], **r["auto"]} for r in ok], ESTIMATE_COLUMNS))


if __name__ == "__main__":
    main()
