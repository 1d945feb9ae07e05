"""Execution of a sweep: one energy profile per (v, k, sigma-bar), serially, in processes, or on a
Dask cluster.

Each profile is computed by :func:`compute_profile` in its own process (``workers > 1``), so no
Ipopt/MUMPS solver is ever shared between threads; each process builds its solvers once and
reuses them for all the profiles it is given. Results come back in sweep order, so a parallel
run writes exactly what a serial run writes. Finished profiles are cached on disk
(:class:`nlp.store.ProfileCache`) and never recomputed unless ``fresh``. With a Dask
``scheduler`` (an address such as ``tcp://host:8786``, or a ``distributed.Client``), every
profile is one task (retried up to twice if a worker dies); results are cached as they arrive.

Stopping: worker processes ignore SIGINT (the parent handles it), die with their parent (Linux
``PR_SET_PDEATHSIG``, and a parent check every second elsewhere) and are killed when the parent
leaves :func:`parallel_map` by an exception. :func:`interruptible` turns SIGINT/SIGTERM into one
KeyboardInterrupt and, since CasADi can swallow that exception inside a solve, ends the process
(status 130 / 143) if the run has not unwound a few seconds later. Cache entries are verified
on read; a bad one is recomputed (see :class:`nlp.store.ProfileCache`).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import hashlib
import math
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

# The solver (CasADi) is imported only where it solves: a worker process is light to start and
# protected by _die_with_parent within about a second.
from .case import Case, SweepPoint
from .particle import Particle
from .stops import ProfileWarning
from .store import CacheWarning, ProfileCache
from .tables import COLUMNS, SHAPE_COLUMNS

#: Seconds given to a Dask scheduler to answer before the run fails (one line naming it).
DASK_CONNECT_TIMEOUT_S = 10.0
#: Seconds between SIGINT/SIGTERM and the forced end of a run that did not unwind.
INTERRUPT_GRACE_S = 3.0

#: Source files whose content determines a profile; their hash versions the cache.
_SOLVER_FILES = ("fourier.py", "free_shape.py", "geometry.py", "hessian.py", "state.py",
                 "stability.py", "continuation.py", "particle.py", "validation.py", "tables.py",
                 "lowest.py", "onset.py", "stops.py", "numerics.py", "cost.py")


#: The same for axisymmetric points (nlp/axisym.py, what it imports, nlp/execute3d.py); planar
#: points never hash these, so 3D work leaves their cache keys unchanged.
_SOLVER_FILES_3D = ("axisym.py", "elastic3d.py", "continuation3d.py", "shapes3d.py",
                    "execute3d.py", "fourier.py", "geometry.py", "tables.py", "validation.py",
                    "lowest.py", "stops.py", "cost.py", "families3d.py", "ring3d.py",
                    "ring_branch3d.py")


def _hash_files(names: Sequence[str]) -> str:
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in names:
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def solver_version() -> str:
    """A hash of the (planar) solver's source files: cached profiles of other code are not
    reused."""
    return _hash_files(_SOLVER_FILES)


def solver_version3d() -> str:
    """A hash of the axisymmetric solver's source files (:data:`_SOLVER_FILES_3D`)."""
    return "3d-" + _hash_files(_SOLVER_FILES_3D)


def version_of(point: SweepPoint) -> str:
    """The solver version a sweep point's cache key is made with (by its geometry)."""
    return solver_version3d() if point.geometry == "axisymmetric" else solver_version()


@dataclass
class ProfileResult:
    """One computed (or cached) profile: ``table`` has the profile columns plus ``stop`` (why
    each branch ended); ``shapes`` the long-format shapes; ``seconds`` the compute time."""

    point: SweepPoint
    table: pd.DataFrame
    shapes: pd.DataFrame
    seconds: float
    cached: bool = False


def memory_estimate_mb(modes: int) -> float:
    """Resident memory in MB of one process solving profiles at ``modes`` Fourier modes, as
    measured: ~120 MB + 0.45 kB * modes^2 (0.13 GB at 80 modes, 0.31 GB at 640)."""
    return 120.0 + 4.5e-4 * float(modes) ** 2


def check_memory(case: Case, processes: int) -> None:
    """Refuse (ValueError, one line) a run whose ``processes`` solver processes would need more
    than 80 % of this machine's memory (:func:`memory_estimate_mb`); unknown memory: no check."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (AttributeError, OSError, ValueError):  # pragma: no cover - platform dependent
        return
    need = processes * memory_estimate_mb(case.numerics.modes)
    if need > 0.8 * total:
        raise ValueError(f"execution.workers: {processes} processes at {case.numerics.modes} "
                         f"modes need about {need / 1024:.1f} GB, more than 80% of this machine's "
                         f"{total / 1024:.1f} GB (allowed: fewer --workers)")


def particle_of(point: SweepPoint) -> Particle:
    """The Particle of a sweep point."""
    return Particle(point.v, point.k, point.aspect_ratio)


def compute_profile(case: Case, point: SweepPoint) -> ProfileResult:
    """Compute the energy profile of one sweep point (no cache); an axisymmetric point by
    :func:`nlp.execute3d.compute_profile3d`."""
    if point.geometry == "axisymmetric":
        from .execute3d import compute_profile3d

        t0 = time.perf_counter()
        table, shapes = compute_profile3d(case, point)
        return ProfileResult(point, table, shapes, time.perf_counter() - t0)
    from .continuation import energy_profile

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        # said in the table's stop column instead; any other warning is the user's to see
        warnings.simplefilter("ignore", ProfileWarning)
        w = case.wrapping
        prof = energy_profile(particle_of(point), point.sigma, f_start=w.f_start,
                              f_step=w.f_step, numerics=case.numerics, branches=w.branches,
                              shapes_at=w.shapes_at)
    table = prof.table.copy()
    table["stop"] = table["stop"].fillna("")      # why each piece ended, from the profile
    if table.empty:  # keep a record of why there is nothing
        table = pd.DataFrame([{"v": math.nan if point.v is None else point.v, "k": point.k,
                               "sigma": point.sigma, "branch": b, "stop": why}
                              for b, why in prof.stop_lines().items()], columns=table.columns)
    return ProfileResult(point, table, prof.shapes, time.perf_counter() - t0)


def run_inputs(case: Case) -> dict[str, Any]:
    """What a run's output set is made from, for its manifest: the case file (path, sha256),
    the validated case (its blocks as nested mappings) and the sweep's size. Not the solver
    version (the cache keys carry it): a solver rewritten without changing a number (a
    refactor) rewrites the same bytes, manifest included."""
    fields = dataclasses.asdict(case)     # nested: one mapping per block of the case
    fields["path"] = None if case.path is None else str(case.path)
    digest = None
    if case.path is not None:
        with contextlib.suppress(OSError):
            digest = hashlib.sha256(Path(case.path).read_bytes()).hexdigest()
    return {"case_file": fields["path"], "case_sha256": digest, "case": fields,
            "profiles": len(case.sweep())}


def _worker(case: Case, point: SweepPoint) -> ProfileResult:
    return compute_profile(case, point)


# ---------------------------------------------------------------------------------------------
# Stopping: signals, worker processes that die with their parent


_STOP: dict[str, Any] = {"signal": None}
_LIVE: set[multiprocessing.process.BaseProcess] = set()  # worker processes of this process


class WorkerDied(RuntimeError):
    """A worker process ended without an answer (killed, out of memory, crashed)."""


def stop_requested() -> int | None:
    """The signal number (SIGINT, SIGTERM) received inside :func:`interruptible`, or None."""
    return _STOP["signal"]


def exit_status(signum: int | None = None) -> int:
    """The exit status of a run stopped by ``signum`` (default: the one received): 130 for
    SIGINT (Ctrl-C), 143 for SIGTERM (128 + signal number)."""
    signum = stop_requested() if signum is None else signum
    return 128 + int(signum or signal.SIGINT)


def _kill_workers() -> None:
    """Kill this process's workers: those of :func:`parallel_map` and any other
    multiprocessing child (e.g. a ProcessPoolExecutor drawing figures)."""
    procs = set(_LIVE)
    with contextlib.suppress(Exception):
        procs.update(multiprocessing.active_children())
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.kill()


@contextlib.contextmanager
def interruptible(grace: float = INTERRUPT_GRACE_S,
                  on_timeout: Callable[[int], None] | None = None) -> Iterator[None]:
    """Within: the first SIGINT or SIGTERM raises KeyboardInterrupt in the main thread and is
    recorded (:func:`stop_requested`); worker processes are killed. If the block has not been
    left ``grace`` seconds later (CasADi can swallow the exception inside a solve), or on a
    second signal, ``on_timeout(status)`` runs and the process ends with :func:`exit_status`
    (``os._exit``: the cache and the output folder stay consistent, their writes being atomic).
    Does nothing outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    done = threading.Event()

    def force() -> None:
        status = exit_status()
        _kill_workers()
        if on_timeout is not None:
            with contextlib.suppress(Exception):
                on_timeout(status)
        os._exit(status)

    def watchdog() -> None:
        if not done.wait(grace):
            force()

    def handler(signum: int, frame: object) -> None:
        if _STOP["signal"] is not None:
            force()
        _STOP["signal"] = signum
        _kill_workers()
        threading.Thread(target=watchdog, daemon=True, name="nlp-interrupt").start()
        raise KeyboardInterrupt

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _STOP["signal"] = None
    try:
        yield
    finally:
        done.set()
        _STOP["signal"] = None
        for s, h in old.items():
            signal.signal(s, h)


def _die_with_parent(parent: int) -> None:
    """In a worker process: end when the process ``parent`` ends (Linux: the kernel sends
    SIGKILL; everywhere: a thread checks every second)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent ended before the line above
        os._exit(1)

    def check() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=check, daemon=True, name="nlp-parent-check").start()


def _pool_worker(conn: multiprocessing.connection.Connection, parent: int) -> None:
    """A worker process: run ``(index, fn, args)`` tasks from ``conn`` until None or EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _die_with_parent(parent)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        index, fn, args = task
        try:
            reply = ("ok", index, fn(*args))
        except Exception as exc:  # noqa: BLE001 - sent to the parent, raised there
            reply = ("error", index, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - e.g. an exception that does not pickle
            conn.send(("error", index, RuntimeError(f"{type(exc).__name__}: {exc}")))


def _receive(conn: multiprocessing.connection.Connection, proc: Any, i: int) -> tuple[int, Any]:
    """(index, value) of the result a worker sent for task ``i``; its exception is raised, and
    :class:`WorkerDied` if it died before answering."""
    try:
        status, index, value = conn.recv()
    except (EOFError, OSError):
        proc.join(1.0)
        raise WorkerDied(f"worker process {proc.pid} died (exit status "
                         f"{proc.exitcode}) while computing task {i}") from None
    if status == "error":
        raise value
    return index, value


def parallel_map(fn: Callable[..., Any], tasks: Sequence[tuple], workers: int,
                 on_result: Callable[[int, Any], None]) -> None:
    """Run ``fn(*tasks[i])`` in ``workers`` spawned processes; ``on_result(i, value)`` in this
    process as each finishes (completion order). An exception in a task, the death of a worker
    or a KeyboardInterrupt here kills every worker at once and propagates (a dead worker as
    :class:`WorkerDied` naming it). Workers ignore SIGINT and die with this process."""
    ctx = multiprocessing.get_context("spawn")
    pending = list(range(len(tasks)))[::-1]
    busy: dict[multiprocessing.connection.Connection, tuple[Any, int]] = {}
    procs = []
    try:
        for _ in range(max(1, min(workers, len(tasks)))):
            here, there = ctx.Pipe()
            proc = ctx.Process(target=_pool_worker, args=(there, os.getpid()), daemon=True,
                               name="nlp-worker")
            proc.start()
            _LIVE.add(proc)
            there.close()
            procs.append((proc, here))
            if pending:
                i = pending.pop()
                here.send((i, fn, tasks[i]))
                busy[here] = (proc, i)
        while busy:
            for conn in multiprocessing.connection.wait(list(busy)):
                proc, i = busy.pop(conn)
                on_result(*_receive(conn, proc, i))
                if pending:
                    j = pending.pop()
                    conn.send((j, fn, tasks[j]))
                    busy[conn] = (proc, j)
                else:
                    conn.send(None)
        for proc, _ in procs:
            proc.join(5.0)
    finally:
        for proc, _ in procs:
            if proc.is_alive():
                proc.kill()
        for proc, conn in procs:
            proc.join(2.0)
            conn.close()
            _LIVE.discard(proc)


def _cached(cache: ProfileCache, key: str, inputs: dict[str, Any],
            ) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """A verified cache hit with the profile table's columns (``nlp.continuation.COLUMNS`` and
    ``stop``), or None (with a warning if the entry is unusable)."""
    hit = cache.get(key, inputs=inputs)
    if hit is None:
        return None
    table, shapes = hit
    missing = [c for c in [*COLUMNS, "stop"] if c not in table.columns]
    if not shapes.empty:
        missing += [c for c in SHAPE_COLUMNS if c not in shapes.columns]
    if missing:
        warnings.warn(CacheWarning(f"cache entry {cache.directory / key} lacks the columns "
                                   f"{', '.join(missing)}; recomputing it"), stacklevel=2)
        return None
    return hit


def _open_cache(cache_dir: Path | None) -> ProfileCache | None:
    """The profile cache in ``cache_dir``, cleaned, or None (no directory, or not usable)."""
    if cache_dir is None:
        return None
    cache = ProfileCache(cache_dir)
    if not cache.usable():
        return None
    cache.clean()
    return cache


def _from_cache(case: Case, points: list[SweepPoint], cache: ProfileCache,
                report: Callable[[int, int, ProfileResult], None] | None,
                ) -> dict[int, ProfileResult]:
    """The verified cached profiles of ``points`` by index (each reported as it is read)."""
    results: dict[int, ProfileResult] = {}
    for i, point in enumerate(points):
        inputs = case.cache_inputs(point)
        hit = _cached(cache, cache.key(version=version_of(point), **inputs), inputs)
        if hit is not None:
            results[i] = ProfileResult(point, hit[0], hit[1], 0.0, cached=True)
            if report:
                report(len(results), len(points), results[i])
    return results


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
    if scheduler is None:
        check_memory(case, max(1, min(workers, len(points))))
    cache = _open_cache(cache_dir)
    results = (_from_cache(case, points, cache, report)
               if cache is not None and not fresh else {})
    todo = [i for i in range(len(points)) if i not in results]

    def finish(i: int, res: ProfileResult) -> None:
        results[i] = res
        if stop_requested() is not None:  # CasADi swallowed the KeyboardInterrupt
            raise KeyboardInterrupt
        if cache is not None:
            key = cache.key(version=version_of(points[i]), **case.cache_inputs(points[i]))
            cache.put(key, res.table, res.shapes, inputs=case.cache_inputs(points[i]))
        if report:
            report(len(results), len(points), res)

    if scheduler is not None and todo:
        _run_dask(case, points, todo, scheduler, finish)
    elif workers <= 1 or len(todo) <= 1:
        for i in todo:
            finish(i, compute_profile(case, points[i]))
    else:
        parallel_map(_worker, [(case, points[i]) for i in todo], workers,
                     lambda j, res: finish(todo[j], res))
    return [results[i] for i in range(len(points))]


def _run_dask(case: Case, points: list[SweepPoint], todo: list[int], scheduler: object,
              finish: Callable[[int, ProfileResult], None]) -> None:
    """Profiles as Dask tasks on ``scheduler`` (an address or a Client)."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ValueError("execution.scheduler needs Dask: pip install 'nlp[dask]'") from exc
    if isinstance(scheduler, Client):
        client = scheduler
    else:
        try:
            client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler} within "
                                  f"{DASK_CONNECT_TIMEOUT_S:g} s ({type(exc).__name__})") from None
    try:
        futures = {client.submit(_worker, case, points[i], pure=False, retries=2): i
                   for i in todo}
        for fut in dask_completed(futures):
            finish(futures[fut], fut.result())
    finally:
        if client is not scheduler:
            client.close()
