"""Sweep configuration files (TOML): parsing, units, validation, grid expansion.

A config has three sections (reference: docs/configs.md):

    [scene]     model, geometry, preset, and explicit solver settings (:class:`leidensweep.scene.Scene`)
    [material]  fixed dimensional parameters (Table S2 defaults for anything omitted)
    [grid]      mode = "product" | "zip", and one entry per swept axis:
                a list of values, { log = [lo, hi], num = n } or { lin = [lo, hi], num = n }

Axes are `lam` (a non-dimensional sweep) or dimensional parameters (R, E, nu, ...); the two
kinds cannot be mixed.  Values are SI numbers or strings with units ("7 mm", "50 kPa").
Validation happens before any work and reports every problem at once, each with its
location `file: [section] key: message`.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ParameterError
from .scales import UNITS, Material, check_lambda
from .scene import Scene, check_field

#: [scene] keys: the fields of :class:`leidensweep.scene.Scene`; a config's default model is
#: "auto" (the cheapest rung that meets `accuracy` at each point).
SCENE_DEFAULTS = {**Scene().asdict(), "model": "auto"}
AXES = ("lam",) + Material.names()

# Accepted unit spellings per SI unit of UNITS (factor to SI).
_UNIT_TABLE = {
    "m": {"m": 1.0, "km": 1e3, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9},
    "Pa": {"Pa": 1.0, "hPa": 1e2, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "1": {"": 1.0},
    "kg m-3": {"kg/m^3": 1.0, "kg/m3": 1.0, "kg m-3": 1.0, "g/cm^3": 1e3, "g/cm3": 1e3},
    "m s-2": {"m/s^2": 1.0, "m/s2": 1.0, "m s-2": 1.0},
    "Pa s": {"Pa s": 1.0, "Pa.s": 1.0, "Pa*s": 1.0, "mPa s": 1e-3, "uPa s": 1e-6, "µPa s": 1e-6},
    "W m-1 K-1": {"W/m/K": 1.0, "W/(m K)": 1.0, "W m-1 K-1": 1.0, "mW/m/K": 1e-3},
    "J kg-1": {"J/kg": 1.0, "kJ/kg": 1e3, "MJ/kg": 1e6, "J kg-1": 1.0},
    "K": {"K": 1.0, "mK": 1e-3},
}
#: Largest config file read (a config is a few hundred bytes; this refuses /dev/zero & co).
MAX_CONFIG_BYTES = 1 << 20
# Cost of one grid point (measured on a 10^6-point sweep: ~20 GB of records in memory while
# the dataset is assembled, ~11 GB of checkpoints) and a median solve (docs/benchmarks_sweep.md).
_MEMORY_BYTES_PER_POINT = 20_000
_DISK_BYTES_PER_POINT = 11_000
_SECONDS_PER_POINT = 0.02


def _machine(folder: str | os.PathLike = ".") -> tuple[float, float]:
    """(physical memory, free disk of the file system that holds folder) in bytes; a folder
    not yet made is measured at its nearest existing parent, where it will be made."""
    import shutil

    try:
        mem = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        mem = 8e9
    where = Path(folder).absolute()
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        disk = float(shutil.disk_usage(where).free)
    except OSError:  # pragma: no cover
        disk = 1e12
    return mem, disk


def default_max_points(folder: str | os.PathLike = ".") -> int:
    """The largest grid this machine holds: its records within half the physical memory
    and its checkpoints within the free disk of folder, where the output and its
    checkpoints go (the override is `--max-points`)."""
    mem, disk = _machine(folder)
    return int(max(1, min(0.5 * mem / _MEMORY_BYTES_PER_POINT, disk / _DISK_BYTES_PER_POINT)))


#: Kept for callers that pass a limit explicitly; None means "from this machine".
MAX_POINTS = None


_NUM = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


class ConfigError(Exception):
    """One or more problems in a config; `problems` holds one line each."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


@dataclass
class Axis:
    name: str
    values: np.ndarray


@dataclass
class Config:
    """A validated sweep configuration."""

    name: str
    text: str
    scene: Scene
    material: dict
    axes: list[Axis]
    mode: str = "product"
    source: str = "<string>"
    point: dict = field(default_factory=dict)  # fixed point parameters of the model ([point])

    @property
    def dimensional(self) -> bool:
        return not (len(self.axes) == 1 and self.axes[0].name == "lam")

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes) if self.mode == "product" else ("point",)

    @property
    def shape(self) -> tuple[int, ...]:
        if self.mode == "product":
            return tuple(a.values.size for a in self.axes)
        return (self.axes[0].values.size,)

    def points(self) -> list[dict]:
        """Every grid point as {axis: value}, in C order over `dims`."""
        if self.mode == "zip":
            n = self.axes[0].values.size
            return [{a.name: float(a.values[i]) for a in self.axes} for i in range(n)]
        grids = np.meshgrid(*[a.values for a in self.axes], indexing="ij")
        flat = [g.ravel() for g in grids]
        return [{a.name: float(f[i]) for a, f in zip(self.axes, flat)} for i in range(flat[0].size)]

    def canonical(self) -> dict:
        """Normalised content: what a run's result depends on (used for its hash)."""
        return {
            "scene": self.scene.asdict(),
            "material": self.material,
            "point": self.point,
            "mode": self.mode,
            "axes": {a.name: [float(v) for v in a.values] for a in self.axes},
        }

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.canonical(), sort_keys=True).encode()).hexdigest()[:16]


def normalize_unit(unit: str) -> str:
    """A unit as the tables spell it: single spaces, and the Greek mu (U+03BC) read as the
    micro sign (U+00B5) the tables use; the two look the same and both mean 1e-6."""
    return " ".join(unit.split()).replace("\u03bc", "\u00b5")


def parse_quantity(value, field_name: str, si: str | None = None):
    """A number, or a string "number unit" in a unit accepted for field_name (its SI unit
    `si`, by default the material's); SI float."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"expected a number or a string with units, got {type(value).__name__}")
    m = _NUM.match(value)
    if not m:
        raise ValueError(f"cannot read a number in {value!r}")
    num, unit = float(m.group(1)), normalize_unit(m.group(2))
    si = si or UNITS.get(field_name, "1")
    table = _UNIT_TABLE.get(si, {"": 1.0})
    if unit == "":  # a bare number in a string is SI
        return num
    if unit in table:
        return num * table[unit]
    allowed = ", ".join(repr(u) for u in table if u) or "none (dimensionless)"
    raise ValueError(f"unit {unit!r} not accepted for {field_name}; use {allowed}")


def _near(key: str, valid) -> str:
    m = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {m[0]!r}?)" if m else ""


def _range_problem(name: str, v: float, free: dict | None = None) -> str | None:
    """Check one value against the single source of truth (Material / check_lambda / the
    model's point parameter)."""
    try:
        if free and name in free:
            free[name].check(v)
        elif name == "lam":
            check_lambda(v)
        else:
            Material(**{name: v})
    except ParameterError as e:
        return str(e)
    return None


def _axis_values(name, spec, where, problems, max_points=MAX_POINTS, free=None, folder="."):
    si = free[name].unit if free and name in free else None
    try:
        if isinstance(spec, list):
            if not spec:
                problems.append(f"{where}: empty list: give at least one value")
                return None
            vals = [parse_quantity(v, name, si) for v in spec]
        elif isinstance(spec, dict):
            kinds = [k for k in ("log", "lin") if k in spec]
            extra = set(spec) - {"log", "lin", "num"}
            if extra:
                k = sorted(extra)[0]
                problems.append(f"{where}.{k}: unknown key{_near(k, ['log', 'lin', 'num'])};"
                                " an axis is a list, {log = [lo, hi], num = n} or {lin = [lo, hi], num = n}")
                return None
            if len(kinds) != 1:
                problems.append(f"{where}: give exactly one of log = [lo, hi] or lin = [lo, hi]")
                return None
            rng = spec[kinds[0]]
            if not (isinstance(rng, list) and len(rng) == 2):
                problems.append(f"{where}.{kinds[0]}: expected [lo, hi]")
                return None
            num = spec.get("num")
            if isinstance(num, bool) or not isinstance(num, int):
                problems.append(f"{where}.num: expected an integer >= 1, got {num!r}")
                return None
            if num < 1:
                problems.append(f"{where}.num: empty grid: num = {num}, allowed >= 1")
                return None
            big = grid_size_problem(num, max_points, folder=folder)
            if big:
                problems.append(f"{where}.num: {big}")
                return None
            lo, hi = (parse_quantity(v, name, si) for v in rng)
            if kinds[0] == "log":
                if lo <= 0 or hi <= 0:
                    problems.append(f"{where}.log: bounds must be > 0 for a log axis, got [{lo:g}, {hi:g}]")
                    return None
                vals = list(np.geomspace(lo, hi, num))
            else:
                vals = list(np.linspace(lo, hi, num))
        else:
            vals = [parse_quantity(spec, name, si)]
    except ValueError as e:
        problems.append(f"{where}: {e}")
        return None
    bad = [(v, p) for v in vals if (p := _range_problem(name, v, free))]
    if bad:
        problems.append(f"{where}: {bad[0][1]}" + (f" ({len(bad)} values out of range)" if len(bad) > 1 else ""))
        return None
    if len({float(f"{v:.12e}") for v in vals}) != len(vals):   # 7 mm and 0.7 cm are one value
        problems.append(f"{where}: repeated values in the axis")
        return None
    return np.asarray(vals, dtype=float)


def load(path: str | Path, max_points: int | None = MAX_POINTS, folder: str | Path = ".") -> Config:
    path = Path(path)
    try:
        if not path.is_file():
            what = "no such file" if not path.exists() else "not a regular file"
            raise ConfigError([f"{path}: cannot read: {what}"])
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
    except OSError as e:
        raise ConfigError([f"{path}: cannot read: {e.strerror or e}"]) from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError([f"{path}: larger than {MAX_CONFIG_BYTES // 1024} KiB: not a sweep config"])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError([f"{path}: not UTF-8 text (byte {e.start}): a config is a TOML text file"]) from None
    return loads(text, source=str(path), name=path.stem, max_points=max_points, folder=folder)


def grid_size_problem(n: int, max_points: int | None = None, workers: int = 2,
                      folder: str | os.PathLike = ".") -> str | None:
    """The refusal of a grid of n points above max_points (None: :func:`default_max_points`,
    what this machine's memory and the disk of folder, the output's, hold), with its
    estimated cost."""
    explicit = max_points is not None
    limit = int(max_points) if explicit else default_max_points(folder)
    if n <= limit:
        return None
    mem, disk = _machine(folder)
    need_mem, need_disk = n * _MEMORY_BYTES_PER_POINT / 1e9, n * _DISK_BYTES_PER_POINT / 1e9
    hours = n * _SECONDS_PER_POINT / workers / 3600
    why = ("the limit given" if explicit else
           f"what this machine holds: half of its {mem / 1e9:.3g} GB of memory and the {disk / 1e9:.3g} GB free"
           f" on the output's disk ({folder})")
    return (f"{int(n):,} grid points exceed {limit:,}, {why} (they need about {need_mem:.3g} GB of memory,"
            f" {need_disk:.3g} GB of checkpoints and {hours:.3g} h of solving on {workers} workers);"
            " shrink the grid or raise the limit with --max-points")


def loads(text: str, source: str = "<string>", name: str = "sweep", max_points: int | None = MAX_POINTS,
          folder: str | os.PathLike = ".") -> Config:
    """Parse and validate a config; ConfigError lists every problem (one line each).
    folder: where the output and its checkpoints will go (the grid limit's disk)."""
    problems: list[str] = []
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError([f"{source}: not valid TOML: {e}"]) from None
    except ValueError as e:   # a value TOML reads but Python refuses (an integer of 200,000 digits)
        raise ConfigError([f"{source}: a value cannot be read: {str(e).split(';')[0]}"]) from None
    for k in raw:
        if k not in ("scene", "material", "point", "grid"):
            problems.append(f"{source}: [{k}]: unknown section{_near(k, ['scene', 'material', 'point', 'grid'])};"
                            " sections are [scene], [material], [point], [grid]")
    for sec in ("scene", "material", "point", "grid"):
        if sec in raw and not isinstance(raw[sec], dict):
            problems.append(f"{source}: {sec}: expected a table [{sec}]")
            raw[sec] = {}
    scene = _read_scene(raw.get("scene", {}), source, problems)
    material = _read_material(raw.get("material", {}), source, problems)
    free = _free_params(scene)
    point = _read_point(raw.get("point", {}), free, source, problems)
    axes, mode = _read_grid(dict(raw.get("grid", {})), source, {**material, **point}, max_points, problems, free,
                            folder)
    _check_combination(axes, mode, scene, material, source, max_points, problems, folder)
    if problems:
        raise ConfigError(problems)
    return Config(name=name, text=text, scene=scene, material=material, axes=axes, mode=mode,
                  source=source, point=point)


def _free_params(scene) -> dict:
    """The scene model's free point parameters (a drop's velocity, height, ...) by name."""
    if scene is None:
        return {}
    return {p.name: p for p in scene.model_obj.params(scene.geo) if p.free}


def _read_point(table: dict, free: dict, source: str, problems: list) -> dict:
    point = {}
    for k, v in table.items():
        where = f"{source}: [point] {k}"
        if k not in free:
            problems.append(f"{where}: unknown key{_near(k, free)}; the model's point parameters are "
                            + (", ".join(free) or "none"))
            continue
        try:
            q = free[k]
            point[k] = q.check(parse_quantity(v, k, q.unit) if isinstance(v, str) and not q.choices else v)
        except (ParameterError, ValueError) as e:
            problems.append(f"{where} = {v!r}: allowed {getattr(e, 'allowed', e)}")
    return point


def _read_scene(table: dict, source: str, problems: list) -> "Scene | None":
    given = {}
    for k, v in table.items():
        where = f"{source}: [scene] {k}"
        if k not in SCENE_DEFAULTS:
            problems.append(f"{where}: unknown key{_near(k, SCENE_DEFAULTS)}")
            continue
        try:
            check_field(k, v)
        except ParameterError as e:
            problems.append(f"{where} = {v!r}: allowed {e.allowed}")
            continue
        given[k] = v
    try:
        return Scene(**{**SCENE_DEFAULTS, **given})
    except ParameterError as e:
        if not any("[scene]" in p for p in problems):
            problems.append(f"{source}: [scene] {e.field} = {e.value!r}: allowed {e.allowed}")
    return None


def _read_material(table: dict, source: str, problems: list) -> dict:
    material = {}
    for k, v in table.items():
        where = f"{source}: [material] {k}"
        if k not in Material.names():
            problems.append(f"{where}: unknown key{_near(k, Material.names())}")
            continue
        try:
            q = parse_quantity(v, k)
        except ValueError as e:
            problems.append(f"{where}: {e}")
            continue
        p = _range_problem(k, q)
        if p:
            problems.append(f"{where}: {p}")
        else:
            material[k] = q
    return material


def _read_grid(grid: dict, source: str, material: dict, max_points: int, problems: list, free: dict, folder):
    mode = grid.pop("mode", "product")
    if mode not in ("product", "zip"):
        problems.append(f"{source}: [grid] mode = {mode!r}: allowed \"product\" or \"zip\"")
        mode = "product"
    axes = []
    for k, spec in grid.items():
        where = f"{source}: [grid] {k}"
        if k not in AXES and k not in free:
            problems.append(f"{where}: unknown axis{_near(k, AXES + tuple(free))}; axes are lam or one of "
                            + ", ".join(Material.names() + tuple(free)))
            continue
        if k in material:
            problems.append(f"{where}: also fixed in [material]; give it in one place")
            continue
        vals = _axis_values(k, spec, where, problems, max_points, free, folder)
        if vals is not None:
            axes.append(Axis(k, vals))
    if not grid:
        problems.append(f"{source}: [grid]: empty grid: give at least one axis (lam, R, E, ...)")
    return axes, mode


def _check_combination(axes, mode, scene, material, source, max_points, problems, folder) -> None:
    names = [a.name for a in axes]
    if "lam" in names and len(names) > 1:
        problems.append(f"{source}: [grid] lam: cannot be mixed with dimensional axes ({', '.join(n for n in names if n != 'lam')})")
    needs = scene.model_obj.requires(scene.geo) if scene is not None else ()
    if "lam" in names and needs:
        problems.append(f"{source}: [scene] model = \"{scene.model}\": the model also depends on"
                        f" {', '.join(needs)}; sweep dimensional axes (R, E, ...) instead of lam")
    if "lam" in names and material:
        problems.append(f"{source}: [material]: a lam sweep is non-dimensional; remove [material]")
    n_points = (math.prod(a.values.size for a in axes) if mode == "product"
                else max((a.values.size for a in axes), default=0))
    big = grid_size_problem(n_points, max_points, folder=folder)
    if big and axes:
        problems.append(f"{source}: [grid]: {big}")
    if mode == "zip" and len({a.values.size for a in axes}) > 1:
        sizes = ", ".join(f"{a.name}: {a.values.size}" for a in axes)
        problems.append(f"{source}: [grid] mode = \"zip\": axes must have equal lengths ({sizes})")


__all__ = ["Config", "ConfigError", "Axis", "load", "loads", "parse_quantity", "MAX_POINTS"]


def assignments(items, option: str) -> dict:
    """NAME=VALUE pairs (SI, or with a unit: R=7mm, E=30 kPa) into a dict of SI floats."""
    out = {}
    for item in items:
        for part in item.split(","):
            name, eq, value = part.partition("=")
            name = name.strip()
            if not eq or not name or not value.strip():
                raise ParameterError(option, part, "NAME=VALUE, e.g. nu=0.5 or R=7mm")
            if name not in Material.names():
                raise ParameterError(option, name, "a parameter among " + ", ".join(Material.names()))
            try:
                out[name] = parse_quantity(value.strip(), name)
            except ValueError as e:
                raise ParameterError(f"{option} {name}", value.strip(), "a number, SI or with a unit", hint=str(e)) from None
    return out
