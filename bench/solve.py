"""Single-state benchmark: build, first, cold and warm solves of one wrapping state.

Case: v = 0.8, k = 1 (elastic, area constraint), sigma-bar = 1, f = 0.3, modes = 20, 40, 80, for
the full (asymmetric) NLP and the symmetric half-size NLP. Warm solves start from the state at
f = 0.29. Writes every number to bench/solve.json and prints the tables.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/solve.py [--repeats N] [--data FILE]``
(``make bench``).
"""

from __future__ import annotations

# isort: off
import _common as C  # first: pins BLAS/OpenMP threads to 1 before numpy/casadi load
# isort: on

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import nlp
from nlp import state as nstate

#: Ipopt's per-callback timers (solver.stats()); the rest of a call is Ipopt itself (MUMPS, ...).
TIMERS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_f", "nlp_g")
DATA = Path(__file__).resolve().parent / "solve.json"

FRESH = """
import json
import time
t0 = time.perf_counter()
import nlp
t1 = time.perf_counter()
st = nlp.solve_state(nlp.Particle(0.8, 1.0), 1.0, 0.3, numerics=nlp.Numerics(modes={modes}))
t2 = time.perf_counter()
st = nlp.solve_state(nlp.Particle(0.8, 1.0), 1.0, 0.3, numerics=nlp.Numerics(modes={modes}))
t3 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first": t2 - t1, "second": t3 - t2}}))
"""


def fresh_process(modes: int, repeats: int) -> dict[str, float]:
    """`import nlp` and the first two solve_state calls in a new Python process (full NLP):
    the one-off costs (plugin loading, free shape, solver build) a script pays once."""
    runs = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", FRESH.format(modes=modes)],
                             capture_output=True, text=True, check=True, cwd=C.ROOT).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    return {key: C.med([r[key] for r in runs]) for key in ("import", "first", "second")}


def bench_config(modes: int, symmetric: bool, repeats: int) -> dict:
    num = nlp.Numerics(modes=modes)
    kw = dict(symmetric=symmetric, numerics=num)
    # build (fresh lru_cache each time) and the first call of the freshly built solver
    builds, firsts = [], []
    for _ in range(repeats):
        nstate.problem.cache_clear()
        t, prob = C.timed(lambda: C.build(modes, symmetric), 1)
        builds += t
        t, _ = C.timed(lambda: nlp.solve_state(C.PARTICLE, C.SIGMA, C.F, **kw), 1)
        firsts += t
    prob = C.build(modes, symmetric)
    cold_t, cold = C.timed(lambda: nlp.solve_state(C.PARTICLE, C.SIGMA, C.F, **kw), repeats)
    prev = nlp.solve_state(C.PARTICLE, C.SIGMA, C.F_PREV, **kw)
    warm_t, warm = C.timed(lambda: nlp.solve_state(C.PARTICLE, C.SIGMA, C.F, guess=prev, **kw),
                           repeats)
    # the bare Ipopt call (what solve_state spends outside it: guess, decoding, geometry checks)
    args_cold = C.ipopt_args(prob, C.cold_x0(prob))
    ip_cold_t, _ = C.timed(lambda: prob.solver(**args_cold), repeats)
    args_warm = C.ipopt_args(prob, prob.reduce @ prev.x_full, lam_g0=prev.lam_g)
    ip_warm_t, splits = [], []
    for _ in range(repeats):
        t, _ = C.timed(lambda: prob.solver(**args_warm), 1)
        ip_warm_t += t
        stats = prob.solver.stats()
        splits.append({name: (stats[f"t_wall_{name}"], stats[f"n_call_{name}"])
                       for name in TIMERS})
    assert cold.converged and warm.converged, (modes, symmetric)
    return {
        "nlp": "symmetric" if symmetric else "full", "modes": modes, "nodes": num.nodes,
        "n_w": prob.n_w,
        "n_g": prob.n_g, "build": builds, "first": firsts, "cold": cold_t,
        "cold_it": cold.iterations, "warm": warm_t, "warm_it": warm.iterations,
        "ip_cold": ip_cold_t, "ip_warm": ip_warm_t, "dE_el": cold.dE_el,
        "dE_warm": warm.dE_el, "solve_s_cold": cold.solve_s, "splits": splits,
    }


def split_row(r: dict) -> list[object]:
    total = C.med(r["ip_warm"])
    parts = {name: C.med([s[name][0] for s in r["splits"]]) for name in TIMERS}
    calls = {name: r["splits"][-1][name][1] for name in TIMERS}
    rest = total - sum(parts.values())
    hess = parts["nlp_hess_l"]
    return [r["nlp"], r["modes"], C.ms(total), f"{C.ms(hess)} ({calls['nlp_hess_l']})",
            f"{100 * hess / total:.0f} %", f"{C.ms(hess / max(calls['nlp_hess_l'], 1), 2)}",
            f"{C.ms(parts['nlp_jac_g'], 2)} ({calls['nlp_jac_g']})",
            f"{C.ms(parts['nlp_grad_f'], 2)} ({calls['nlp_grad_f']})",
            f"{C.ms(parts['nlp_f'] + parts['nlp_g'], 2)}", C.ms(rest)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--data", type=Path, default=DATA, help="the data file written")
    args = ap.parse_args()
    info = C.machine()
    fresh = fresh_process(20, 3)
    # one-off costs out of the way (Ipopt plugin, free shape), measured by fresh_process above
    nlp.solve_state(C.PARTICLE, C.SIGMA, C.F, numerics=nlp.Numerics(modes=20))
    results = []
    for modes in C.MODES:
        for symmetric in (False, True):
            r = bench_config(modes, symmetric, args.repeats)
            results.append(r)
            print(f"modes {modes:3d} {r['nlp']:9s} build {C.ms(C.med(r['build']))} ms, cold "
                  f"{C.ms(C.med(r['cold']))} ms ({r['cold_it']} it), warm "
                  f"{C.ms(C.med(r['warm']))} ms ({r['warm_it']} it)", flush=True)
    headers = ["NLP", "modes", "nodes", "n_w", "n_g", "build ms", "1st solve ms", "cold ms",
               "cold it", "warm ms", "warm it", "Ipopt cold ms", "Ipopt warm ms", "dE_el"]
    rows = [[r["nlp"], r["modes"], r["nodes"], r["n_w"], r["n_g"], C.ms(C.med(r["build"])),
             C.ms(C.med(r["first"])), C.ms(C.med(r["cold"])), r["cold_it"],
             C.ms(C.med(r["warm"])), r["warm_it"], C.ms(C.med(r["ip_cold"])),
             C.ms(C.med(r["ip_warm"])), f"{r['dE_el']:.10f}"] for r in results]
    table = C.md_table(headers, rows)
    split_headers = ["NLP", "modes", "Ipopt warm ms", "hess_l ms (calls)", "hess share",
                     "ms / hess_l", "jac_g ms (calls)", "grad_f ms (calls)", "f + g ms",
                     "Ipopt internal ms"]
    split = C.md_table(split_headers, [split_row(r) for r in results])
    worst = max(C.spread(r[key]) for r in results
                for key in ("cold", "warm", "ip_cold", "ip_warm"))
    print(f"\n{C.machine_md(info)}\n\n{table}\n\n{split}")
    print(f"\nworst max/min spread of a solve timing: {worst:.2f}; fresh process: {fresh}")
    info["load_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    C.write_json(args.data, {"machine": info, "settings": {"repeats": args.repeats,
                                                           "modes": C.MODES, "f": C.F,
                                                           "f_prev": C.F_PREV,
                                                           "sigma": C.SIGMA},
                             "fresh_process": fresh, "states": results,
                             "worst_spread": worst,
                             "max_warm_cold_dE": max(abs(r["dE_el"] - r["dE_warm"])
                                                     for r in results)})
    print(f"wrote {args.data}")


if __name__ == "__main__":
    main()
