"""Writing results atomically, and the cache of finished elastic profiles.

Atomic: every file is written to a temporary file in the target's directory, flushed and
fsynced, then moved into place with ``os.replace``. An interrupted run leaves the old file or
none, never a half-written one; the temporary file is removed when the writer raises.

The cache stores one entry per profile in ``<directory>/<key>/`` (``profile.csv``,
``shapes.csv``, ``meta.json``). An entry is assembled in a hidden temporary directory and
renamed into place as a whole, so a reader sees a complete entry or none.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import os
import re
import secrets
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

_KEY = re.compile(r"[0-9a-f]{64}")
_OLD_PANDAS = int(pd.__version__.split(".")[0]) < 3  # before 3.0 read_csv is not round-trip


def _fsync_dir(directory: Path) -> None:
    """Persist a rename in ``directory`` (best effort: not every platform allows it)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _temp_path(parent: Path, name: str, suffix: str) -> Path:
    """A fresh hidden name next to the target; it keeps the target's suffix."""
    return parent / f".{name}.{secrets.token_hex(6)}.tmp{suffix}"


def write_atomic(path: str | Path, writer: Callable[[Path], object]) -> Path:
    """Create ``path`` atomically: ``writer(tmp)`` writes a temporary file, which is then fsynced
    and renamed to ``path``. The temporary name keeps ``path``'s suffix, so e.g.
    ``write_atomic("fig.png", fig.savefig)`` works. Returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_path(path.parent, path.name, path.suffix)
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))  # umask applies
    try:
        writer(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


def write_csv_atomic(df: pd.DataFrame, path: str | Path) -> Path:
    """Write ``df`` (without its index) to CSV at ``path`` atomically. Floats are written with
    ``repr`` precision (exact round trip); NaN as an empty field. Returns ``path``."""
    return write_atomic(path, lambda tmp: df.to_csv(tmp, index=False))


def read_csv_exact(path: str | Path, dtypes: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Read a CSV written by :func:`write_csv_atomic` with floats bit-exact. ``dtypes`` (column
    -> dtype name) restores the column types (bool, int, float); others stay text."""
    dtypes = dict(dtypes or {})
    floats = [c for c, t in dtypes.items() if t.startswith("float")]
    kwargs: dict[str, Any] = {"float_precision": "round_trip"} if _OLD_PANDAS else {}
    if dtypes:
        kwargs.update(keep_default_na=False, na_values={c: [""] for c in floats},
                      dtype={c: _read_dtype(t) for c, t in dtypes.items()})
    return pd.read_csv(path, **kwargs)


def _read_dtype(name: str) -> Any:
    if name == "bool" or name.startswith(("int", "uint", "float")):
        return name
    return str


class ProfileCache:
    """Finished profiles on disk, keyed by a hash of everything that determines them.

    ``key(**inputs)`` -> hex sha256; ``put(key, profile_df, shapes_df)``; ``get(key)`` ->
    ``(profile_df, shapes_df)`` or None. Frames come back with a fresh RangeIndex, floats
    bit-exact (inf and NaN included), bool and int columns with their dtype, others as text.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)

    @staticmethod
    def key(*, version: str, **inputs: Any) -> str:
        """Stable sha256 of the canonical JSON of ``inputs`` plus ``version`` (the solver's
        version string). Numbers are compared as floats (1 and 1.0 give one key); inf and NaN
        are allowed; key order does not matter. Typical inputs: v, k, sigma, aspect_ratio,
        f_step, f_start, modes, outer, branches, shapes_at."""
        return hashlib.sha256(canonical_json({**inputs, "version": version}).encode()).hexdigest()

    def _entry(self, key: str) -> Path:
        if not isinstance(key, str) or not _KEY.fullmatch(key):
            raise ValueError(f"cache key must be 64 lowercase hex digits, got {key!r}")
        return self.directory / key

    def get(self, key: str) -> tuple[pd.DataFrame, pd.DataFrame] | None:
        """The cached ``(profile_df, shapes_df)`` for ``key``, or None if there is none."""
        entry = self._entry(key)
        try:
            meta = json.loads((entry / "meta.json").read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        return tuple(_read_frame(entry / f"{name}.csv", meta["frames"][name])
                     for name in ("profile", "shapes"))

    def put(self, key: str, profile_df: pd.DataFrame, shapes_df: pd.DataFrame,
            inputs: Mapping[str, Any] | None = None) -> Path:
        """Store both frames under ``key`` atomically (``inputs``, if given, are recorded in
        ``meta.json`` for reference). Replaces an existing entry. Returns the entry directory."""
        entry = self._entry(key)
        self.directory.mkdir(parents=True, exist_ok=True)
        tmp = _temp_path(self.directory, key[:12], "")
        tmp.mkdir()
        try:
            meta = {"key": key, "inputs": None if inputs is None else json.loads(
                canonical_json(dict(inputs))), "frames": {}}
            for name, df in (("profile", profile_df), ("shapes", shapes_df)):
                meta["frames"][name] = _write_frame(tmp / f"{name}.csv", df)
            write_atomic(tmp / "meta.json", lambda p: p.write_text(json.dumps(meta, indent=1)))
            _install(tmp, entry)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        _fsync_dir(self.directory)
        return entry


def _install(tmp: Path, entry: Path) -> None:
    """Rename the finished directory ``tmp`` to ``entry``, replacing an old entry."""
    if entry.exists():
        old = _temp_path(entry.parent, entry.name[:12], ".old")
        os.replace(entry, old)
        os.replace(tmp, entry)
        shutil.rmtree(old, ignore_errors=True)
        return
    try:
        os.replace(tmp, entry)
    except OSError:
        if not (entry / "meta.json").exists():
            raise
        shutil.rmtree(tmp, ignore_errors=True)  # another process stored this key first


def _write_frame(path: Path, df: pd.DataFrame) -> dict[str, Any]:
    """Write ``df`` and return what :func:`_read_frame` needs to restore it."""
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"expected a pandas DataFrame, got {type(df).__name__}")
    columns = [str(c) for c in df.columns]
    if len(set(columns)) != len(columns):
        raise ValueError(f"column names must be unique strings, got {list(df.columns)!r}")
    write_csv_atomic(df, path)
    return {"columns": columns, "dtypes": {c: str(t) for c, t in zip(columns, df.dtypes,
                                                                     strict=True)}}


def _read_frame(path: Path, spec: Mapping[str, Any]) -> pd.DataFrame:
    if not spec["columns"]:
        return pd.DataFrame()
    return read_csv_exact(path, spec["dtypes"])[spec["columns"]]


def canonical_json(obj: Any) -> str:
    """Canonical JSON text of ``obj``: sorted keys, no spaces, every real number as a float
    (repr precision, -0.0 as 0.0), inf/-inf/NaN as the strings "inf", "-inf", "nan"."""
    return json.dumps(_canonical(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _canonical(obj: Any) -> Any:
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _canonical(obj.tolist())
    if isinstance(obj, numbers.Real):
        x = float(obj) + 0.0  # -0.0 -> 0.0
        return x if math.isfinite(x) else ("nan" if math.isnan(x) else repr(x))
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    raise TypeError(f"cannot make a cache key from {type(obj).__name__}: {obj!r}")
