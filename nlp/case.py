"""The YAML case file: its schema, its validation, and the sweep of (v, k, sigma-bar) it expands to.

Everything is checked before any solve. A bad case raises :class:`CaseError` with a one-line
message ``<file>: <key.path>: <problem> (got <value>; allowed: <what>)``, e.g.::

    x.yaml: particle.reduced_area: out of range (got 1.5; allowed: a number in (0, 1], or null ...)
    x.yaml: membrane.colour: unknown key (got 'red'; allowed: tension)

List-valued entries accept a scalar, a list, or a range ``{start, stop, num}`` (linspace) or
``{start, stop, num, spacing: log}`` (geomspace); repeated values are kept once. See
``cases/example.yaml`` for every key.

Sizes are bounded before any work (``MAX_*`` below, listed in ``cases/example.yaml``): modes,
continuation steps, sweep and gamma-bar grids, list and range lengths, aspect ratios, the case
file itself (a regular file, its size, its nesting, its values with YAML aliases expanded), and
every value echoed in a message (at most 80 characters). YAML 1.2 booleans: ``yes``/``no``/
``on``/``off`` are words.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import reprlib
import stat
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

from .families3d import CANDIDATES, LOWEST
from .numerics import Numerics
from .units import PhysicalUnits, UnitsError
from .validation import (
    F_START_MAX,
    F_STEP_MAX,
    IPOPT_SETTABLE,
    MAX_MODES,
    check_aspect_ratio,
    check_f_start,
    check_f_step,
    check_ipopt,
    check_reduced_area,
    check_stiffness_ratio,
    check_tension,
    check_wrapping_degree,
    ipopt_allowed,
)

DOCUMENT = "<document>"  # key path of errors about the file as a whole

# Limits, checked before any work (sized for a 2-core / 24 GB machine; cases/example.yaml
# lists them). Measured for one elastic profile: a worker needs about 120 MB + 0.45 kB * M^2
# at M modes (0.13 GB at 80, 0.31 GB at 640) and one solve takes 0.1 s at 80, ~7 s at 640
# modes (~M^3): time, not memory, bounds the modes. A run's solves number about
# profiles x (1 - f_start) / f_step.
MAX_FILE_BYTES = 1_000_000      #: size of a case file
MAX_DEPTH = 32                  #: nesting of mappings and lists (aliases expanded)
MAX_NODES = 1_000_000           #: YAML values, aliases expanded (an "alias bomb" is refused)
MAX_VALUES = 100_000            #: values in one list or range (``num``)
MAX_F_STEPS = 5000              #: continuation steps (1 - f_start) / f_step, and shapes_at values
MAX_PROFILES = 5000             #: profiles in the sweep (v x k x sigma-bar)
MAX_GAMMAS = 20_000             #: gamma-bar values in adhesion and in phases.gamma, each
MAX_ASPECT_RATIO = 100.0        #: ellipse axis ratio q
SIGMA_BAR_LIMITS = (1e-6, 1e6)  #: reduced tension sigma-bar
MAX_GAMMA_BAR = 1e6             #: reduced adhesion gamma-bar
MAX_WORKERS = 256               #: execution.workers
_MISSING: Any = object()
_NAME = re.compile(r"[A-Za-z0-9_.-]+")

_TOP = ("name", "description", "geometry", "particle", "membrane", "adhesion", "wrapping",
        "numerics", "phases", "units", "execution", "design")
GEOMETRIES = ("planar", "axisymmetric")
_PARTICLE3D = ("shape", "aspect_ratio", "stiffness_ratio", "reduced_volume", "family")
#: Aspect ratios q of an axisymmetric spheroid (q > 1 prolate tip first, q < 1 oblate face first).
ASPECT_RATIO_3D = (0.1, 10.0)
#: Largest finite stiffness ratio k of an axisymmetric elastic vesicle (nlp.elastic3d.MAX_K).
MAX_STIFFNESS_3D = 1e6
#: Default Fourier modes per geometry (numerics.modes not given).
DEFAULT_MODES = {"planar": 80, "axisymmetric": 40}
_PARTICLE = ("reduced_area", "stiffness_ratio", "shape", "aspect_ratio")
_WRAPPING = ("f_step", "f_start", "shapes_at", "branches")
_NUMERICS = ("modes", "outer", "ipopt")
_UNITS = ("radius_nm", "kappa_kBT", "temperature_K", "tension_mN_per_m", "adhesion_kBT_per_nm2",
          "ligand_density_per_um2", "bond_energy_kBT")
_UNITS_LISTS = ("tension_mN_per_m", "adhesion_kBT_per_nm2", "ligand_density_per_um2",
                "bond_energy_kBT")
_UNITS_ADHESION = ("adhesion_kBT_per_nm2", "ligand_density_per_um2", "bond_energy_kBT")
_RANGE = ("start", "stop", "num", "spacing")


class CaseError(ValueError):
    """An invalid case file; the message is one line: ``<file>: <key.path>: <problem> (...)``."""


# ---------------------------------------------------------------------------------------------
# The parsed case


@dataclass(frozen=True)
class SweepPoint:
    """One elastic profile to compute: reduced area v (None: no area constraint), stiffness
    ratio k (math.inf: rigid), reduced tension sigma-bar, and the ellipse aspect ratio (None for
    free shapes)."""

    v: float | None
    k: float
    sigma: float
    aspect_ratio: float | None = None
    #: ``planar`` (the 2D model) or ``axisymmetric`` (nlp/axisym.py)
    geometry: str = "planar"
    #: axisymmetric vesicles: the free-shape family (``prolate`` | ``oblate``, or ``lowest``:
    #: the lowest state over the families, nlp/families3d.py); None for spheroids (then
    #: ``aspect_ratio`` is q, ``v`` the reduced volume) and planar points
    family: str | None = None

    @property
    def shape(self) -> str:
        """The shape of a planar point: ``ellipse`` (it has an aspect ratio) or ``free``."""
        return "free" if self.aspect_ratio is None else "ellipse"


@dataclass(frozen=True)
class ParticleBlock:
    """One ``particle:`` block: its shape and the values it sweeps (v outer, then k). Planar
    ellipses and axisymmetric spheroids and vesicles have ``aspect_ratios`` aligned with
    ``reduced_areas``; axisymmetric blocks ``families`` too (None for spheroids)."""

    shape: str
    reduced_areas: tuple[float | None, ...]
    stiffness_ratios: tuple[float, ...]
    aspect_ratios: tuple[float, ...] = ()
    families: tuple[str | None, ...] = ()

    def points(self, tensions: tuple[float, ...], geometry: str = "planar") -> list[SweepPoint]:
        """The block's (v[, q], k, sigma-bar) points, in that order of nesting."""
        vs, ks = self.reduced_areas, self.stiffness_ratios
        if geometry == "axisymmetric":
            return [SweepPoint(v, k, s, q, geometry, fam)
                    for v, q, fam in zip(vs, self.aspect_ratios, self.families, strict=True)
                    for k in ks for s in tensions]
        pairs = zip(vs, self.aspect_ratios, strict=True) if self.shape == "ellipse" \
            else ((v, None) for v in vs)
        return [SweepPoint(v, k, s, q) for v, q in pairs for k in ks for s in tensions]


@dataclass(frozen=True)
class DesignSpec:
    """The ``design:`` block: the v interval [v_start, v_stop] searched (0 < v_start < v_stop
    <= 1), the bisection tolerance in v (> 0) and the number of coarse v points (>= 2)."""

    v_start: float = 0.5
    v_stop: float = 1.0
    tolerance: float = 0.005
    grid: int = 6

    def grid_points(self) -> tuple[float, ...]:
        """The coarse v grid: ``grid`` evenly spaced values from v_start to v_stop."""
        return tuple(float(x) for x in np.linspace(self.v_start, self.v_stop, self.grid))


@dataclass(frozen=True)
class Wrapping:
    """The ``wrapping:`` block: the f grid from ``f_start`` in steps of ``f_step`` (f: the
    wrapped fraction of the contour, planar, or of the area, axisymmetric), the f values whose
    shapes are written (``shapes_at``) and the planar branches followed (``auto`` |
    ``symmetric``)."""

    f_step: float = 0.01
    f_start: float = 0.01
    shapes_at: tuple[float, ...] = ()
    branches: str = "auto"


@dataclass(frozen=True)
class Outputs:
    """What a run makes of its profiles besides the profile tables: energy curves at the
    gamma-bar values ``adhesion`` (``adhesion:``) and phase maps on the gamma-bar grid
    ``phase_gammas`` (``phases.gamma``; empty: no phase map)."""

    adhesion: tuple[float, ...] = ()
    phase_gammas: tuple[float, ...] = ()


@dataclass(frozen=True)
class Execution:
    """The ``execution:`` block: worker processes (None: not given; the CLI then uses every
    core) and a Dask scheduler address (None: local processes)."""

    workers: int | None = None
    scheduler: str | None = None


@dataclass(frozen=True)
class Case:
    """A validated case, made of the library's own objects, one per block of the case file.
    Reduced units throughout (docs/model.md §1).

    Attributes:
        name, description: the case's name (its output folder) and one line about it.
        particles: the ``particle:`` blocks, in the file's order (a list gives several).
        tensions: sigma-bar values (``membrane.tension``).
        wrapping: the f grid and what is followed along it (:class:`Wrapping`).
        numerics: the discretisation (:class:`nlp.numerics.Numerics`; axisymmetric points
            use its ``modes`` only).
        outputs: energy-curve and phase-map gamma-bar values (:class:`Outputs`).
        execution: where the profiles are computed (:class:`Execution`).
        geometry: ``planar`` (the 2D model) or ``axisymmetric`` (particles of revolution).
        units: the physical inputs of a ``units:`` block, else None.
        design: the ``design:`` block, if any (then the one particle block's v values are its
            coarse grid, with exactly one k, sigma-bar and gamma-bar).
        path: the case file, if any.
    """

    name: str
    particles: tuple[ParticleBlock, ...]
    tensions: tuple[float, ...]
    wrapping: Wrapping
    numerics: Numerics
    outputs: Outputs = Outputs()
    execution: Execution = Execution()
    geometry: str = "planar"
    description: str = ""
    units: PhysicalUnits | None = None
    design: DesignSpec | None = None
    path: Path | None = field(default=None, compare=False)

    @property
    def output_dir(self) -> Path:
        """Default output directory, ``results/<name>`` (relative to the working directory)."""
        return Path("results") / self.name

    def sweep(self) -> list[SweepPoint]:
        """Every (v, k, sigma-bar[, aspect ratio]) point: per particle block, v (or aspect
        ratio) outer, then k, then sigma-bar, each in the order of the case file."""
        points = [p for block in self.particles
                  for p in block.points(self.tensions, self.geometry)]
        return list(dict.fromkeys(points))  # a point given twice is computed once

    def cache_inputs(self, point: SweepPoint) -> dict[str, Any]:
        """The inputs that determine ``point``'s profile, for ``ProfileCache.key(**inputs)``:
        the point, the wrapping block and the numerics a case can set (modes; planar: outer
        and Ipopt options, these only when set, so that keys made before they could be set
        stay valid)."""
        w, n = self.wrapping, self.numerics
        grid = {"f_step": w.f_step, "f_start": w.f_start, "shapes_at": list(w.shapes_at)}
        if point.geometry == "axisymmetric":
            return {"geometry": point.geometry, "v": point.v, "k": point.k,
                    "sigma": point.sigma, "aspect_ratio": point.aspect_ratio,
                    "family": point.family, "modes": n.modes, **grid}
        numerics: dict[str, Any] = {"modes": n.modes, "outer": n.outer}
        if n.ipopt:
            numerics["ipopt"] = dict(n.ipopt)
        return {"v": point.v, "k": point.k, "sigma": point.sigma,
                "aspect_ratio": point.aspect_ratio, "shape": point.shape, **numerics,
                "branches": w.branches, **grid}

    def physical_columns(self, sigma: float, gamma: float | None = None) -> dict[str, float]:
        """Physical-unit columns for a table row at reduced tension ``sigma`` (and adhesion
        ``gamma``): ``sigma_mN_per_m`` (mN/m), ``temperature_K`` (K) and, if ``gamma`` is
        given, ``gamma_kBT_per_nm2`` (k_BT/nm^2). Empty if the case has no ``units:`` block."""
        if self.units is None:
            return {}
        cols = {"sigma_mN_per_m": self.units.tension_of(sigma),
                "temperature_K": self.units.temperature_K}
        if gamma is not None:
            cols["gamma_kBT_per_nm2"] = self.units.adhesion_of(gamma)
        return cols


def ellipse_reduced_area(aspect_ratio: float) -> float:
    """Reduced area v = 4 pi A / L^2 of an ellipse with axis ratio q >= 1 (v = 1 at q = 1)."""
    q = float(aspect_ratio)
    n = 4096 + 64 * math.ceil(q)  # periodic trapezoid rule: converges geometrically
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    perimeter = 2.0 * np.pi * float(np.mean(np.hypot(q * np.sin(t), np.cos(t))))
    return 4.0 * np.pi**2 * q / perimeter**2


# ---------------------------------------------------------------------------------------------
# Loading


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads 1e-3 as a float (YAML 1.2) and refuses duplicate keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_BOOL = "tag:yaml.org,2002:bool"
_Loader.yaml_implicit_resolvers = {  # YAML 1.2 booleans: yes / no / on / off stay words
    k: [(tag, regexp) for tag, regexp in v if tag != _BOOL]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_case(path: str | Path) -> Case:
    """Read and validate the YAML case file at ``path``; raises :class:`CaseError`."""
    path = Path(path)
    src = str(path)
    try:
        text = _read_text(path)
    except FileNotFoundError:
        _fail(src, DOCUMENT, "file not found", src, "an existing YAML case file")
    except (OSError, UnicodeDecodeError) as err:
        _fail(src, DOCUMENT, f"cannot read ({type(err).__name__}: "
              f"{getattr(err, 'strerror', None) or err})", src, "a UTF-8 YAML file")
    return parse_case(_parse_yaml(src, text), source=src, path=path)


def _read_text(path: Path) -> str:
    """The text of the regular file ``path`` (a FIFO, device or folder is refused before it is
    read; at most :data:`MAX_FILE_BYTES`)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a folder" if stat.S_ISDIR(mode)
                    else "not a regular file")
            _fail(str(path), DOCUMENT, f"{kind}, not a case file", str(path),
                  "a regular YAML file")
        data = fh.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        _fail(str(path), DOCUMENT, "file too large", f"more than {MAX_FILE_BYTES} bytes",
              f"at most {MAX_FILE_BYTES} bytes")
    return data.decode("utf-8")


def _event_size(event: yaml.Event, stack: list, sizes: dict) -> tuple[int, int] | None:
    """(values, height) that a YAML event adds to its open collection, keeping ``stack`` (per
    open collection: anchor, values inside, height) and ``sizes`` (per anchor) up to date;
    None for an event that holds no value."""
    if isinstance(event, yaml.CollectionStartEvent):
        stack.append([event.anchor, 1, 1])
        return 0, 0
    if isinstance(event, yaml.CollectionEndEvent):
        anchor, size, height = stack.pop()
        if anchor is not None:
            sizes[anchor] = (size, height)
        return size, height
    if isinstance(event, yaml.ScalarEvent):
        if event.anchor is not None:
            sizes[event.anchor] = (1, 0)
        return 1, 0
    if isinstance(event, yaml.AliasEvent):
        return sizes.get(event.anchor, (1, 0))
    return None


def _check_structure(src: str, text: str) -> None:
    """Refuse nesting deeper than :data:`MAX_DEPTH` and more than :data:`MAX_NODES` values,
    aliases expanded, from the event stream (nothing is built, nothing recurses)."""
    stack = [[None, 0, 0]]  # per open collection: anchor, values inside, height
    sizes: dict[str, tuple[int, int]] = {}
    for event in yaml.parse(text, Loader=_Loader):
        got = _event_size(event, stack, sizes)
        if got is None:
            continue
        size, height = got
        if not isinstance(event, yaml.CollectionStartEvent):
            stack[-1][1] += size
            stack[-1][2] = max(stack[-1][2], height + 1)
        if len(stack) - 1 + height > MAX_DEPTH:
            line = getattr(event.start_mark, "line", -1) + 1
            _fail(src, DOCUMENT, f"nested deeper than {MAX_DEPTH} levels at line {line}",
                  f"{len(stack) - 1 + height} levels", f"at most {MAX_DEPTH} levels")
        if sum(frame[1] for frame in stack) > MAX_NODES:
            _fail(src, DOCUMENT, "too many values (aliases expanded)",
                  f"more than {MAX_NODES}", f"at most {MAX_NODES} values")


def _parse_yaml(src: str, text: str) -> Any:
    try:
        _check_structure(src, text)
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        line = text.splitlines()[mark.line] if mark and mark.line < len(text.splitlines()) else ""
        _fail(src, DOCUMENT, f"malformed YAML{where}: {err.problem or err.context}",
              line.strip(), "a YAML mapping")
    except yaml.YAMLError as err:
        _fail(src, DOCUMENT, f"malformed YAML: {' '.join(str(err).split())[:200]}", text[:40],
              "a YAML mapping")
    except (ValueError, RecursionError, MemoryError) as err:  # e.g. an integer of 5000 digits
        if isinstance(err, CaseError):
            raise
        _fail(src, DOCUMENT, f"unreadable value ({type(err).__name__}, e.g. an integer of "
              "thousands of digits)", text[:40], "a YAML mapping")


def parse_case(data: Mapping[str, Any], source: str = "<case>", path: Path | None = None) -> Case:
    """Validate a case given as a mapping (e.g. parsed YAML); ``source`` names it in errors."""
    src = source
    top = _mapping(src, "", data, _TOP, required=("name", "particle"))
    geometry = _choice(src, "geometry", top.get("geometry", "planar"), GEOMETRIES)
    if geometry == "axisymmetric":
        return _parse_axisymmetric(src, top, path)
    design = _design(src, top)
    particles = tuple(ParticleBlock(*block) for block in _particles(
        src, top["particle"], design.grid_points() if design else None))
    units = _units(src, top.get("units"))
    modes, outer = _numerics(src, top.get("numerics"))
    case = Case(
        name=_name(src, top["name"]),
        description=_text(src, "description", top.get("description", "")),
        particles=particles,
        tensions=_tensions(src, top.get("membrane"), units),
        wrapping=_wrapping(src, top.get("wrapping")),
        numerics=Numerics(modes=modes, outer=outer, ipopt=_ipopt(src, top.get("numerics"))),
        outputs=Outputs(adhesion=_adhesion(src, top.get("adhesion", _MISSING), units),
                        phase_gammas=_phases(src, top.get("phases"))),
        execution=_execution(src, top.get("execution")),
        units=units, path=path, design=design,
    )
    if design is not None:
        _check_design_values(src, top, case)
    profiles = sum(len(b.reduced_areas) * len(b.stiffness_ratios)
                   for b in particles) * len(case.tensions)
    if profiles > MAX_PROFILES:
        _fail(src, "particle", "sweep too large (reduced_area x stiffness_ratio x tension)",
              f"{profiles} profiles", f"at most {MAX_PROFILES} profiles")
    return case


# ---------------------------------------------------------------------------------------------
# geometry: axisymmetric (nlp/axisym.py: rigid particles of revolution)


def spheroid_reduced_volume(aspect_ratio: float) -> float:
    """Reduced volume v = V / (4 pi a^3 / 3) of the spheroid (b, b, q b) of area 4 pi a^2
    (closed-form area; v = 1 at q = 1, the table's v of an axisymmetric spheroid)."""
    q = float(aspect_ratio)
    if abs(q - 1.0) < 1e-12:
        return 1.0
    if q > 1.0:                                # prolate: A = 2 pi b^2 (1 + q arcsin(e) / e)
        e = math.sqrt(1.0 - 1.0 / q**2)
        area = 2.0 * math.pi * (1.0 + q * math.asin(e) / e)
    else:                                      # oblate: A = 2 pi b^2 (1 + (1-e^2) atanh(e)/e)
        e = math.sqrt(1.0 - q**2)
        area = 2.0 * math.pi * (1.0 + (1.0 - e**2) * math.atanh(e) / e)
    b = math.sqrt(4.0 * math.pi / area)
    return q * b**3


_SHAPES3D = ("sphere", "spheroid", "vesicle")
_NOT_YET = "not implemented yet for geometry: axisymmetric"


def _particle3d(src: str, raw: Any, at: str = "particle") -> tuple[str, tuple, tuple, tuple,
                                                                     tuple]:
    """(shape, reduced volumes, stiffness ratios, aspect ratios, families) of an axisymmetric
    particle block: ``{shape: sphere}``, ``{shape: spheroid, aspect_ratio: q}`` (rigid) or
    ``{shape: vesicle, reduced_volume: v, family: prolate | oblate | lowest,
    stiffness_ratio: k}``
    (elastic or rigid; ``shape: vesicle`` may be left out when reduced_volume is given)."""
    p = _mapping(src, at, raw, _PARTICLE3D)
    if "shape" not in p and "reduced_volume" in p:
        p = {**p, "shape": "vesicle"}
    p = _mapping(src, at, p, _PARTICLE3D, required=("shape",))
    shape = _choice(src, f"{at}.shape", p["shape"], _SHAPES3D)
    ks = _values(src, f"{at}.stiffness_ratio", p.get("stiffness_ratio", "rigid"),
                 _SPECS["stiffness_ratio"], limit=MAX_PROFILES)
    if shape != "vesicle" and any(math.isfinite(k) for k in ks):
        _fail(src, f"{at}.stiffness_ratio", f"elastic {shape}s are {_NOT_YET} (elastic "
              "particles: shape: vesicle)", p["stiffness_ratio"], "rigid")
    allowed = {"sphere": ("shape", "stiffness_ratio"),
               "spheroid": ("shape", "stiffness_ratio", "aspect_ratio"),
               "vesicle": ("shape", "stiffness_ratio", "reduced_volume", "family")}[shape]
    for key in p:
        if key not in allowed:
            _fail(src, f"{at}.{key}", f"not a key of shape: {shape}", p[key],
                  ", ".join(allowed))
    if shape == "sphere":
        return shape, (1.0,), ks, (1.0,), (None,)
    if shape == "spheroid":
        lo, hi = ASPECT_RATIO_3D
        spec = _Num(f"a number in [{lo:g}, {hi:g}] (q > 1 prolate, tip first; q < 1 oblate, "
                    "face first)", lambda x: lo <= x <= hi)
        qs = _values(src, f"{at}.aspect_ratio", _require(src, at, p, "aspect_ratio"), spec,
                     limit=MAX_PROFILES)
        return shape, tuple(spheroid_reduced_volume(q) for q in qs), ks, qs, (None,) * len(qs)
    return (shape, *_vesicle3d(src, at, p, ks))


def _vesicle3d(src: str, at: str, p: Mapping[str, Any], ks: tuple) -> tuple[tuple, tuple,
                                                                            tuple, tuple]:
    """(reduced volumes, stiffness ratios, aspect ratios, families) of a vesicle block:
    v in (0, 1] (v = 1 the sphere), k <= 1e6 or rigid."""
    spec = _Num("a number in (0, 1] (v = V / (4 pi a^3 / 3))", lambda x: 0.0 < x <= 1.0)
    vs = _values(src, f"{at}.reduced_volume", _require(src, at, p, "reduced_volume"), spec,
                 limit=MAX_PROFILES)
    if any(math.isfinite(k) and not k <= MAX_STIFFNESS_3D for k in ks):
        _fail(src, f"{at}.stiffness_ratio", "too large for an elastic particle",
              p["stiffness_ratio"], f"k <= {MAX_STIFFNESS_3D:g} or rigid")
    fam = p.get("family", LOWEST)
    fams = tuple(dict.fromkeys(fam if isinstance(fam, list) else [fam]))
    for i, x in enumerate(fams):
        _choice(src, f"{at}.family" + (f"[{i}]" if isinstance(fam, list) else ""), x,
                (*CANDIDATES, LOWEST))
    pairs = [(v, x) for x in fams for v in vs]
    return (tuple(v for v, _ in pairs), ks, (None,) * len(pairs),
            tuple(x for _, x in pairs))


def _parse_axisymmetric(src: str, top: Mapping[str, Any], path: Path | None) -> Case:
    """The case of ``geometry: axisymmetric`` (rigid particles of revolution and elastic
    vesicles, sigma-bar > 0)."""
    design = _design(src, top, "axisymmetric")
    raw = top["particle"]
    if design is not None and isinstance(raw, Mapping):
        raw = {**raw, "shape": "vesicle", "reduced_volume": list(design.grid_points())}
    if isinstance(raw, list):
        if not raw:
            _fail(src, "particle", "empty list", raw, "a particle mapping or a list of them")
        blocks = [_particle3d(src, item, f"particle[{i}]") for i, item in enumerate(raw)]
    else:
        blocks = [_particle3d(src, raw)]
    membrane = top.get("membrane")
    if isinstance(membrane, Mapping) and "tension" in membrane:
        given = membrane["tension"]
        items = given if isinstance(given, list) else [given]
        if any(isinstance(x, numbers.Real) and not isinstance(x, bool) and x == 0
               for x in items) or (isinstance(given, Mapping) and given.get("start") == 0):
            _fail(src, "membrane.tension", "sigma-bar = 0 (a catenoid far field) is "
                  f"{_NOT_YET}", given, "sigma-bar > 0")
    units = _units(src, top.get("units"))
    wrapping = top.get("wrapping")
    if isinstance(wrapping, Mapping) and "branches" in wrapping:
        _fail(src, "wrapping.branches", "planar only (axisymmetric branches are found by the "
              "continuation itself)", wrapping["branches"], "leave it out")
    modes, _ = _numerics(src, top.get("numerics"), "axisymmetric")
    case = Case(
        name=_name(src, top["name"]),
        description=_text(src, "description", top.get("description", "")),
        particles=tuple(ParticleBlock(*block) for block in blocks),
        tensions=_tensions(src, membrane, units),
        wrapping=_wrapping(src, wrapping),
        numerics=Numerics(modes=modes),
        outputs=Outputs(adhesion=_adhesion(src, top.get("adhesion", _MISSING), units),
                        phase_gammas=_phases(src, top.get("phases"))),
        execution=_execution(src, top.get("execution")),
        units=units, path=path, geometry="axisymmetric", design=design,
    )
    if design is not None:
        _check_design_values(src, top, case)
    profiles = sum(len(b[1]) * len(b[2]) for b in blocks) * len(case.tensions)
    if profiles > MAX_PROFILES:
        _fail(src, "particle", "sweep too large (particles x tension)", f"{profiles} profiles",
              f"at most {MAX_PROFILES} profiles")
    return case


# ---------------------------------------------------------------------------------------------
# Errors and generic readers


def _fail(src: str, path: str, problem: str, value: Any, allowed: str) -> NoReturn:
    where = path or DOCUMENT
    raise CaseError(f"{src}: {where}: {problem} (got {_show(value)}; allowed: {allowed})")


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxlong, _REPR.maxother = 3, 70, 40, 70
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 10


def _show(value: Any) -> str:
    """``value`` as echoed in a message: at most 80 characters, whatever its size (an alias
    bomb or a 400-digit integer is cut, never expanded)."""
    if value is _MISSING:
        return "nothing"
    try:
        text = _REPR.repr(value)
    except (ValueError, RecursionError, MemoryError):
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= 80 else text[:77] + "..."


def _join(path: str, key: object) -> str:
    return f"{path}.{key}" if path else str(key)


def _mapping(src: str, path: str, value: Any, allowed: Collection[str],
             required: Collection[str] = ()) -> dict[str, Any]:
    """``value`` as a dict with only ``allowed`` keys and every ``required`` key."""
    if not isinstance(value, Mapping):
        _fail(src, path, "expected a mapping", value, "keys " + ", ".join(allowed))
    for key, item in value.items():
        if key not in allowed:
            _fail(src, _join(path, key), "unknown key", item, ", ".join(allowed))
    for key in required:
        _require(src, path, value, key)
    return dict(value)


def _require(src: str, path: str, mapping: Mapping[str, Any], key: str) -> Any:
    """``mapping[key]``, or a 'missing required key' error."""
    if key not in mapping:
        hint = _HINTS.get(key) or (_SPECS[key].allowed if key in _SPECS else "a value")
        _fail(src, _join(path, key), "missing required key", _MISSING, hint)
    return mapping[key]


@dataclass(frozen=True)
class _Num:
    """A number check: description, predicate, accepted words, whether null is allowed."""

    allowed: str
    ok: Callable[[float], bool]
    words: Mapping[str, float] = field(default_factory=dict)
    nullable: bool = False


def _via(check: Callable[[float], float]) -> Callable[[float], bool]:
    def ok(x: float) -> bool:
        try:
            check(x)
        except ValueError:
            return False
        return True

    return ok


_HINTS = {
    "name": "letters, digits, _ . -",
    "particle": "a mapping with reduced_area, stiffness_ratio (see cases/example.yaml)",
    "wrapping": "a mapping with f_step, f_start, shapes_at, branches (all optional)",
    "numerics": "a mapping with modes, outer, ipopt (all optional)",
    "modes": "an integer >= 2",
    "outer": "tail | paper",
    "radius_nm": "a finite number > 0 (nm)",
    "kappa_kBT": "a finite number > 0 (k_BT)",
    "start": "a finite number",
    "stop": "a finite number",
    "num": "an integer >= 1",
}
_RIGID = {"rigid": math.inf, "inf": math.inf, "+inf": math.inf, ".inf": math.inf,
          "infinity": math.inf}
_SPECS: dict[str, _Num] = {
    "reduced_area": _Num("a number in (0, 1], or null for no area constraint",
                         _via(check_reduced_area), nullable=True),
    "stiffness_ratio": _Num("a number > 0, or rigid / inf", _via(check_stiffness_ratio), _RIGID),
    "aspect_ratio": _Num(f"a number in [1, {MAX_ASPECT_RATIO:g}]",
                         lambda x: x <= MAX_ASPECT_RATIO and _via(check_aspect_ratio)(x)),
    "tension": _Num(f"a number in [{SIGMA_BAR_LIMITS[0]:g}, {SIGMA_BAR_LIMITS[1]:g}] "
                    "(sigma-bar)", lambda x: SIGMA_BAR_LIMITS[0] <= x <= SIGMA_BAR_LIMITS[1]
                    and _via(check_tension)(x)),
    "gamma": _Num(f"a number in [0, {MAX_GAMMA_BAR:g}] (gamma-bar)",
                  lambda x: 0.0 <= x <= MAX_GAMMA_BAR),
    "f_step": _Num(f"a number in (0, {F_STEP_MAX:g}]", _via(check_f_step)),
    "f_start": _Num(f"a number in (0, {F_START_MAX:g})", _via(check_f_start)),
    "shapes_at": _Num("numbers in (0, 1)", _via(check_wrapping_degree)),
    "positive": _Num("a finite number > 0", lambda x: 0.0 < x < math.inf),
    "nonnegative": _Num("a finite number >= 0", lambda x: 0.0 <= x < math.inf),
    "real": _Num("a finite number", math.isfinite),
}


def _number(src: str, path: str, raw: Any, spec: _Num) -> float | None:
    """One value checked against ``spec``."""
    if raw is None and spec.nullable:
        return None
    if isinstance(raw, str) and raw.strip().lower() in spec.words:
        return spec.words[raw.strip().lower()]
    if isinstance(raw, bool) or not isinstance(raw, numbers.Real):
        _fail(src, path, "not a number", raw, spec.allowed)
    try:
        x = float(raw)
    except OverflowError:  # an integer of hundreds of digits
        _fail(src, path, "out of range", raw, spec.allowed)
    if math.isnan(x):
        _fail(src, path, "not a number", raw, spec.allowed)
    if not spec.ok(x):
        _fail(src, path, "out of range", raw, spec.allowed)
    return x


def _values(src: str, path: str, raw: Any, spec: _Num, allow_empty: bool = False,
            limit: int = MAX_VALUES) -> tuple:
    """A scalar, list or range of at most ``limit`` values, each checked against ``spec``, as a
    tuple without repeats (the first of equal values is kept: ``[rigid, inf]`` is one k)."""
    if isinstance(raw, Mapping):
        values = tuple(_number(src, path, x, spec) for x in _range(src, path, raw, limit))
    elif isinstance(raw, list):
        if not raw and not allow_empty:
            _fail(src, path, "empty list", raw, "one or more values: " + spec.allowed)
        if len(raw) > limit:
            _fail(src, path, "too many values", f"{len(raw)} values", f"at most {limit}")
        values = tuple(_number(src, f"{path}[{i}]", x, spec) for i, x in enumerate(raw))
    else:
        values = (_number(src, path, raw, spec),)
    return tuple(dict.fromkeys(values))


def _range(src: str, path: str, raw: Any, limit: int = MAX_VALUES) -> list[float]:
    """``{start, stop, num[, spacing: linear|log]}`` as a list of floats (``num <= limit``)."""
    spec = _mapping(src, path, raw, _RANGE, required=("start", "stop", "num"))
    start = _number(src, _join(path, "start"), spec["start"], _SPECS["real"])
    stop = _number(src, _join(path, "stop"), spec["stop"], _SPECS["real"])
    num = _integer(src, _join(path, "num"), spec["num"], 1, limit)
    spacing = _choice(src, _join(path, "spacing"), spec.get("spacing", "linear"),
                      ("linear", "log"))
    if spacing == "linear":
        return [float(x) for x in np.linspace(start, stop, num)]
    for key, x in (("start", start), ("stop", stop)):
        if not x > 0.0:
            _fail(src, _join(path, key), "must be > 0 for spacing: log", x, "a number > 0")
    return [float(x) for x in np.geomspace(start, stop, num)]


def _integer(src: str, path: str, raw: Any, minimum: int, maximum: int | None = None) -> int:
    allowed = f"an integer >= {minimum}" if maximum is None else \
        f"an integer in [{minimum}, {maximum}]"
    if isinstance(raw, bool) or not isinstance(raw, numbers.Integral):
        _fail(src, path, "not an integer", raw, allowed)
    if raw < minimum or (maximum is not None and raw > maximum):
        _fail(src, path, "out of range", raw, allowed)
    return int(raw)


def _choice(src: str, path: str, raw: Any, options: Collection[str]) -> str:
    if not isinstance(raw, str) or raw not in options:
        _fail(src, path, "not one of the options", raw, " | ".join(options))
    return raw


def _text(src: str, path: str, raw: Any) -> str:
    if not isinstance(raw, str):
        _fail(src, path, "not a string", raw, "text")
    return raw


def _name(src: str, raw: Any) -> str:
    allowed = "letters, digits, _ . - (not only dots)"
    if not isinstance(raw, str) or not _NAME.fullmatch(raw) or set(raw) == {"."}:
        _fail(src, "name", "not a valid case name", raw, allowed)
    return raw


# ---------------------------------------------------------------------------------------------
# Blocks


def _particle(src: str, raw: Any, at: str = "particle",
              placeholder_v: tuple[float, ...] | None = None) -> tuple[str, tuple, tuple, tuple]:
    """(shape, reduced areas, stiffness ratios, aspect ratios) of a ``particle`` block;
    ``placeholder_v`` stands in for an absent ``reduced_area`` (a design case's grid)."""
    p = _mapping(src, at, raw, _PARTICLE, required=("stiffness_ratio",))
    shape = _choice(src, f"{at}.shape", p.get("shape", "free"), ("free", "ellipse"))
    ks = _values(src, f"{at}.stiffness_ratio", p["stiffness_ratio"], _SPECS["stiffness_ratio"],
                 limit=MAX_PROFILES)
    if shape == "free":
        if "aspect_ratio" in p:
            _fail(src, f"{at}.aspect_ratio", "only with shape: ellipse", p["aspect_ratio"],
                  "reduced_area for shape: free")
        if placeholder_v is not None and "reduced_area" not in p:
            return shape, placeholder_v, ks, ()
        raw_v = _require(src, at, p, "reduced_area")
        vs = _values(src, f"{at}.reduced_area", raw_v, _SPECS["reduced_area"],
                     limit=MAX_PROFILES)
        return shape, vs, ks, ()
    if "reduced_area" in p:
        _fail(src, f"{at}.reduced_area", "replaced by aspect_ratio for shape: ellipse",
              p["reduced_area"], "aspect_ratio")
    raw_q = _require(src, at, p, "aspect_ratio")
    if any(math.isfinite(k) for k in ks):
        _fail(src, f"{at}.stiffness_ratio", "shape: ellipse is rigid only",
              p["stiffness_ratio"], "rigid")
    qs = _values(src, f"{at}.aspect_ratio", raw_q, _SPECS["aspect_ratio"], limit=MAX_PROFILES)
    return shape, tuple(ellipse_reduced_area(q) for q in qs), ks, qs


def _particles(src: str, raw: Any, placeholder_v: tuple[float, ...] | None = None,
               ) -> list[tuple[str, tuple, tuple, tuple]]:
    """One particle block, or a list of them (the sweep is the union of their products)."""
    if isinstance(raw, list):
        if not raw:
            _fail(src, "particle", "empty list", raw, "a particle mapping or a list of them")
        return [_particle(src, item, f"particle[{i}]") for i, item in enumerate(raw)]
    return [_particle(src, raw, placeholder_v=placeholder_v)]


def _units(src: str, raw: Any) -> PhysicalUnits | None:
    if raw is None:
        return None
    u = _mapping(src, "units", raw, _UNITS, required=("radius_nm", "kappa_kBT"))
    kwargs: dict[str, Any] = {}
    for key, value in u.items():
        path = f"units.{key}"
        if key in _UNITS_LISTS:
            spec = _SPECS["nonnegative" if key == "adhesion_kBT_per_nm2" else "positive"]
            kwargs[key] = _values(src, path, value, spec, limit=MAX_GAMMAS)
        else:
            kwargs[key] = _number(src, path, value, _SPECS["positive"])
    pairs = len(kwargs.get("ligand_density_per_um2", ())) * len(kwargs.get("bond_energy_kBT", ()))
    if pairs > MAX_GAMMAS:
        _fail(src, "units.ligand_density_per_um2", "too many adhesion values "
              "(ligand_density_per_um2 x bond_energy_kBT)", f"{pairs} pairs",
              f"at most {MAX_GAMMAS}")
    try:
        return PhysicalUnits(**kwargs)
    except UnitsError as err:
        value = _MISSING if err.problem.startswith("missing") else err.value
        _fail(src, f"units.{err.field}", err.problem, value, err.allowed)


def _tensions(src: str, raw: Any, units: PhysicalUnits | None) -> tuple[float, ...]:
    """sigma-bar values: from ``membrane.tension`` or else ``units.tension_mN_per_m``."""
    membrane = {} if raw is None else _mapping(src, "membrane", raw, ("tension",))
    physical = units is not None and units.tension_mN_per_m is not None
    if "tension" in membrane and physical:
        _fail(src, "units.tension_mN_per_m", "given together with membrane.tension",
              units.tension_mN_per_m, "exactly one of membrane.tension, units.tension_mN_per_m")
    if physical:
        lo, hi = SIGMA_BAR_LIMITS
        for i, (value, s) in enumerate(zip(units.tension_mN_per_m, units.sigma_bars(),
                                           strict=True)):
            if not lo <= s <= hi:
                key = "units.tension_mN_per_m" + (f"[{i}]" if len(units.tension_mN_per_m) > 1
                                                  else "")
                _fail(src, key, f"gives sigma-bar = {s:.3g}, out of range", value,
                      f"values giving sigma-bar in [{lo:g}, {hi:g}]")
        return tuple(dict.fromkeys(units.sigma_bars()))
    if "tension" not in membrane:
        _fail(src, "membrane.tension", "missing required key", _MISSING,
              "membrane.tension (sigma-bar > 0) or units.tension_mN_per_m (mN/m)")
    return _values(src, "membrane.tension", membrane["tension"], _SPECS["tension"],
                   limit=MAX_PROFILES)


def _adhesion(src: str, raw: Any, units: PhysicalUnits | None) -> tuple[float, ...]:
    """gamma-bar values: from ``adhesion`` or else the ``units`` adhesion inputs; default ()."""
    physical = units.gamma_bars() if units is not None else ()
    for g in physical:
        if not 0.0 <= g <= MAX_GAMMA_BAR:
            key = "units." + ("adhesion_kBT_per_nm2" if units.adhesion_kBT_per_nm2 is not None
                              else "ligand_density_per_um2")
            _fail(src, key, f"gives gamma-bar = {g:.3g}, out of range",
                  getattr(units, key.split(".")[1]), f"values giving gamma-bar in "
                  f"[0, {MAX_GAMMA_BAR:g}]")
    if raw is _MISSING:
        return tuple(dict.fromkeys(physical))
    if physical:
        _fail(src, "adhesion", "given together with units adhesion inputs", raw,
              "adhesion or units." + " / units.".join(_UNITS_ADHESION))
    return _values(src, "adhesion", raw, _SPECS["gamma"], allow_empty=True, limit=MAX_GAMMAS)


def _wrapping(src: str, raw: Any) -> Wrapping:
    w = _mapping(src, "wrapping", {} if raw is None else raw, _WRAPPING)
    f_step = _number(src, "wrapping.f_step", w.get("f_step", 0.01), _SPECS["f_step"])
    f_start = _number(src, "wrapping.f_start", w.get("f_start", f_step), _SPECS["f_start"])
    shapes_at = _values(src, "wrapping.shapes_at", w.get("shapes_at", []), _SPECS["shapes_at"],
                        allow_empty=True, limit=MAX_F_STEPS)
    steps = (1.0 - f_start) / f_step
    if steps > MAX_F_STEPS:
        key = "wrapping.f_step" if "f_step" in w or "f_start" not in w else "wrapping.f_start"
        _fail(src, key, f"too many continuation steps ((1 - f_start)/f_step = {steps:.3g})",
              w.get(key.split(".")[1], f_step),
              f"at most {MAX_F_STEPS} steps, e.g. f_step >= {1.0 / MAX_F_STEPS:g}")
    branches = _choice(src, "wrapping.branches", w.get("branches", "auto"),
                       ("auto", "symmetric"))
    return Wrapping(f_step=f_step, f_start=f_start, shapes_at=shapes_at, branches=branches)


def _numerics(src: str, raw: Any, geometry: str = "planar") -> tuple[int, str]:
    n = _mapping(src, "numerics", {} if raw is None else raw, _NUMERICS)
    if geometry == "axisymmetric" and "outer" in n:
        _fail(src, "numerics.outer", "planar only (the axisymmetric far field is the K0 tail)",
              n["outer"], "leave it out with geometry: axisymmetric")
    if geometry == "axisymmetric" and "ipopt" in n:
        _fail(src, "numerics.ipopt", "planar only (the axisymmetric NLP keeps its own options)",
              n["ipopt"], "leave it out with geometry: axisymmetric")
    modes = _integer(src, "numerics.modes", n.get("modes", DEFAULT_MODES[geometry]), 2,
                     MAX_MODES)
    return modes, _choice(src, "numerics.outer", n.get("outer", "tail"), ("tail", "paper"))


def _ipopt(src: str, raw: Any) -> tuple[tuple[str, float | int], ...]:
    """``numerics.ipopt``: Ipopt options (names and ranges of nlp.validation.IPOPT_SETTABLE)
    as sorted (name, value) pairs; the numerics block itself was checked by _numerics."""
    given = (raw or {}).get("ipopt", {})
    opts = _mapping(src, "numerics.ipopt", {} if given is None else given, IPOPT_SETTABLE)
    for name, value in opts.items():
        try:
            check_ipopt({name: value})
        except ValueError:
            _fail(src, f"numerics.ipopt.{name}", "out of range or not a number", value,
                  ipopt_allowed(name))
    return check_ipopt(opts)


def _phases(src: str, raw: Any) -> tuple[float, ...]:
    if raw is None:
        return ()
    ph = _mapping(src, "phases", raw, ("gamma",), required=("gamma",))
    return _values(src, "phases.gamma", ph["gamma"], _SPECS["gamma"], limit=MAX_GAMMAS)


def _execution(src: str, raw: Any) -> Execution:
    """The ``execution`` block (workers None if not given, scheduler None: local)."""
    if raw is None:
        return Execution()
    ex = _mapping(src, "execution", raw, ("workers", "scheduler"))
    workers = ex.get("workers")
    if workers is not None:
        workers = _integer(src, "execution.workers", workers, 1, MAX_WORKERS)
    scheduler = ex.get("scheduler")
    if scheduler is not None:
        scheduler = _text(src, "execution.scheduler", scheduler)
        try:
            scheduler = check_scheduler_address(scheduler)
        except ValueError as err:
            _fail(src, "execution.scheduler", str(err), scheduler, SCHEDULER_ALLOWED)
    return Execution(workers=workers, scheduler=scheduler)


SCHEDULER_ALLOWED = "a Dask scheduler address tcp://HOST:PORT or tls://HOST:PORT"


def check_scheduler_address(address: str) -> str:
    """``address`` if it is ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (the only transports a
    run may use), else ValueError naming the problem."""
    match = re.fullmatch(r"(tcp|tls)://([^\s/:]+|\[[0-9A-Fa-f:.]+\]):([0-9]{1,5})", address)
    if not isinstance(address, str) or not match:
        raise ValueError("not a tcp:// or tls:// address")
    if not 0 < int(match.group(3)) < 65536:
        raise ValueError("port out of range")
    return address


def _design(src: str, top: Mapping[str, Any], geometry: str = "planar") -> DesignSpec | None:
    """The ``design:`` block (all keys optional), or None; refuses particle inputs that clash
    with it (a list of particle blocks; planar: shape: ellipse, a reduced_area; axisymmetric:
    a shape other than vesicle, a reduced_volume, more than one family). The interval searched
    is ``design.reduced_area`` (planar) or ``design.reduced_volume`` (axisymmetric)."""
    if "design" not in top:
        return None
    key, shape = ("reduced_volume", "vesicle") if geometry == "axisymmetric" \
        else ("reduced_area", "free")
    raw = top["design"]
    d = _mapping(src, "design", {} if raw is None else raw, (key, "tolerance", "grid"))
    default = DesignSpec()
    v_start, v_stop = default.v_start, default.v_stop
    if key in d:
        r = _mapping(src, f"design.{key}", d[key], ("start", "stop"), required=("start", "stop"))
        interval = "0 < start < stop <= 1"
        spec = _Num("a number in (0, 1]; " + interval, _via(check_reduced_area))
        v_start = _number(src, f"design.{key}.start", r["start"], spec)
        v_stop = _number(src, f"design.{key}.stop", r["stop"], spec)
        if not v_start < v_stop:
            _fail(src, f"design.{key}", "empty interval", dict(r), interval)
    tolerance = _number(src, "design.tolerance", d.get("tolerance", default.tolerance),
                        _SPECS["positive"])
    grid = _integer(src, "design.grid", d.get("grid", default.grid), 2, 1000)
    _check_design_particle(src, top["particle"], key, shape)
    return DesignSpec(v_start=v_start, v_stop=v_stop, tolerance=tolerance, grid=grid)


def _check_design_particle(src: str, particle: Any, key: str, shape: str) -> None:
    """The one particle block of a design case: of ``shape``, without ``key`` (the v searched)
    and, for vesicles, with one family."""
    if isinstance(particle, list):
        _fail(src, "particle", "one particle block only with design:", particle,
              "a single particle mapping")
    if not isinstance(particle, Mapping):
        return
    if particle.get("shape", shape) != shape:
        _fail(src, "particle.shape", f"only shape: {shape} with design:", particle["shape"],
              shape)
    if key in particle:
        _fail(src, f"particle.{key}", f"not used with design: (v is searched over "
              f"design.{key})", particle[key], "leave it out")
    family = particle.get("family")
    if isinstance(family, list) and len(family) != 1:
        _fail(src, "particle.family", "exactly one family with design:", family,
              "prolate, oblate or lowest")


def _check_design_values(src: str, top: Mapping[str, Any], case: Case) -> None:
    """A design case has exactly one stiffness ratio, one tension and one adhesion value."""
    units = case.units
    ks = case.particles[0].stiffness_ratios
    if len(ks) != 1:
        _fail(src, "particle.stiffness_ratio", "exactly one value with design:", list(ks),
              "one k > 0, or rigid")
    if len(case.tensions) != 1:
        if units is not None and units.tension_mN_per_m is not None:
            key, got = "units.tension_mN_per_m", list(units.tension_mN_per_m)
        else:
            key, got = "membrane.tension", top["membrane"]["tension"]
        _fail(src, key, "exactly one value with design:", got, "one tension")
    if len(case.outputs.adhesion) == 1:
        return
    if "adhesion" in top:
        key, got = "adhesion", top["adhesion"]
    elif units is not None and units.adhesion_kBT_per_nm2 is not None:
        key, got = "units.adhesion_kBT_per_nm2", list(units.adhesion_kBT_per_nm2)
    elif units is not None and units.ligand_density_per_um2 is not None:
        key = ("units.ligand_density_per_um2" if len(units.ligand_density_per_um2) > 1
               else "units.bond_energy_kBT")
        got = list(getattr(units, key.split(".")[1]))
    else:
        _fail(src, "adhesion", "missing required key (design: needs one adhesion)", _MISSING,
              "adhesion (gamma-bar) or units.adhesion_kBT_per_nm2 / units."
              "ligand_density_per_um2 + units.bond_energy_kBT")
    _fail(src, key, "exactly one value with design:", got, "one adhesion")
