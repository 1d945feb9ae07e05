"""Shared pieces of the benchmarks: single-thread settings, the benchmark case, timing, machine
description, table formatting and the data-file writer.

Import this module *before* numpy/casadi/scipy: it pins every BLAS/OpenMP pool to one thread.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import datetime  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

import nlp  # noqa: E402
from nlp import state as nstate  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

# ----------------------------------------------------------------------------- the benchmark case
#: v = 0.8, k = 1 (elastic, area constraint), sigma-bar = 1, f = 0.3; warm start from f = 0.29.
PARTICLE = nlp.Particle(0.8, 1.0)
SIGMA = 1.0
F = 0.3
F_PREV = 0.29
S_C = math.pi / 2.0          # the default contact centre (flat side on the membrane)
MODES = (20, 40, 80)


def shape(particle: nlp.Particle = PARTICLE):
    """The particle's free shape (``nlp.state.shape_of``)."""
    return nstate.shape_of(particle)


def build(modes: int, symmetric: bool, particle: nlp.Particle = PARTICLE) -> nstate.Problem:
    """The (cached) Problem exactly as solve_state looks it up (no contact rows)."""
    return nstate.problem(nstate.Variant.of(particle, symmetric=symmetric),
                          nlp.Numerics(modes=modes))


def ipopt_args(prob: nstate.Problem, x0: np.ndarray, f: float = F, sigma: float = SIGMA,
               particle: nlp.Particle = PARTICLE, lam_g0: np.ndarray | None = None) -> dict:
    """Arguments of ``prob.solver`` as nlp.state.solve_state builds them (no contact rows)."""
    p = nstate.parameters(prob, particle, sigma=sigma, f=f, contact_center=S_C)
    lbx, ubx = nstate.bounds(prob)
    args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=np.zeros(prob.n_g), ubg=np.zeros(prob.n_g))
    if lam_g0 is not None:
        args["lam_g0"] = lam_g0
    return args


def cold_x0(prob: nstate.Problem, f: float = F, sigma: float = SIGMA,
            particle: nlp.Particle = PARTICLE) -> np.ndarray:
    """The reduced starting point Ipopt gets for a cold solve_state."""
    return prob.reduce @ nstate.cold_guess(prob, shape(particle), sigma, f, S_C)


# ----------------------------------------------------------------------------- timing


def timed(fn: Callable[[], object], repeats: int) -> tuple[list[float], object]:
    """Wall times (s) of ``repeats`` calls of ``fn`` and the last result."""
    out, res = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        out.append(time.perf_counter() - t0)
    return out, res


def med(xs: Sequence[float]) -> float:
    return float(statistics.median(xs))


def spread(xs: Sequence[float]) -> float:
    """max/min of a set of timings (1.0 = perfectly reproducible)."""
    return float(max(xs) / min(xs)) if min(xs) > 0 else math.inf


def ms(x: float, digits: int = 1) -> str:
    return f"{1e3 * x:.{digits}f}"


# ----------------------------------------------------------------------------- machine


def machine() -> dict[str, str]:
    """CPU, cores, load, versions, date and the state of the checkout."""
    info: dict[str, str] = {}
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        m = re.search(r"^Model name:\s*(.+)$", lscpu, re.M)
        info["cpu"] = m.group(1).strip() if m else "?"
    except (OSError, subprocess.CalledProcessError):
        info["cpu"] = platform.processor() or "?"
    info["cores"] = f"{os.cpu_count()} logical ({len(os.sched_getaffinity(0))} usable)"
    info["load"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    info["python"] = platform.python_version()
    info["casadi"] = ca.__version__
    info["numpy"] = np.__version__
    try:
        import scipy

        info["scipy"] = scipy.__version__
    except ImportError:
        info["scipy"] = "not installed"
    info["threads"] = "OMP/OPENBLAS/MKL_NUM_THREADS=1, one benchmark process at a time"
    info["date"] = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    info["git"] = _git_state()
    return info


def _git_state() -> str:
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                                  check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return ""

    head = git("rev-parse", "--short", "HEAD") or "?"
    dirty = git("status", "--porcelain", "--", "nlp")
    digest = hashlib.sha256()
    for path in sorted((ROOT / "nlp").glob("*.py")):
        digest.update(path.read_bytes())
    flag = " + uncommitted changes in nlp/" if dirty else ""
    return f"{head}{flag} (sha256 of nlp/*.py: {digest.hexdigest()[:12]})"


def machine_md(info: dict[str, str]) -> str:
    """The machine block of a printed report (a markdown list); the load average is read again
    now (the end of the run) next to the one at its start."""
    info = dict(info)
    info["load"] = (f"{info.get('load', '?')} at the start, "
                    + " ".join(f"{x:.2f}" for x in os.getloadavg())
                    + " at the end (1/5/15-min load averages; 2 cores)")
    keys = ("cpu", "cores", "load", "python", "casadi", "numpy", "scipy", "threads", "date",
            "git")
    return "\n".join(f"- {k}: {info[k]}" for k in keys if k in info)


# ----------------------------------------------------------------------------- output


def md_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub markdown table (numbers right-aligned)."""
    text = [[str(x) for x in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in text]) for i, h in enumerate(headers)]
    numeric = [all(_numeric(r[i]) for r in text) for i in range(len(headers))]

    def just(c: str, w: int, right: bool) -> str:
        return c.rjust(w) if right else c.ljust(w)

    line = "| " + " | ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)) + " |"
    sep = "|" + "|".join("-" * (w + 1) + (":" if n else "-")
                         for w, n in zip(widths, numeric, strict=True)) + "|"
    body = ["| " + " | ".join(just(c, w, n) for c, w, n in zip(r, widths, numeric, strict=True))
            + " |" for r in text]
    return "\n".join([line, sep, *body])


#: A table cell: what to show of one row (a dict of a run's numbers).
Cell = Callable[[dict], object]


def table(rows: Sequence[dict], columns: Sequence[tuple[str, Cell]]) -> str:
    """A markdown table of ``rows``, one column per (header, cell) of ``columns``."""
    return md_table([head for head, _ in columns], [[cell(r) for _, cell in columns]
                                                    for r in rows])


def _plain(x: object) -> object:
    """``x`` with numpy arrays and scalars as lists and numbers (for JSON)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def write_json(path: Path, data: dict) -> None:
    """Write a run's numbers (``data``: dicts, lists, numbers, strings, numpy arrays; NaN as
    ``NaN``) to ``path``."""
    path.write_text(json.dumps(_plain(data), indent=1) + "\n")


def _numeric(cell: str) -> bool:
    head = cell.split(" ")[0].lstrip("><~").rstrip("%")
    try:
        float(head)
    except ValueError:
        return head in ("", "–")
    return True

