"""Execution of a sweep: one energy profile per (v, k, sigma-bar), serially, in processes, or on a
Dask cluster.

Each profile is computed by :func:`compute_profile` in its own process (``workers > 1``), so no
Ipopt/MUMPS solver is ever shared between threads; each process builds its solvers once and
reuses them for all the profiles it is given. Results come back in sweep order, so a parallel
run writes exactly what a serial run writes. Finished profiles are cached on disk
(:class:`nlp.store.ProfileCache`) and never recomputed unless ``fresh``. With a Dask
``scheduler`` (an address such as ``tcp://host:8786``, or a ``distributed.Client``), every
profile is one task (retried up to twice if a worker dies); results are cached as they arrive.
"""

from __future__ import annotations

import hashlib
import math
import multiprocessing
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .case import Case, SweepPoint
from .continuation import energy_profile
from .particle import Particle
from .state import Numerics
from .store import ProfileCache

#: Source files whose content determines a profile; their hash versions the cache.
_SOLVER_FILES = ("fourier.py", "free_shape.py", "geometry.py", "hessian.py", "state.py",
                 "stability.py", "continuation.py", "particle.py", "validation.py")


def solver_version() -> str:
    """A hash of the solver's source files: cached profiles of other code are not reused."""
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in _SOLVER_FILES:
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


@dataclass
class ProfileResult:
    """One computed (or cached) profile: ``table`` has the profile columns plus ``stop`` (why
    each branch ended); ``shapes`` the long-format shapes; ``seconds`` the compute time."""

    point: SweepPoint
    table: pd.DataFrame
    shapes: pd.DataFrame
    seconds: float
    cached: bool = False


def particle_of(point: SweepPoint) -> Particle:
    """The Particle of a sweep point."""
    return Particle(point.v, point.k, point.aspect_ratio)


def compute_profile(case: Case, point: SweepPoint) -> ProfileResult:
    """Compute the energy profile of one sweep point (no cache)."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # stops are reported in the table instead
        prof = energy_profile(particle_of(point), point.sigma, f_start=case.f_start,
                              f_step=case.f_step,
                              numerics=Numerics(modes=case.modes, outer=case.outer),
                              branches=case.branches, shapes_at=case.shapes_at)
    table = prof.table.copy()
    table["stop"] = table["branch"].map(prof.stops).fillna("")
    if table.empty:  # keep a record of why there is nothing
        table = pd.DataFrame([{"v": math.nan if point.v is None else point.v, "k": point.k,
                               "sigma": point.sigma, "branch": b, "stop": why}
                              for b, why in prof.stops.items()], columns=table.columns)
    return ProfileResult(point, table, prof.shapes, time.perf_counter() - t0)


def _worker(case: Case, point: SweepPoint) -> ProfileResult:
    return compute_profile(case, point)


def run_sweep(case: Case, cache_dir: Path | None, *, workers: int = 1, fresh: bool = False,
              report: Callable[[int, int, ProfileResult], None] | None = None,
              scheduler: object | None = None) -> list[ProfileResult]:
    """Profiles of every point of ``case.sweep()``, in sweep order.

    Args:
        case: the validated case.
        cache_dir: where finished profiles are cached (None: no cache).
        workers: processes to use (1: in this process).
        fresh: ignore (and overwrite) cached profiles.
        report: called as ``report(done, total, result)`` after each profile.
        scheduler: a Dask scheduler address or ``distributed.Client`` (needs ``nlp[dask]``);
            then ``workers`` is ignored.
    """
    points = case.sweep()
    cache = ProfileCache(cache_dir) if cache_dir is not None else None
    version = solver_version()
    results: dict[int, ProfileResult] = {}
    todo: list[int] = []
    for i, point in enumerate(points):
        hit = None
        if cache is not None and not fresh:
            hit = cache.get(cache.key(version=version, **case.cache_inputs(point)))
        if hit is not None:
            results[i] = ProfileResult(point, hit[0], hit[1], 0.0, cached=True)
            if report:
                report(len(results), len(points), results[i])
        else:
            todo.append(i)

    def finish(i: int, res: ProfileResult) -> None:
        results[i] = res
        if cache is not None:
            key = cache.key(version=version, **case.cache_inputs(points[i]))
            cache.put(key, res.table, res.shapes, inputs=case.cache_inputs(points[i]))
        if report:
            report(len(results), len(points), res)

    if scheduler is not None and todo:
        _run_dask(case, points, todo, scheduler, finish)
    elif workers <= 1 or len(todo) <= 1:
        for i in todo:
            finish(i, compute_profile(case, points[i]))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
            futures = {pool.submit(_worker, case, points[i]): i for i in todo}
            for fut in as_completed(futures):
                finish(futures[fut], fut.result())
    return [results[i] for i in range(len(points))]


def _run_dask(case: Case, points: list[SweepPoint], todo: list[int], scheduler: object,
              finish: Callable[[int, ProfileResult], None]) -> None:
    """Profiles as Dask tasks on ``scheduler`` (an address or a Client)."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ValueError("execution.scheduler needs Dask: pip install 'nlp[dask]'") from exc
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = {client.submit(_worker, case, points[i], pure=False, retries=2): i
                   for i in todo}
        for fut in dask_completed(futures):
            finish(futures[fut], fut.result())
    finally:
        if client is not scheduler:
            client.close()
