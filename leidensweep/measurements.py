"""Measured gap heights and profiles: reading and checking what `leidensweep infer` fits.

Owns the data formats of measurements (docs/infer.md) and their validation; no physics.

* **Heights** (CSV, one row per sphere): `R`, and any of `h_center`, `h_neck`, with one noise
  level `sigma` or per-value `h_center_err` / `h_neck_err`.
* **Profiles** (CSV, one row per measured point, or netCDF): `R`, `r`, `h`, `sigma`, and a
  `sphere` label when two spheres share a radius (rows with the same `sphere`, or without
  the column the same `R`, are one profile).  A netCDF file holds `R(sphere)` and
  `r, h(sphere, point)` (NaN-padded), `sigma` scalar, per sphere or per point.

Values are SI (metres) unless the header carries a unit, as in `R [mm]` or `h (um)`; the
unit must be a length.  A column that is fixed on the command line (`--fixed R=7mm`) may be
left out.  Every problem is one :class:`~leidensweep.errors.ParameterError` naming the line
(counting from 1, comment lines starting with # included) and the column.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import _UNIT_TABLE, normalize_unit
from .errors import ParameterError

LENGTH_UNITS = _UNIT_TABLE["m"]
_DIMENSIONS = {"m": "a length", "Pa": "a pressure", "kg m-3": "a density", "m s-2": "an acceleration",
               "Pa s": "a viscosity", "W m-1 K-1": "a thermal conductivity", "J kg-1": "a latent heat",
               "K": "a temperature"}
_OTHER_UNITS = {"s": "a time", "ms": "a time", "us": "a time", "kg": "a mass", "g": "a mass", "N": "a force",
                "C": "a temperature", "degC": "a temperature", "°C": "a temperature", "Hz": "a frequency"}
HEIGHT_COLUMNS = ("h_center", "h_neck")
#: The optional column naming the sphere of each row (text, not a number).
LABEL = "sphere"
_HEADER = re.compile(r"^\s*([A-Za-z_]\w*)\s*(?:[\[(]\s*([^\])]*?)\s*[\])])?\s*$")
#: Largest data file read: a measurement table is kilobytes; this refuses /dev/zero & co.
MAX_BYTES = 64 << 20


#: Smallest standard deviation accepted [m]
SIGMA_MIN = 1e-12


@dataclass(frozen=True)
class Observations:
    """Measurements in SI units, one entry per measured value.

    kind: "heights" or "profiles"; R [m]: radius per sphere; label: name per sphere;
    sphere: index of the sphere of each value; quantity: "h_center", "h_neck" or "h"
    (a profile point); r [m]: radius of a profile point (NaN for heights); y [m]: the
    measured gap; sigma [m]: its standard deviation.
    """

    kind: str
    R: np.ndarray
    label: tuple
    sphere: np.ndarray
    quantity: np.ndarray
    r: np.ndarray
    y: np.ndarray
    sigma: np.ndarray
    source: str = ""

    def __post_init__(self):
        # a standard deviation below a picometre is no measurement of a gap, and squares
        # past the float range in chi^2 (1e-300 m gave an internal error)
        small = np.asarray(self.sigma) < SIGMA_MIN
        if small.any():
            k = int(np.nonzero(small)[0][0])
            raise ParameterError("sigma" if self.kind == "profiles" else "sigma (or *_err)",
                                 float(np.asarray(self.sigma)[k]), f">= {SIGMA_MIN:g} [m] (a standard deviation of a gap)")

    @property
    def n(self) -> int:
        return int(self.y.size)

    def summary(self) -> str:
        what = (", ".join(f"{int(np.sum(self.quantity == q))} {q}" for q in HEIGHT_COLUMNS if np.any(self.quantity == q))
                if self.kind == "heights" else f"{self.n} profile points")
        return f"{self.R.size} sphere(s), {what}"


def _unit_factor(column: str, unit: str | None, where: str) -> float:
    if unit is None or (isinstance(unit, str) and not unit):
        return 1.0
    if not isinstance(unit, str):   # a netCDF attribute may hold a number or an array
        raise ParameterError(f"{where}, column {column}", str(unit), f"a units string naming a length unit"
                             f" ({', '.join(LENGTH_UNITS)})")
    u = normalize_unit(unit)
    if u in LENGTH_UNITS:
        return LENGTH_UNITS[u]
    for si, table in _UNIT_TABLE.items():
        if u in table and si != "m":
            raise ParameterError(f"{where}, column {column}", f"[{u}]", f"a length unit ({', '.join(LENGTH_UNITS)})",
                                 hint=f"{u} is {_DIMENSIONS.get(si, 'not a length')}")
    if u in _OTHER_UNITS:
        raise ParameterError(f"{where}, column {column}", f"[{u}]", f"a length unit ({', '.join(LENGTH_UNITS)})",
                             hint=f"{u} is {_OTHER_UNITS[u]}")
    raise ParameterError(f"{where}, column {column}", f"[{u}]", f"a length unit ({', '.join(LENGTH_UNITS)})")


def read(path, fixed_R: float | None = None) -> Observations:
    """Read a heights or profiles file (CSV by content, netCDF by extension or magic)."""
    p = Path(path)
    if not p.exists():
        raise ParameterError("DATA", str(path), "an existing CSV or netCDF file")
    # Only regular files: a device (/dev/zero), FIFO or socket reports st_size 0 and would be
    # read without limit or block; the read itself is bounded too (the config reader's rule).
    if not p.is_file():
        raise ParameterError("DATA", str(path), "a regular file (not a directory, device, FIFO or socket)")
    if p.stat().st_size > MAX_BYTES:
        raise ParameterError("DATA", str(path), f"a file under {MAX_BYTES >> 20} MiB")
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as e:
        raise ParameterError("DATA", str(path), f"a readable file ({e.strerror or e})") from None
    if len(raw) > MAX_BYTES:
        raise ParameterError("DATA", str(path), f"a file under {MAX_BYTES >> 20} MiB")
    if p.suffix in (".nc", ".nc4", ".cdf") or raw.startswith((b"CDF", b"\x89HDF")):
        return _read_netcdf(p, fixed_R)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ParameterError("DATA", str(path), "a UTF-8 CSV file or a netCDF file") from None
    return parse_csv(text, str(path), fixed_R)


def parse_csv(text: str, source: str = "DATA", fixed_R: float | None = None) -> Observations:
    """Parse CSV text (a header row, then one row per sphere or per profile point)."""
    lines = text.splitlines()
    # comment lines (#) may precede the header
    h0 = next((i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")), None)
    if h0 is None:
        raise ParameterError("DATA", source, "a CSV file with a header row (R, h_center, ...)")
    hdr = f"line {h0 + 1}"
    cols, factors = [], []
    for raw in lines[h0].split(","):
        m = _HEADER.match(raw)
        if not m:
            raise ParameterError(hdr, raw.strip(), "a column name, optionally with a unit: R [mm]")
        cols.append(m.group(1))
        factors.append(_unit_factor(m.group(1), m.group(2), hdr))
    seen: set = set()
    dup = [c for c in cols if c in seen or seen.add(c)]  # linear: a header may be huge
    if dup:
        raise ParameterError(hdr, dup[0], "each column once")
    fast = _numeric_rows(lines[h0 + 1:], h0 + 2, cols, factors)
    if fast is not None:
        arr, rows = fast
    else:
        arr, rows = _rows_one_by_one(lines, h0, cols, factors, source)
    if "r" in arr or "h" in arr:
        return _profiles(arr, rows, source, fixed_R)
    return _heights(arr, rows, source, fixed_R)


def _numeric_rows(body: list, first_line: int, cols: list, factors: list):
    """(columns, line numbers) of an all-numeric data block without comments or blank lines,
    read by numpy at C speed and without a Python object per cell (10^6 rows); None where
    a label column, a comment, a blank line or a bad cell needs the line-by-line reader,
    which names the line and column of any problem."""
    if LABEL in cols or not body:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")   # numpy warns (and skips) on an empty line
            a = np.loadtxt(body, delimiter=",", comments=None, ndmin=2, dtype=float)
    except (ValueError, UserWarning):
        return None
    if a.shape != (len(body), len(cols)):
        return None
    return {c: a[:, j] * f for j, (c, f) in enumerate(zip(cols, factors))}, np.arange(a.shape[0]) + first_line


def _rows_one_by_one(lines: list, h0: int, cols: list, factors: list, source: str):
    """(columns, line numbers) read line by line: comments, blank lines, labels, and the
    first bad cell's line and column."""
    data = {c: [] for c in cols}
    lineno = []
    for i, ln in enumerate(lines[h0 + 1:], start=h0 + 2):
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        cells = ln.split(",")
        if len(cells) != len(cols):
            raise ParameterError(f"line {i}", f"{len(cells)} values", f"{len(cols)} values, one per column")
        for c, f, cell in zip(cols, factors, cells):
            if c == LABEL:
                data[c].append(cell.strip())
                continue
            try:
                v = float(cell)
            except ValueError:
                raise ParameterError(f"line {i}, column {c}", cell.strip(), "a number") from None
            data[c].append(v * f)
        lineno.append(i)
    if not lineno:
        raise ParameterError("DATA", source, "at least one data row under the header")
    arr = {c: (np.asarray(v, object) if c == LABEL else np.asarray(v, float)) for c, v in data.items()}
    return arr, np.asarray(lineno)


def _where(rows, k, col):
    """Where value k sits: its CSV line, or (netCDF) its index among the finite points."""
    return f"line {rows[k]}, column {col}" if rows is not None else f"point {k}, variable {col}"


def _positive(arr, col, rows, allowed="> 0 [m]", zero_ok=False):
    v = arr[col]
    bad = ~np.isfinite(v) | ((v < 0) if zero_ok else (v <= 0))
    if bad.any():
        k = int(np.nonzero(bad)[0][0])
        raise ParameterError(_where(rows, k, col), float(v[k]), allowed)


def _radius(arr, rows, fixed_R, n):
    if "R" in arr:
        if fixed_R is not None:
            raise ParameterError("R", fixed_R, "either an R column or --fixed R=..., not both")
        _positive(arr, "R", rows)
        return arr["R"]
    if fixed_R is None:
        raise ParameterError("DATA", "no column R", "a column R (the sphere radius) or --fixed R=...")
    return np.full(n, float(fixed_R))


def _heights(arr, rows, source, fixed_R) -> Observations:
    present = [c for c in HEIGHT_COLUMNS if c in arr]
    if not present:
        raise ParameterError("DATA", "no height column", "a column h_center or h_neck (heights), or r and h (profiles)")
    n = rows.size
    R = _radius(arr, rows, fixed_R, n)
    unknown = sorted(set(arr) - {"R", "sigma", "sphere", *present, *(f"{c}_err" for c in present)})
    if unknown:
        raise ParameterError("header", unknown[0], "columns among R, h_center, h_neck, sigma,"
                             " h_center_err, h_neck_err, sphere")
    for c in present:
        v = arr[c]
        bad = np.isinf(v) | (np.isfinite(v) & (v <= 0))  # only NaN means "not measured"
        if bad.any():
            k = int(np.nonzero(bad)[0][0])
            raise ParameterError(_where(rows, k, c), float(v[k]), "> 0 [m] (a gap height; leave the cell"
                                 " as nan where it was not measured)")
        if f"{c}_err" in arr:
            e = arr[f"{c}_err"]
            bad = np.isfinite(v) & ~(np.isfinite(e) & (e > 0))
            if bad.any():
                k = int(np.nonzero(bad)[0][0])
                raise ParameterError(_where(rows, k, f"{c}_err"), float(e[k]), "> 0 [m] (the standard deviation)")
        elif "sigma" not in arr:
            raise ParameterError("DATA", f"no error for {c}", f"a column sigma (one noise level) or {c}_err")
    if "sigma" in arr:
        s = arr["sigma"]
        need = np.zeros(n, bool)
        for c in present:
            if f"{c}_err" not in arr:
                need |= np.isfinite(arr[c])
        bad = need & ~(np.isfinite(s) & (s > 0))
        if bad.any():
            k = int(np.nonzero(bad)[0][0])
            raise ParameterError(_where(rows, k, "sigma"), float(s[k]), "> 0 [m] (the standard deviation)")
    if "h_center" in arr and "h_neck" in arr:
        hc, hn = arr["h_center"], arr["h_neck"]
        bad = np.isfinite(hc) & np.isfinite(hn) & (hn > hc)
        if bad.any():
            k = int(np.nonzero(bad)[0][0])
            raise ParameterError(_where(rows, k, "h_neck"), float(hn[k]),
                                 f"<= h_center = {hc[k]:.4g} m (the neck is the minimum of the gap)")
    # column by column, in row order (arrays, not per-value objects: 10^6 rows stay small)
    sph, qty, y, sig = [], [], [], []
    for c in present:
        v = arr[c]
        k = np.nonzero(np.isfinite(v))[0]
        sph.append(k), qty.append(np.full(k.size, c)), y.append(v[k])
        sig.append((arr[f"{c}_err"] if f"{c}_err" in arr else arr["sigma"])[k])
    y = np.concatenate(y)
    if not y.size:
        raise ParameterError("DATA", source, "at least one measured height (all cells are nan)")
    labels = tuple(str(s) for s in arr["sphere"]) if "sphere" in arr else tuple(f"line {r}" for r in rows)
    return Observations("heights", np.asarray(R, float), labels, np.concatenate(sph), np.concatenate(qty),
                        np.full(y.size, np.nan), y, np.concatenate(sig), source)


def _profiles(arr, rows, source, fixed_R) -> Observations:
    for c in ("r", "h", "sigma"):
        if c not in arr:
            raise ParameterError("DATA", f"no column {c}", "columns R, r, h, sigma (one row per profile point)")
    unknown = sorted(set(arr) - {"R", "r", "h", "sigma", "sphere"})
    if unknown:
        raise ParameterError("header", unknown[0], "columns among R, r, h, sigma, sphere (profiles)")
    n = arr["h"].size
    R = _radius(arr, rows, fixed_R, n)
    _positive(arr, "r", rows, allowed=">= 0 [m] (radius from the axis)", zero_ok=True)
    _positive(arr, "h", rows, allowed="> 0 [m] (a gap height)")
    _positive(arr, "sigma", rows, allowed="> 0 [m] (the standard deviation)")
    key = arr["sphere"] if "sphere" in arr else R
    labels, first, inv = np.unique(np.asarray(key).astype(str) if "sphere" in arr else key,
                                   return_index=True, return_inverse=True)
    Rs = np.empty(labels.size)
    for j in range(labels.size):
        rj = R[inv == j]
        if np.ptp(rj) > 1e-12 * rj.max():
            k = int(np.nonzero(inv == j)[0][np.argmax(rj != rj[0])])
            raise ParameterError(_where(rows, k, "R"), float(R[k]), f"the same R in every row of sphere {labels[j]}")
        Rs[j] = rj[0]
    names = tuple(str(s) if "sphere" in arr else f"R = {s * 1e3:.4g} mm" for s in labels)
    return Observations("profiles", Rs, names, inv.astype(int), np.full(n, "h"), arr["r"], arr["h"],
                        arr["sigma"], source)


def _unfilled(var) -> np.ndarray:
    """A variable's values with netCDF's *default* fill (the padding of unwritten cells,
    9.97e36 for doubles, which carries no _FillValue attribute for CF decoding to see) as NaN."""
    import netCDF4

    v = np.asarray(var.values, float)
    dt = np.dtype(var.encoding.get("dtype", v.dtype))
    key = f"{dt.kind}{dt.itemsize}"
    if "_FillValue" not in var.encoding and key in netCDF4.default_fillvals and dt.kind == "f":
        v = np.where(v == float(netCDF4.default_fillvals[key]), np.nan, v)
    return v


def _read_netcdf(p: Path, fixed_R) -> Observations:
    import xarray as xr

    try:
        # CF decoding: _FillValue / missing_value become NaN (not 9.97e36 m of gap) and packed
        # variables are unpacked (scale_factor, add_offset); times are left alone
        ds = xr.open_dataset(p, engine="netcdf4", mask_and_scale=True, decode_times=False)
    except Exception as e:  # noqa: BLE001 - any reader failure is bad data, one line
        raise ParameterError("DATA", str(p), "a readable netCDF file", hint=type(e).__name__) from None
    with ds:
        for c in ("r", "h", "sigma"):
            if c not in ds:
                raise ParameterError("DATA", f"no variable {c}", "variables R(sphere), r and h (sphere, point), sigma")
        f = {}
        for c in ("R", "r", "h", "sigma"):
            if c in ds:
                f[c] = _unit_factor(c, ds[c].attrs.get("units"), f"variable {c}")
        try:
            h, r, sig = (_unfilled(ds[c]) for c in ("h", "r", "sigma"))
        except (TypeError, ValueError):
            raise ParameterError("DATA", str(p), "numeric variables r, h and sigma") from None
        if h.ndim not in (1, 2):
            raise ParameterError("variable h", f"{h.ndim} dimensions", "(point) or (sphere, point)")
        h = np.atleast_2d(h) * f["h"]
        ns = h.shape[0]
        try:
            r = np.broadcast_to(np.atleast_2d(r) * f["r"], h.shape)
            sig = sig * f["sigma"]
            sig = np.broadcast_to(sig.reshape(-1, 1) if sig.ndim == 1 and sig.size == ns else sig, h.shape)
        except ValueError:
            raise ParameterError("variables r, sigma", f"shapes {r.shape}, {sig.shape}",
                                 f"the shape of h {h.shape} (or r per point, sigma per sphere)") from None
        if "R" in ds:
            Rv = np.asarray(ds["R"].values, float).reshape(-1) * f["R"]
            if Rv.size != ns:
                raise ParameterError("variable R", f"{Rv.size} values", f"one per sphere ({ns})")
        else:
            Rv = None
    for name, v in (("h", h), ("r", r)):
        if np.isinf(v).any():
            k = np.argwhere(np.isinf(v))[0]
            raise ParameterError(f"variable {name}, index {tuple(int(i) for i in k)}", float(v[tuple(k)]),
                                 "a finite value (NaN or the fill value marks a missing point)")
    m = np.isfinite(h) & np.isfinite(r)
    idx = np.nonzero(m)
    if idx[0].size == 0:
        raise ParameterError("DATA", str(p), "at least one finite profile point")
    arr = {"r": r[m], "h": h[m], "sigma": np.asarray(sig)[m],
           LABEL: np.asarray([f"sphere {i}" for i in idx[0]], object)}
    if Rv is not None:
        arr["R"] = Rv[idx[0]]
    return _profiles(arr, None, str(p), fixed_R)
