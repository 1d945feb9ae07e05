"""Cost of looking for the lowest state: whole profiles with and without the branch search.

The search of :func:`nlp.energy_profile` (cold seeds of every symmetric family, pieces seeded
by snap-throughs, the invariant check and its local search) against the forward continuation
alone (the same code with ``search=SearchOptions(seed_f=(), snap_seeds=False, audit=False)``,
which is what the profile did before the search existed). Both variants run in one process,
alternated (so a loaded machine slows both alike), after one warm-up run that builds every NLP.
Prints per-profile medians and the ratio search / forward, and writes every time to
bench/search_cost.json.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/search_cost.py [--modes 40 80] [--repeats 3]
[--data FILE]``.
"""

from __future__ import annotations

# isort: off
import _common as C  # first: pins BLAS/OpenMP threads to 1 before numpy/casadi load
# isort: on

import argparse
import math
import statistics
import time
import warnings
from pathlib import Path

import nlp
from nlp.continuation import SearchOptions

CASES = {
    "elastic v=0.8 k=1 s=1": (nlp.Particle(0.8, 1.0), 1.0),
    "rigid v=0.8 s=1": (nlp.Particle(0.8, math.inf), 1.0),
    "elastic v=0.9 k=1 s=2": (nlp.Particle(0.9, 1.0), 2.0),
}


#: The profile without its search: no cold seeds of the symmetric families, no snap-through
#: seeds, no audit of the lowest curve.
FORWARD_ONLY = SearchOptions(seed_f=(), snap_seeds=False, audit=False)
DATA = Path(__file__).resolve().parent / "search_cost.json"


def _time(particle: nlp.Particle, sigma: float, modes: int,
          search: SearchOptions | None = None) -> float:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nlp.energy_profile(particle, sigma, f_step=0.01, modes=modes, search=search)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", type=int, nargs="+", default=[40, 80])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--data", type=Path, default=DATA, help="the data file written")
    args = ap.parse_args()
    info, rows = C.machine(), []
    print("| case | modes | forward only (s) | with the search (s) | ratio |")
    print("|---|---|---|---|---|")
    for modes in args.modes:
        for name, (particle, sigma) in CASES.items():
            _time(particle, sigma, modes)                 # warm-up: builds every NLP
            fwd, full = [], []
            for _ in range(args.repeats):
                fwd.append(_time(particle, sigma, modes, FORWARD_ONLY))
                full.append(_time(particle, sigma, modes))
            a, b = statistics.median(fwd), statistics.median(full)
            print(f"| {name} | {modes} | {a:.2f} | {b:.2f} | {b / a:.2f} |", flush=True)
            rows.append({"case": name, "modes": modes, "forward_s": fwd, "search_s": full,
                         "forward_median": a, "search_median": b, "ratio": b / a})
    C.write_json(args.data, {"machine": info, "settings": {"f_step": 0.01,
                                                           "repeats": args.repeats},
                             "profiles": rows})
    print(f"\n{C.machine_md(info)}\n\nwrote {args.data}")


if __name__ == "__main__":
    main()
