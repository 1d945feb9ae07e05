"""The package's shape: modules talk through public names, the solver path does not load
matplotlib, functions stay short (docs/architecture.md)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("nlp", "bench")
#: Longest function body (lines after its docstring) in nlp/.
MAX_BODY = 60
#: Functions of nlp/ allowed a longer body, with the reason.
LONG_EXCEPTIONS: dict[str, str] = {
    "axisym._build": "the axisymmetric NLP, reshaped with the 3D geometry's own issue",
}
#: Private names still used across modules ("file: name" -> why).
PRIVATE_EXCEPTIONS: dict[str, str] = {}


def _sources(package: str) -> list[Path]:
    return sorted((ROOT / package).glob("*.py"))


def _local_modules() -> set[str]:
    return {p.stem for package in PACKAGES for p in _sources(package)} | set(PACKAGES)


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _imports(tree: ast.AST, path: Path) -> tuple[list[str], set[str]]:
    """Private names imported from local modules, and the names bound to local modules."""
    local = _local_modules()
    found, modules = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (
                node.level > 0 or (node.module or "").split(".")[0] in local):
            for alias in node.names:
                if _private(alias.name):
                    found.append(f"{path.name}:{node.lineno} from {node.module or '.'} "
                                 f"import {alias.name}")
                elif alias.name in local:        # `from . import geometry`
                    modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in local:
                    modules.add(alias.asname or alias.name.split(".")[0])
    return found, modules


def _underscore_imports(path: Path) -> list[str]:
    """Underscore names of another module of this project that ``path`` uses: ``from .x import
    _y``, ``from nlp.x import _y`` and ``x._y`` on a module object it imported."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found, modules = _imports(tree, path)
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        base = node.value
        while isinstance(base, ast.Attribute):
            base = base.value
        if isinstance(base, ast.Name) and base.id in modules:
            found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
    return found


@pytest.mark.parametrize("package", PACKAGES)
def test_no_private_names_across_modules(package):
    found = [hit for path in _sources(package) for hit in _underscore_imports(path)
             if not any(hit.startswith(key.split(": ")[0] + ":") and hit.endswith(
                 key.split(": ")[1]) for key in PRIVATE_EXCEPTIONS)]
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_the_check_sees_private_imports(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from .state import _kind\nfrom nlp.state import _layout\n"
                   "from . import geometry\nimport nlp.state\n"
                   "geometry._hidden(1)\nnlp.state._params()\n")
    found = _underscore_imports(bad)
    assert len(found) == 4, found


def test_solver_path_does_not_import_matplotlib():
    code = ("import sys, nlp.continuation, nlp.state, nlp.execute\n"
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_a_case_with_its_numerics_is_built_without_casadi():
    """The case holds the solver's Numerics; validating a case file must not load CasADi."""
    code = ("import sys, nlp.case\n"
            "case = nlp.case.load_case('cases/default.yaml')\n"
            "print(type(case.numerics).__name__, 'casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip() == "Numerics False", out.stderr


def test_no_solver_module_imports_matplotlib_even_lazily():
    """A function-level import escapes the run above until the function is called (a 3D
    solve once did: its inside test used matplotlib.path)."""
    for name in sorted(SOLVER_SIDE):
        tree = ast.parse((ROOT / "nlp" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            mods = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                    [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(m.split(".")[0] == "matplotlib" for m in mods), \
                f"nlp/{name}.py line {node.lineno} imports matplotlib"


def _body_length(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    body = fn.body
    if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)):
        body = body[1:]
    if not body:
        return 0
    return body[-1].end_lineno - body[0].lineno + 1


def test_functions_are_short():
    long = []
    for path in _sources("nlp"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{path.stem}.{node.name}"
                n = _body_length(node)
                if n > MAX_BODY and name not in LONG_EXCEPTIONS:
                    long.append(f"{name} ({path.name}:{node.lineno}): {n} lines")
    assert not long, f"functions over {MAX_BODY} lines:\n" + "\n".join(long)


def test_ruff_complexity_is_configured():
    text = (ROOT / "pyproject.toml").read_text()
    assert '"C90"' in text and "max-complexity = 10" in text


def test_one_owner_per_input_rule():
    """The grid and aspect-ratio rules live in nlp.validation; the profile, the particle, the
    ellipse and the case file all apply them (same messages)."""
    import math

    import nlp
    from nlp.free_shape import ellipse_shape

    for kw, bad in (("f_step", 0.3), ("f_start", 0.5)):
        with pytest.raises(ValueError, match=f"{kw} must be in"):
            nlp.energy_profile(nlp.Particle(0.8, 1.0), 1.0, **{kw: bad})
    for make in (lambda: nlp.Particle(None, math.inf, aspect_ratio=0.5),
                 lambda: ellipse_shape(0.5)):
        with pytest.raises(ValueError, match="aspect_ratio must be a finite number >= 1"):
            make()


#: Layers of nlp/ (docs/architecture.md): a module imports only from its layer or below. The
#: table side (phases, plots, figures) is its own column: it must not reach the solver side.
LAYERS = {
    1: {"fourier", "hessian", "geometry", "free_shape", "particle", "validation", "units",
        "style", "tables", "store", "lowest", "shapes3d", "stops", "numerics",
        "cost"},
    2: {"state", "axisym", "elastic3d", "ring3d"},
    3: {"stability", "onset"},
    4: {"continuation", "continuation3d", "families3d", "ring_branch3d"},
    5: {"case", "execute", "execute3d", "design"},
    6: {"pipeline", "cli", "__main__", "__init__"},
}
TABLE_SIDE = {"phases", "plots", "figures"}
SOLVER_SIDE = {"state", "axisym", "elastic3d", "ring3d", "ring_branch3d", "shapes3d",
               "continuation3d", "families3d", "stability",
               "onset", "continuation", "execute", "execute3d",
               "hessian"}


def _local_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            if node.module:
                out.add(node.module.split(".")[0])
            else:
                out.update(alias.name for alias in node.names)
    return out


def test_modules_import_only_downwards():
    rank = {mod: layer for layer, mods in LAYERS.items() for mod in mods}
    wrong = []
    for path in _sources("nlp"):
        mod, imported = path.stem, _local_imports(path)
        if mod in TABLE_SIDE:
            wrong += [f"{mod} -> {other}" for other in imported & SOLVER_SIDE]
            continue
        assert mod in rank, f"nlp/{path.name}: add it to a layer of LAYERS"
        wrong += [f"{mod} -> {other}" for other in imported
                  if other not in TABLE_SIDE and rank[other] > rank[mod]]
    assert not wrong, "imports upwards:\n" + "\n".join(wrong)
