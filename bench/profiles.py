"""Profile benchmark: whole energy profiles dE_el(f) with all branches, to full wrapping.

An elastic profile (v = 0.8, k = 1, sigma-bar = 1) and a rigid one (v = 0.8, k = inf,
sigma-bar = 1), f_step = 0.01, branches="auto", at modes = 20, 40 and 80 (3 runs each,
medians), each after one run from empty solver caches (``nlp.state.problem.cache_clear()``),
which includes building its NLPs (symmetric, full and, where the membrane touches the
particle, the non-penetration variants).

Every count and time comes from the profile itself (``Profile.stats``: the states it solved,
every Ipopt solve with its iterations and times, the NLP build seconds, its wall time) and the
number of NLPs built from ``nlp.state.problem.cache_info()``; nothing in nlp/ is wrapped or
patched. Writes every number to bench/profiles.json and prints the tables.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/profiles.py [--modes 20 40 80] [--repeats 3]
[--no-fsteps] [--data FILE]``; about two minutes in all.
"""

from __future__ import annotations

# isort: off
import _common as C  # first: pins BLAS/OpenMP threads to 1 before numpy/casadi load
# isort: on

import argparse
import math
import os
import time
import warnings
from pathlib import Path

import nlp
from nlp import state as nstate

CASES = {"elastic": nlp.Particle(0.8, 1.0), "rigid": nlp.Particle(0.8, math.inf)}
F_STEP = 0.01
#: Output grids of the "cost vs f step" table (at the largest modes measured).
F_STEPS = (0.04, 0.02, 0.01, 0.005)
DATA = Path(__file__).resolve().parent / "profiles.json"
KINDS = {"plain": False, "contact": True}     # Ipopt solves without / with non-penetration rows


def run_profile(particle: nlp.Particle, modes: int, fresh: bool,
                f_step: float = F_STEP) -> dict:
    """One profile's numbers, read from its ``Profile.stats``; ``fresh``: from empty caches
    (so it includes building the NLPs), else with the NLPs of an earlier run (as in a sweep)."""
    if fresh:
        nstate.problem.cache_clear()
    misses = nstate.problem.cache_info().misses
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        prof = nlp.energy_profile(particle, C.SIGMA, f_step=f_step,
                                  numerics=nlp.Numerics(modes=modes))
        wall = time.perf_counter() - t0
    s, table = prof.stats, prof.table
    out = {"wall": wall, "wall_s": s.wall_s, "rows": len(table),
           "per_branch": table.groupby("branch").size().to_dict(),
           "solve_s_median": float(table["solve_s"].median()),
           "solve_s_sum": float(table["solve_s"].sum()),
           "f_full": prof.f_full, "stops": prof.stop_lines(),
           "warnings": [str(w.message) for w in caught],
           "states": s.states, "failed": s.failed, "build_s": s.build_s,
           "builds": nstate.problem.cache_info().misses - misses,
           "ipopt": s.count(), "iters": s.iterations(),
           "t_solve": s.seconds("ipopt_s") + s.seconds("decode_s")}
    for kind, contact in KINDS.items():
        out.update({f"n_{kind}": s.count(contact), f"it_{kind}": s.iterations(contact),
                    f"ipopt_{kind}": s.seconds("ipopt_s", contact),
                    f"hess_{kind}": s.seconds("hessian_s", contact),
                    f"dec_{kind}": s.seconds("decode_s", contact)})
    return out


def measure(particle: nlp.Particle, name: str, modes: int, repeats: int) -> dict:
    """One run from empty caches, then ``repeats`` with the solvers built; the median of the
    latter (by wall time) itself, so its counts and time breakdown add up to its wall."""
    first = run_profile(particle, modes, fresh=True)
    runs = [run_profile(particle, modes, fresh=False) for _ in range(repeats)]
    r = dict(sorted(runs, key=lambda x: x["wall"])[(len(runs) - 1) // 2])
    r.update(case=name, modes=modes, n_runs=len(runs), walls=[x["wall"] for x in runs],
             wall_fresh=first["wall"], build_fresh=first["build_s"],
             builds_fresh=first["builds"], fresh=first)
    print(f"{name:7s} modes {modes:3d}: {r['wall']:.2f} s solvers built (runs: "
          f"{', '.join(f'{w:.2f}' for w in r['walls'])}), {first['wall']:.2f} s from empty "
          f"caches, {r['rows']} rows, {r['states']} states, {r['ipopt']} Ipopt solves "
          f"({r['n_contact']} with contact rows), f_full {r['f_full']}", flush=True)
    return r


def f_steps(modes: int) -> list[dict]:
    """The same profiles on coarser and finer output grids (solvers built, one run each)."""
    out = []
    for name, particle in CASES.items():
        run_profile(particle, modes, fresh=False)          # builds its NLPs, not recorded
        for f_step in F_STEPS:
            r = run_profile(particle, modes, fresh=False, f_step=f_step)
            r.update(case=name, modes=modes, f_step=f_step)
            out.append(r)
            print(f"{name:7s} modes {modes} f_step {f_step}: {r['wall']:.2f} s, "
                  f"{r['rows']} rows", flush=True)
    return out


def _share(r: dict, kind: str) -> str:
    return f"{r[f'hess_{kind}'] / max(r[f'ipopt_{kind}'], 1e-12):.0%}"


def _per(r: dict, kind: str) -> str:
    """ms per Ipopt solve of one kind, decoding included."""
    return C.ms((r[f"ipopt_{kind}"] + r[f"dec_{kind}"]) / max(r[f"n_{kind}"], 1), 1)


MAIN_COLUMNS: list[tuple[str, C.Cell]] = [
    ("profile", lambda r: r["case"]), ("modes", lambda r: r["modes"]),
    ("wall s (solvers built)", lambda r: f"{r['wall']:.2f}"), ("runs", lambda r: r["n_runs"]),
    ("wall s (empty caches)", lambda r: f"{r['wall_fresh']:.2f}"),
    ("of which builds s (NLPs)", lambda r: f"{r['build_fresh']:.2f} ({r['builds_fresh']})"),
    ("rows", lambda r: r["rows"]), ("states", lambda r: r["states"]),
    ("not converged", lambda r: r["failed"]),
    ("Ipopt solves (contact)", lambda r: f"{r['ipopt']} ({r['n_contact']})"),
    ("Ipopt it", lambda r: r["iters"]), ("median solve_s ms", lambda r: C.ms(r["solve_s_median"])),
    ("sum solve_s (rows) s", lambda r: f"{r['solve_s_sum']:.2f}"),
    ("in solves s", lambda r: f"{r['t_solve']:.2f}"),
]
SPLIT_COLUMNS: list[tuple[str, C.Cell]] = [
    ("profile", lambda r: r["case"]), ("modes", lambda r: r["modes"]),
    ("wall s", lambda r: f"{r['wall']:.2f}"),
    ("Ipopt, plain NLP s (solves / it)",
     lambda r: f"{r['ipopt_plain']:.2f} ({r['n_plain']} / {r['it_plain']})"),
    ("Ipopt, contact NLP s (solves / it)",
     lambda r: f"{r['ipopt_contact']:.2f} ({r['n_contact']} / {r['it_contact']})"),
    ("ms per contact solve", lambda r: _per(r, "contact")),
    ("ms per plain solve", lambda r: _per(r, "plain")),
    ("hess_l share plain / contact", lambda r: f"{_share(r, 'plain')} / {_share(r, 'contact')}"),
    ("decode s", lambda r: f"{r['dec_plain'] + r['dec_contact']:.2f}"),
    ("rest s", lambda r: f"{r['wall'] - r['t_solve']:.2f}"),
]
STEP_COLUMNS: list[tuple[str, C.Cell]] = [
    ("profile", lambda r: r["case"]), ("modes", lambda r: r["modes"]),
    ("f_step", lambda r: r["f_step"]), ("rows", lambda r: r["rows"]),
    ("states", lambda r: r["states"]), ("Ipopt solves", lambda r: r["ipopt"]),
    ("Ipopt it", lambda r: r["iters"]), ("wall s", lambda r: f"{r['wall']:.2f}"),
    ("ms per row", lambda r: C.ms(r["wall"] / max(r["rows"], 1), 1)),
    ("rows per branch", lambda r: " / ".join(str(r["per_branch"].get(b, 0))
                                             for b in r["stops"])),
]
BRANCH_COLUMNS: list[tuple[str, C.Cell]] = [
    ("profile", lambda r: r["case"]), ("modes", lambda r: r["modes"]),
    ("branch", lambda r: r["branch"]), ("rows", lambda r: r["rows"]),
    ("f_full", lambda r: f"{r['f_full']:.5f}" if math.isfinite(r["f_full"]) else "–"),
    ("end", lambda r: r["end"]),
]


def growth_columns(base: dict[str, dict], lo: int) -> list[tuple[str, C.Cell]]:
    """How the cost grows with modes, relative to the profiles of ``base`` (modes ``lo``)."""
    return [
        ("profile", lambda r: r["case"]), ("modes", lambda r: r["modes"]),
        ("wall s", lambda r: f"{r['wall']:.2f}"),
        (f"wall × modes {lo}", lambda r: f"{r['wall'] / base[r['case']]['wall']:.1f}"),
        ("median solve_s ms", lambda r: C.ms(r["solve_s_median"])),
        (f"solve_s × modes {lo}",
         lambda r: f"{r['solve_s_median'] / base[r['case']]['solve_s_median']:.1f}"),
        ("ms per Ipopt iteration", lambda r: C.ms(r["t_solve"] / max(r["iters"], 1), 2)),
        ("share of wall in solves", lambda r: f"{r['t_solve'] / r['wall']:.0%}"),
    ]


def branch_rows(results: list[dict]) -> list[dict]:
    return [{"case": r["case"], "modes": r["modes"], "branch": b,
             "rows": r["per_branch"].get(b, 0), "f_full": r["f_full"].get(b, math.nan),
             "end": why} for r in results for b, why in r["stops"].items()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", type=int, nargs="*", default=list(C.MODES))
    ap.add_argument("--repeats", type=int, default=3, help="runs with the solvers built")
    ap.add_argument("--no-fsteps", dest="fsteps", action="store_false",
                    help="skip the cost-vs-f-step table")
    ap.add_argument("--data", type=Path, default=DATA, help="the data file written")
    args = ap.parse_args()
    info = C.machine()
    results = [measure(particle, name, modes, args.repeats)
               for modes in args.modes for name, particle in CASES.items()]
    steps = f_steps(max(args.modes)) if args.fsteps else []
    info["load_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    settings = {"sigma": C.SIGMA, "f_step": F_STEP, "f_steps": F_STEPS, "modes": args.modes,
                "repeats": args.repeats, "cases": {k: [p.reduced_area, p.stiffness_ratio]
                                                 for k, p in CASES.items()}}
    C.write_json(args.data, {"machine": info, "settings": settings, "profiles": results,
                             "f_steps": steps})
    lo = min(args.modes)
    base = {r["case"]: r for r in results if r["modes"] == lo}
    print(f"\nwrote {args.data}\n\n{C.machine_md(info)}\n")
    for title, rows, columns in (
            ("Profiles", results, MAIN_COLUMNS), ("Where the time goes", results, SPLIT_COLUMNS),
            ("Growth with modes", results, growth_columns(base, lo)),
            ("Cost vs f step", steps, STEP_COLUMNS),
            ("Branches", branch_rows(results), BRANCH_COLUMNS)):
        if rows:
            print(f"{title}:\n\n{C.table(rows, columns)}\n")
    warned = sorted({f"{r['case']}, modes {r['modes']}: {w}" for r in results
                     for w in r["warnings"]})
    print("warnings:", "; ".join(warned) if warned else "none")


if __name__ == "__main__":
    main()
