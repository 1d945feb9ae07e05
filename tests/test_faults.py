"""Fault injection: a run is all-or-nothing (issue 12).

Limits before any work, one-line errors, a cache that verifies itself, output sets swapped in
at once with a manifest, and signals that stop a run (and its workers) within seconds. Tiny
cases throughout: a rigid circle (v = 1), 10-12 modes, f_step 0.1.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pandas as pd
import pytest
import yaml

from nlp import cli, execute, store
from nlp.case import (
    MAX_DEPTH,
    MAX_F_STEPS,
    MAX_GAMMAS,
    MAX_MODES,
    MAX_NODES,
    MAX_PROFILES,
    CaseError,
    load_case,
    parse_case,
)
from nlp.execute import run_sweep
from nlp.store import CacheWarning, OutputSet, ProfileCache, check_output_set

TINY = {
    "name": "tiny",
    "particle": {"reduced_area": 1.0, "stiffness_ratio": "rigid"},
    "membrane": {"tension": 1.0},
    "wrapping": {"f_step": 0.1},
    "numerics": {"modes": 10},
}


def write(tmp_path: Path, data: dict | str, name: str = "case.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def refusal(path: Path) -> tuple[str, float]:
    """The one-line message of ``load_case(path)`` and the seconds it took."""
    t0 = time.perf_counter()
    with pytest.raises(CaseError) as info:
        load_case(path)
    return one_line(str(info.value)), time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------
# Limits, checked before any work: one line naming the key and the limit, in well under a second


def tiny_with(**blocks: object) -> dict:
    data = json.loads(json.dumps(TINY))
    for key, value in blocks.items():
        if key != "particle" and isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return data


@pytest.mark.parametrize("blocks, key, limit", [
    ({"numerics": {"modes": 100000}}, "numerics.modes", f"[2, {MAX_MODES}]"),
    ({"numerics": {"modes": 10**400}}, "numerics.modes", f"[2, {MAX_MODES}]"),
    ({"wrapping": {"f_step": 1e-9}}, "wrapping.f_step", f"at most {MAX_F_STEPS} steps"),
    ({"wrapping": {"f_step": 1e-6}}, "wrapping.f_step", f"at most {MAX_F_STEPS} steps"),
    ({"wrapping": {"shapes_at": {"start": 0.1, "stop": 0.9, "num": 10**6}}},
     "wrapping.shapes_at.num", f"[1, {MAX_F_STEPS}]"),
    ({"membrane": {"tension": {"start": 1, "stop": 2, "num": 10**9}}}, "membrane.tension.num",
     f"[1, {MAX_PROFILES}]"),
    ({"phases": {"gamma": {"start": 0, "stop": 10, "num": 10**8}}}, "phases.gamma.num",
     f"[1, {MAX_GAMMAS}]"),
    ({"adhesion": {"start": 0, "stop": 10, "num": 10**8}}, "adhesion.num", f"[1, {MAX_GAMMAS}]"),
    ({"particle": {"reduced_area": [1.0, 0.99, 0.98, 0.97, 0.96, 0.95, 0.94, 0.93, 0.92, 0.91],
                   "stiffness_ratio": {"start": 1, "stop": 100, "num": 100}},
      "membrane": {"tension": {"start": 1, "stop": 2, "num": 100}}},
     "particle", f"at most {MAX_PROFILES} profiles"),
    ({"particle": {"shape": "ellipse", "aspect_ratio": 1e12, "stiffness_ratio": "rigid"}},
     "particle.aspect_ratio", "[1, 100]"),
    ({"membrane": {"tension": 1e-320}}, "membrane.tension", "[1e-06, 1e+06]"),
    ({"adhesion": 1e308}, "adhesion", "[0, 1e+06]"),
    ({"membrane": {"tension": 10**400}}, "membrane.tension", "[1e-06, 1e+06]"),
    ({"execution": {"workers": 10**9}}, "execution.workers", "[1, 256]"),
    ({"units": {"radius_nm": 40, "kappa_kBT": 20, "adhesion_kBT_per_nm2": 1e308}},
     "units.adhesion_kBT_per_nm2[0]", "gamma-bar"),
    ({"membrane": None, "units": {"radius_nm": 40, "kappa_kBT": 20,
                                  "tension_mN_per_m": 1e-320}},
     "units.tension_mN_per_m", "sigma-bar"),
    ({"units": {"radius_nm": 40, "kappa_kBT": 20, "ligand_density_per_um2": list(range(1, 201)),
                "bond_energy_kBT": list(range(1, 201))}},
     "units.ligand_density_per_um2", f"at most {MAX_GAMMAS}"),
])
def test_limits_fail_fast_with_one_line(tmp_path, blocks, key, limit):
    data = tiny_with(**blocks)
    if data.get("membrane") is None:
        data.pop("membrane")
    message, seconds = refusal(write(tmp_path, data))
    assert f": {key}: " in message and limit in message, message
    assert len(message) < 300 and seconds < 1.0


def yaml_alias_bomb(where: str) -> str:
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    body = {"name": "x", "description": "d", **{k: v for k, v in TINY.items() if k != "name"}}
    text = yaml.safe_dump(body).replace(f"{where}: ", f"{where}: *a8 #", 1)
    return "\n".join(lines) + "\n" + text


@pytest.mark.parametrize("text, words", [
    (yaml_alias_bomb("name"), ["aliases expanded", str(MAX_NODES)]),
    (yaml_alias_bomb("description"), ["aliases expanded", str(MAX_NODES)]),
    ("name: x\ndescription: " + "[" * 5000 + "]" * 5000 + "\n", [f"deeper than {MAX_DEPTH}"]),
    ("name: x\ndescription: " + "{a: " * 100 + "1" + "}" * 100 + "\n", [f"{MAX_DEPTH} levels"]),
    ("name: " + "9" * 5000 + "\n", ["<document>", "unreadable value"]),
    ("name: x\n" + "#" * 1_000_001 + "\n", ["file too large"]),
])
def test_hostile_yaml_is_refused_fast(tmp_path, text, words):
    message, seconds = refusal(write(tmp_path, text))
    assert all(w in message for w in words), message
    assert len(message) < 300 and seconds < 1.0


def test_alias_bomb_in_an_echoed_value_is_cut(tmp_path):
    """An alias structure below the limit as a bad value: the echo is at most 80 characters."""
    bomb = ("[&c [&b [&a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]" + ", *a" * 9 + "]" + ", *b" * 9 + "]"
            + ", *c" * 9 + "]")
    text = yaml.safe_dump(TINY).replace("name: tiny", "name: " + bomb)
    message, _ = refusal(write(tmp_path, text))
    got = message.split("(got ", 1)[1].split("; allowed")[0]
    assert ": name: " in message and len(got) <= 80


def test_fifo_and_folder_as_case_are_refused(tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    message, seconds = refusal(fifo)
    assert "FIFO" in message and str(fifo) in message and seconds < 1.0
    message, _ = refusal(tmp_path)
    assert "folder" in message


def test_cli_refuses_huge_modes_in_under_a_second(tmp_path, capsys):
    for blocks in ({"numerics": {"modes": 100000}}, {"wrapping": {"f_step": 1e-9}},
                   {"membrane": {"tension": {"start": 1, "stop": 2, "num": 10**9}}}):
        path = write(tmp_path, tiny_with(**blocks))
        t0 = time.perf_counter()
        assert cli.main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
        assert time.perf_counter() - t0 < 1.0
        line = one_line(capsys.readouterr().err)
        assert str(path) in line and "allowed" in line
    assert not (tmp_path / "o").exists()


def test_workers_that_would_exhaust_memory_are_refused(tmp_path, capsys):
    data = tiny_with(numerics={"modes": MAX_MODES},
                     membrane={"tension": {"start": 1, "stop": 2, "num": 200}})
    workers = int(0.8 * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
                  / (execute.memory_estimate_mb(MAX_MODES) * 2**20)) + 1
    if workers > 200:
        pytest.skip("a machine with more memory than 200 workers at the largest modes need")
    t0 = time.perf_counter()
    assert cli.main(["run", str(write(tmp_path, data)), "--out", str(tmp_path / "o"),
                     "--quiet", "--workers", str(workers)]) == 2
    assert time.perf_counter() - t0 < 5.0
    line = one_line(capsys.readouterr().err)
    assert "execution.workers" in line and "GB" in line and "fewer --workers" in line


def test_python_api_refuses_huge_modes():
    from nlp.validation import check_modes

    with pytest.raises(ValueError, match=f"modes must be an integer in \\[2, {MAX_MODES}\\]"):
        check_modes(100000)


def test_yaml_word_no_is_reported_as_written(tmp_path):
    message, _ = refusal(write(tmp_path, yaml.safe_dump(TINY).replace("modes: 10", "modes: no")))
    assert "(got 'no';" in message


def test_repeated_sweep_values_are_computed_once():
    case = parse_case(tiny_with(particle={"reduced_area": [1.0, 1], "stiffness_ratio":
                                          ["rigid", "inf", ".inf"]},
                                membrane={"tension": [1.0, 1]}))
    assert len(case.sweep()) == 1


# ---------------------------------------------------------------------------------------------
# The cache proves itself


@pytest.fixture(autouse=True)
def pinned_solver_version(monkeypatch):
    """Cache keys independent of edits to the solver's sources while the tests run."""
    monkeypatch.setattr(execute, "solver_version", lambda: "pinned-for-the-test")


@pytest.fixture(scope="module")
def tiny_result():
    case = parse_case(TINY)
    (res,) = run_sweep(case, None)
    return case, res


def cached_entry(tmp_path, tiny_result) -> tuple[ProfileCache, str, Path]:
    case, res = tiny_result
    cache = ProfileCache(tmp_path / ".cache")
    inputs = case.cache_inputs(case.sweep()[0])
    key = cache.key(version=execute.solver_version(), **inputs)
    cache.put(key, res.table, res.shapes, inputs=inputs)
    return cache, key, cache.directory / key


def truncate(entry: Path) -> None:
    lines = (entry / "profile.csv").read_text().splitlines(keepends=True)
    (entry / "profile.csv").write_text("".join(lines[:-2]))  # at a line boundary


def edit_value(entry: Path) -> None:
    text = (entry / "profile.csv").read_text()
    head, first, rest = text.split("\n", 2)
    cells = first.split(",")
    cells[3] = "0.5"  # another f
    (entry / "profile.csv").write_text("\n".join([head, ",".join(cells), rest]))


def drop_meta_column(entry: Path) -> None:
    meta = json.loads((entry / "meta.json").read_text())
    meta["frames"]["profile"]["columns"].remove("dE_el")
    (entry / "meta.json").write_text(json.dumps(meta))


@pytest.mark.parametrize("damage, why", [
    (truncate, "checksum"),
    (edit_value, "checksum"),
    (drop_meta_column, "meta.json checksum"),
    (lambda e: (e / "meta.json").write_text("{}"), "format"),
    (lambda e: (e / "meta.json").write_text("[]"), "list"),
    (lambda e: (e / "meta.json").write_text("null"), "NoneType"),
    (lambda e: (e / "meta.json").write_text('{"frames": '), "not JSON"),
    (lambda e: (e / "profile.csv").unlink(), "profile.csv missing"),
    (lambda e: (e / "meta.json").unlink(), "meta.json missing"),
    (lambda e: (shutil.rmtree(e), e.write_text("x")), "not a folder"),
])
def test_bad_entry_is_refused_with_one_warning(tmp_path, tiny_result, damage, why):
    case, _ = tiny_result
    cache, key, entry = cached_entry(tmp_path, tiny_result)
    assert cache.get(key, inputs=case.cache_inputs(case.sweep()[0])) is not None
    damage(entry)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        assert cache.get(key, inputs=case.cache_inputs(case.sweep()[0])) is None
    messages = [str(w.message) for w in seen]
    assert len(messages) == 1 and "\n" not in messages[0], messages
    assert str(entry) in messages[0] and why in messages[0], messages[0]
    assert issubclass(seen[0].category, CacheWarning)


@pytest.mark.parametrize("damage", [truncate, drop_meta_column])
def test_bad_entry_is_recomputed_and_replaced(tmp_path, tiny_result, damage):
    case, res = tiny_result
    cache, key, entry = cached_entry(tmp_path, tiny_result)
    damage(entry)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        (again,) = run_sweep(case, tmp_path / ".cache")
    messages = [str(w.message) for w in seen if issubclass(w.category, CacheWarning)]
    assert len(messages) == 1 and "\n" not in messages[0], messages
    assert str(entry) in messages[0]
    assert not again.cached
    cols = [c for c in res.table.columns if c != "solve_s"]
    pd.testing.assert_frame_equal(again.table[cols], res.table[cols])
    (third,) = run_sweep(case, tmp_path / ".cache")  # the recomputed entry replaced the bad one
    assert third.cached


def test_swapped_entries_are_not_used(tmp_path, tiny_result):
    case, res = tiny_result
    cache, key, entry = cached_entry(tmp_path, tiny_result)
    other = cache.key(version="x", **case.cache_inputs(case.sweep()[0]))
    cache.put(other, res.table.iloc[:0], res.shapes.iloc[:0], inputs={"k": 1.0})
    swap = tmp_path / "swap"
    os.replace(entry, swap)
    os.replace(cache.directory / other, entry)
    os.replace(swap, cache.directory / other)
    with pytest.warns(CacheWarning, match="swapped"):
        assert cache.get(key) is None
    with pytest.warns(CacheWarning, match="inputs differ"):  # same key, other inputs recorded
        cache.put(key, res.table, res.shapes, inputs={"k": 1.0})
        assert cache.get(key, inputs=case.cache_inputs(case.sweep()[0])) is None


# the CacheWarning is the behaviour tested: shown (as the CLI's one line), not raised by -W error
@pytest.mark.filterwarnings("default::nlp.store.CacheWarning")
def test_cache_folder_being_a_file(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".cache").write_text("not a folder")
    assert cli.main(["run", str(write(tmp_path, TINY)), "--out", str(out), "--quiet",
                     "--workers", "1", "--no-figures"]) == 0
    line = one_line(capsys.readouterr().err)
    assert "warning" in line and str(out / ".cache") in line
    assert (out / ".cache").read_text() == "not a folder" and (out / "profiles.csv").exists()


def test_concurrent_put_and_get_of_one_key(tmp_path, tiny_result):
    """Two processes replacing one entry 20 times each while another reads it: no errors, every
    read is complete."""
    cache, key, _ = cached_entry(tmp_path, tiny_result)
    script = f"""
import sys, warnings
warnings.simplefilter("error")
from nlp.store import ProfileCache
cache = ProfileCache({str(cache.directory)!r})
profile, shapes = cache.get({key!r})
for i in range(20):
    if sys.argv[1] == "put":
        cache.put({key!r}, profile, shapes)
    else:
        got = cache.get({key!r})
        assert got is not None and len(got[0]) == len(profile), i
print("ok")
"""
    procs = [subprocess.Popen([sys.executable, "-c", script, role], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for role in ("put", "put", "get")]
    for proc in procs:
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0 and out.strip() == "ok", err[-2000:]
    assert sorted(p.name for p in cache.directory.iterdir()) == [key]


# ---------------------------------------------------------------------------------------------
# Output sets


def run(tmp_path: Path, out: Path, data: dict, *extra: str) -> int:
    return cli.main(["run", str(write(tmp_path, data)), "--out", str(out), "--quiet",
                     "--workers", "1", *extra])


def snapshot(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()
            and not p.name.startswith(".")}


def test_a_later_run_replaces_the_whole_set(tmp_path):
    out = tmp_path / "out"
    first = tiny_with(adhesion=[4.0], phases={"gamma": [2.0, 6.0]})
    assert run(tmp_path, out, first) == 0
    assert {"energy.csv", "phases.csv", "energy.png", "profiles.png"} <= set(snapshot(out))
    assert check_output_set(out) == []
    assert run(tmp_path, out, tiny_with(membrane={"tension": 2.0}), "--no-figures") == 0
    files = set(snapshot(out))
    assert not files & {"energy.csv", "phases.csv"} and not [f for f in files
                                                             if f.endswith(".png")]
    manifest = store.read_manifest(out)
    assert set(manifest["files"]) == files - {"manifest.json"}
    assert manifest["inputs"]["case"]["tensions"] == [2.0]
    for name in files:
        if name.endswith(".csv") and name != "manifest.json":
            df = pd.read_csv(out / name)
            if "sigma" in df and len(df):
                assert set(df["sigma"]) == {2.0}, name
    assert check_output_set(out) == []


@pytest.mark.parametrize("where", ["tables", "figures"])
def test_interrupt_while_writing_keeps_the_previous_set(tmp_path, monkeypatch, capsys, where):
    from nlp import pipeline

    out = tmp_path / "out"
    assert run(tmp_path, out, TINY, "--no-figures") == 0
    before = snapshot(out)
    if where == "tables":
        real, calls = pipeline.write_csv_atomic, []

        def csv_then_stop(df, path, **kwargs):
            calls.append(path)
            if len(calls) == 3:
                raise KeyboardInterrupt
            return real(df, path, **kwargs)

        monkeypatch.setattr(pipeline, "write_csv_atomic", csv_then_stop)
    else:
        def stop(*args, **kwargs):
            raise KeyboardInterrupt

        monkeypatch.setattr(pipeline.figures, "draw_figures", stop)
    assert run(tmp_path, out, tiny_with(membrane={"tension": 2.0})) == 130
    assert "interrupted" in one_line(capsys.readouterr().err)
    assert snapshot(out) == before and check_output_set(out) == []
    assert not [p for p in out.iterdir() if ".tmp" in p.name]  # no staging folder left


def test_signal_during_the_swap_is_held_until_the_set_is_complete(tmp_path, monkeypatch):
    out = tmp_path / "out"
    real, calls = os.replace, []
    # Python's own Ctrl-C handler, whatever an earlier test in this process left installed
    # (a fresh-clone run once saw no KeyboardInterrupt here after the whole suite)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    def replace_and_signal(a, b):
        calls.append(b)
        if len(calls) == 1:
            signal.raise_signal(signal.SIGINT)
        return real(a, b)

    with pytest.raises(KeyboardInterrupt):
        with OutputSet(out, {"run": 1}) as staged:
            written = {n: staged.folder / n for n in ("a.csv", "b.csv", "c.png")}
            for path in written.values():
                path.write_text(path.name)
            monkeypatch.setattr(store.os, "replace", replace_and_signal)
            staged.commit(written)
    monkeypatch.undo()
    if previous is not None:                # None: a handler not set from Python
        signal.signal(signal.SIGINT, previous)
    assert check_output_set(out) == [] and set(snapshot(out)) == {"a.csv", "b.csv", "c.png",
                                                                   "manifest.json"}


def test_kill_9_inside_the_swap_is_detected_and_repaired(tmp_path):
    """SIGKILL between two renames of the swap: no manifest, so readers see an incomplete set;
    the next run cleans the dead run's staging folder and writes a complete set."""
    out = tmp_path / "out"
    script = f"""
import os, signal
from nlp import store
out = {str(out)!r}
with store.OutputSet(out, {{"run": 1}}) as staged:
    for n in ("a.csv", "b.csv"):
        open(os.path.join(staged.folder, n), "w").write("old " + n)
    staged.commit({{n: staged.folder / n for n in ("a.csv", "b.csv")}})
real = os.replace
def replace_then_die(a, b):
    real(a, b)
    os.kill(os.getpid(), signal.SIGKILL)
with store.OutputSet(out, {{"run": 2}}) as staged:
    for n in ("a.csv", "b.csv"):
        open(os.path.join(staged.folder, n), "w").write("new " + n)
    os.replace = replace_then_die
    staged.commit({{n: staged.folder / n for n in ("a.csv", "b.csv")}})
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert {(out / n).read_text() for n in ("a.csv", "b.csv")} == {"new a.csv", "old b.csv"}
    assert "manifest.json" in check_output_set(out)[0]  # a mixed set is never taken as complete
    with pytest.warns(CacheWarning, match="does not hold one complete set"), \
            OutputSet(out, {"run": 3}) as staged:
        (staged.folder / "a.csv").write_text("run 3")
        staged.commit({"a": staged.folder / "a.csv"})
    assert check_output_set(out) == [] and sorted(os.listdir(out)) == ["a.csv", "b.csv",
                                                                       "manifest.json"]
    assert store.read_manifest(out)["not_of_this_run"] == ["b.csv"]


def test_manifest_detects_changes_and_records_redrawn_files(tmp_path):
    out = tmp_path / "out"
    with OutputSet(out, {"case": "x"}) as staged:
        for name in ("a.csv", "b.png"):
            (staged.folder / name).write_text(name)
        staged.commit({n: staged.folder / n for n in ("a.csv", "b.png")})
    assert check_output_set(out) == []
    (out / "b.png").write_text("redrawn")
    (problem,) = check_output_set(out)
    assert str(out / "b.png") in problem and "differs" in problem
    (out / "b.pdf").write_text("new format")
    store.update_manifest(out, {"b.png": out / "b.png", "b.pdf": out / "b.pdf"})
    assert check_output_set(out) == [] and set(store.read_manifest(out)["files"]) == {
        "a.csv", "b.png", "b.pdf"}
    (out / "a.csv").unlink()
    assert "a.csv" in check_output_set(out)[0]
    (out / "manifest.json").unlink()
    assert "manifest.json" in check_output_set(out)[0]


def test_stale_temporary_files_are_cleaned(tmp_path):
    out = tmp_path / "out"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    (out / ".cache").mkdir(parents=True)
    stale = [out / f".staging.{dead}-0123456789ab.tmp", out / f".profiles.csv.{dead}-"
             "0123456789ab.tmp.csv", out / ".cache" / f".0123456789ab.{dead}-0123456789ab.tmp",
             out / ".old.csv.0123456789ab.tmp.csv"]  # an old-style name, an hour old
    for path in stale:
        (path.mkdir() if path.suffix == ".tmp" else path.write_text("half"))
    os.utime(stale[-1], (time.time() - 7200,) * 2)
    live = out / f".shapes.csv.{os.getpid()}-0123456789ab.tmp.csv"
    live.write_text("being written")
    assert run(tmp_path, out, TINY, "--no-figures") == 0
    assert not any(p.exists() for p in stale) and live.exists()


# ---------------------------------------------------------------------------------------------
# File-system failures: one line naming the path, exit status 1 (bad input: 2)


def test_output_folder_failures_are_one_line(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    bad = [(tmp_path / "afile", "not a folder"), (Path("/sys/nlp-test-out"), "not permitted"),
           (Path("/proc/self/nlp-test-out"), "")]
    for out, words in bad:
        assert run(tmp_path, out, TINY) == 1
        line = one_line(capsys.readouterr().err)
        assert str(out) in line and words in line, line
    out = tmp_path / "out"
    (out / "profiles.csv").mkdir(parents=True)
    assert run(tmp_path, out, TINY) == 1
    line = one_line(capsys.readouterr().err)
    assert str(out / "profiles.csv") in line and "folder" in line
    assert set(os.listdir(out)) <= {"profiles.csv", ".cache"}
    assert not (out / "manifest.json").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_output_folder(tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        assert run(tmp_path, out, TINY) == 1
        assert str(out) in one_line(capsys.readouterr().err)
    finally:
        out.chmod(0o755)


def test_empty_out_is_refused(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "nlp", "run", str(write(tmp_path, TINY)),
                           "--out", ""], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    assert proc.returncode == 2 and "--out" in proc.stderr and "empty" in proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["case.yaml"]


# ---------------------------------------------------------------------------------------------
# Signals: one Ctrl-C or SIGTERM stops the run in seconds; no process of the run is left

SLOW = {**TINY, "name": "slow", "membrane": {"tension": {"start": 0.5, "stop": 3.0, "num": 40}},
        "numerics": {"modes": 12}}


def session(sid: int) -> list[int]:
    """Live processes of the session ``sid`` (the run and everything it started)."""
    pids = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                fields = Path(f"/proc/{name}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":
                pids.append(int(name))
    return pids


def solving(pid: int) -> bool:
    try:
        return "casadi" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def start_run(tmp_path: Path, workers: int, solving_first: bool = True,
              ) -> tuple[subprocess.Popen, Path]:
    """A run of SLOW, returned once its workers are inside the solver (``solving_first``) or
    as soon as they exist."""
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "nlp", "run", str(write(tmp_path, SLOW)), "--out", str(out),
         "--workers", str(workers), "--no-figures", "--quiet"],
        start_new_session=True, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:  # until every worker is inside the solver
        kids = [p for p in session(proc.pid) if p != proc.pid]
        busy = [p for p in kids if solving(p)]
        if not solving_first and workers > 1 and len(kids) > workers:  # + resource tracker
            return proc, out
        if (workers == 1 and solving(proc.pid)) or (workers > 1 and len(busy) >= workers):
            time.sleep(0.5)
            return proc, out
        time.sleep(0.1)
    proc.kill()
    pytest.fail("the run did not start")


def assert_cache_intact(out: Path) -> None:
    cache = ProfileCache(out / ".cache")
    entries = [p.name for p in (out / ".cache").iterdir() if not p.name.startswith(".")] \
        if (out / ".cache").is_dir() else []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for key in entries:
            assert cache.get(key) is not None


@pytest.mark.parametrize("workers, signum, target, status", [
    (2, signal.SIGINT, "group", 130),    # Ctrl-C in a terminal: the whole process group
    (2, signal.SIGTERM, "parent", 143),  # workers still starting
    (1, signal.SIGINT, "group", 130),    # inside a CasADi solve, which swallows the exception
])
def test_signal_stops_the_run(tmp_path, workers, signum, target, status):
    proc, out = start_run(tmp_path, workers, solving_first=signum == signal.SIGINT)
    before = session(proc.pid)
    assert len(before) >= 1 + (workers if workers > 1 else 0)
    t0 = time.monotonic()
    if target == "group":
        os.killpg(proc.pid, signum)
    else:
        os.kill(proc.pid, signum)
    try:
        _, err = proc.communicate(timeout=10)
    finally:
        if session(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    seconds = time.monotonic() - t0
    time.sleep(0.2)
    assert proc.returncode == status and seconds < 5.0, (proc.returncode, seconds, err)
    assert session(proc.pid) == []
    assert ("terminated" if signum == signal.SIGTERM else "interrupted") in err
    assert not (out / "profiles.csv").exists()
    assert_cache_intact(out)


def test_keyboard_interrupt_wrapped_in_a_system_error_is_an_interrupt(tmp_path, capsys):
    """CasADi can turn a KeyboardInterrupt into SystemError(...) from KeyboardInterrupt."""
    def call():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("returned a result with an exception set") from exc

    args = cli._parser().parse_args(["run", str(write(tmp_path, TINY))])
    assert cli._guarded(args, call) == (None, 130)
    assert "interrupted" in one_line(capsys.readouterr().err)
    with pytest.raises(SystemError):  # other SystemErrors are bugs: not hidden
        cli._guarded(args, lambda: (_ for _ in ()).throw(SystemError("bug")))


def test_workers_die_with_a_killed_parent(tmp_path):
    proc, _ = start_run(tmp_path, 2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=5)     # reaps it and closes its stderr pipe
    deadline = time.monotonic() + 5
    while session(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert session(proc.pid) == []


@pytest.mark.slow
def test_sigterm_while_figures_are_drawn_in_processes(tmp_path):
    """The figure pool's processes (multiprocessing children of the run) are killed too."""
    data = {**TINY, "membrane": {"tension": [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]},
            "adhesion": [4.0], "phases": {"gamma": [2.0, 6.0]}}
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "nlp", "run", str(write(tmp_path, data)), "--out", str(out),
         "--workers", "2", "--quiet"], start_new_session=True, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.monotonic() + 120
    while not list(out.glob(".staging*/profiles.csv")) and time.monotonic() < deadline:
        time.sleep(0.05)
    while len(session(proc.pid)) < 4 and time.monotonic() < deadline:  # + resource tracker
        time.sleep(0.05)
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    finally:
        time.sleep(0.3)
        left = session(proc.pid)
        if left:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 143 and left == []
    assert not (out / "manifest.json").exists()
