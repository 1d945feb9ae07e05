"""Axisymmetric (3D) rigid sphere: convergence in modes and outer-domain size, and timings.

    OMP_NUM_THREADS=1 .venv/bin/python bench/axisym.py [convergence|truncation|timing|case] ...

Prints markdown tables (the ones in docs/axisymmetric.md). References: Deserno, PRE 69,
031903 (2004) at sigma-bar = 2 (his sigma~ = 1): 6.141983, 7.46410 (= 4 + 2 sqrt 3), 2.738.
``timing``: one profile to full wrapping per row, one core (the solver built beforehand; solves
= the states the profile solved, ``Profile3D.stats.states``);
``case``: cases/sphere3d.yaml end to end (``nlp run``, 2 workers, no cache, figures included)
into a temporary folder. Both print the load average before and after: the machine is shared.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nlp.axisym as ax
import nlp.continuation3d as c3

SPHERE = ax.Particle3D()
REF = {"fw_stable": 6.141983, "fw_only": 4 + 2 * math.sqrt(3), "fw_metastable": 2.738}


def convergence(sigma: float = 2.0) -> None:
    """Deserno's three transitions and dE_el at f = 0.5, 0.9 against modes and domain size."""
    print("| modes | far (lambda) | fw_stable | fw_only | fw_metastable | dE_el(0.5) | "
          "dE_el(0.9) | s |")
    print("|---|---|---|---|---|---|---|---|")
    for modes, far in [(10, 4.0), (20, 4.0), (40, 4.0), (80, 4.0), (160, 4.0),
                       (40, 1.0), (40, 2.0), (40, 8.0)]:
        num = ax.Numerics3D(modes=modes, far=far)
        t0 = time.perf_counter()
        tr = c3.transitions3d(SPHERE, sigma, numerics=num)
        e5 = ax.solve_state3d(SPHERE, sigma, 0.5, numerics=num).dE_el
        e9 = prev = None
        for f in (0.6, 0.7, 0.8, 0.9):
            prev = ax.solve_state3d(SPHERE, sigma, f, numerics=num, guess=prev)
        e9 = prev.dE_el
        print(f"| {modes} | {far:g} | {tr['fw_stable']:.7f} | {tr['fw_only']:.7f} | "
              f"{tr['fw_metastable']:.7f} | {e5:.9f} | {e9:.9f} | "
              f"{time.perf_counter() - t0:.1f} |", flush=True)


def truncation(modes: int = 60) -> None:
    """dE_el against the outer domain R_out = b + far * lambda, relative to far = 12."""
    print("| sigma-bar | f | far = 0.5 | 1 | 2 | 4 | 8 | dE_el (far = 12) |")
    print("|---|---|---|---|---|---|---|---|")
    fars = (0.5, 1.0, 2.0, 4.0, 8.0)
    for sigma in (0.5, 2.0, 8.0):
        for f in (0.2, 0.5, 0.9):
            vals = {}
            for far in (*fars, 12.0):
                num = ax.Numerics3D(modes=modes, far=far)
                prev = None
                for g in [x for x in (0.2, 0.5, 0.7, 0.9) if x <= f]:
                    prev = ax.solve_state3d(SPHERE, sigma, g, numerics=num, guess=prev)
                vals[far] = prev.dE_el
            ref = vals[12.0]
            cells = " | ".join(f"{vals[far] - ref:+.1e}" for far in fars)
            print(f"| {sigma:g} | {f:g} | {cells} | {ref:.9f} |", flush=True)


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timing(modes: int = 40) -> None:
    """Profiles to full wrapping (solver built beforehand), one core: the states solved and
    the wall seconds read from the profile's own ``Profile3D.stats``, CPU seconds."""
    num = ax.Numerics3D(modes=modes)
    t0 = time.perf_counter()
    ax.problem3d(num)
    ax.problem3d(num, True)
    print(f"build (both variants, modes {modes}): {time.perf_counter() - t0:.2f} s; "
          f"load {_load()}")
    print("| particle | sigma-bar | f_step | solves | wall s | cpu s | ms cpu / solve | rows |")
    print("|---|---|---|---|---|---|---|---|")
    for q, sigma, f_step in [(1.0, 2.0, 0.01), (1.0, 2.0, 0.02), (1.0, 5.0, 0.02),
                             (1.0, 20.0, 0.02), (2.0, 2.0, 0.02), (0.5, 5.0, 0.02)]:
        c0 = time.process_time()
        prof = c3.energy_profile3d(ax.Particle3D(aspect_ratio=q), sigma, f_step=f_step,
                                   numerics=num)
        cpu, stats = time.process_time() - c0, prof.stats
        print(f"| q = {q:g} | {sigma:g} | {f_step:g} | {stats.states} | {stats.wall_s:.2f} | "
              f"{cpu:.2f} | {1000 * cpu / max(1, stats.states):.1f} | {len(prof.table)} |",
              flush=True)
    print(f"load at the end: {_load()}")


def case(workers: int = 2) -> None:
    """cases/sphere3d.yaml with ``nlp run`` (fresh, figures included), wall seconds."""
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(root)}
    with tempfile.TemporaryDirectory() as out:
        print(f"load before: {_load()}")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "nlp", "run", str(root / "cases/sphere3d.yaml"),
                        "--out", out, "--quiet", "--fresh", "--workers", str(workers)],
                       check=True, env=env)
        wall = time.perf_counter() - t0
        usage = os.times()
    print(f"cases/sphere3d.yaml, {workers} workers: {wall:.1f} s wall, "
          f"{usage.children_user + usage.children_system:.1f} s CPU; load after: {_load()}")


if __name__ == "__main__":
    jobs = {"convergence": convergence, "truncation": truncation, "timing": timing,
            "case": case}
    for name in sys.argv[1:] or list(jobs):
        jobs[name]()
