"""Storage: results as xarray Datasets written with netCDF4.

Owns the variable names, units and long names of docs/datasets.md, and the provenance
attributes (package version, model, solver settings, creation time, git commit).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import subprocess
from pathlib import Path

import numpy as np

from . import __version__
from .scales import LONG_NAMES as MATERIAL_LONG_NAMES
from .scales import UNITS as MATERIAL_UNITS

#: (units, long_name) of every result variable.
VARIABLES = {
    "lam": ("1", "elastic Leidenfrost number lambda (Eq. 4)"),
    "h_center": ("1", "gap at the centre h~(0) in units of delta_H"),
    "h_neck": ("1", "minimum gap (neck) in units of delta_H"),
    "r_neck": ("1", "radius of the minimum gap in units of l_H (0: no neck)"),
    "h0": ("1", "rigid-body offset h0 of Eq. S12 in units of delta_H"),
    "p_max": ("1", "maximum film pressure in units of P_H"),
    "converged": ("1", "solver converged (1) or not (0)"),
    "iterations": ("1", "Newton iterations"),
    "wall_time_s": ("s", "wall time of the solve"),
    "residual": ("1", "max scaled Reynolds residual at exit"),
    "force_error": ("1", "relative force-balance error |3 int r P dr - 1|"),
    "mass_error": ("1", "relative vapour mass-balance mismatch at r = 2a"),
    "model_used": ("1", "rung of the model ladder that solved the point (model = auto chooses)"),
    "message": ("1", "solver message (why a point failed, or how it converged)"),
    "r": ("1", "radius r~ = r / l_H"),
    "h": ("1", "gap h~ = h / delta_H"),
    "p": ("1", "film pressure P~ = P / P_H"),
    "l_H": ("m", "Hertz contact radius l_H"),
    "delta_H": ("m", "Hertz deflection scale delta_H = l_H^2 / R"),
    "P_H": ("Pa", "Hertz pressure scale P_H = 3F / (2 pi l_H^2)"),
    "h_center_m": ("m", "gap at the centre"),
    "h_neck_m": ("m", "minimum gap (neck)"),
}
for _k, _u in MATERIAL_UNITS.items():
    VARIABLES[_k] = (_u, MATERIAL_LONG_NAMES[_k])


def git_commit() -> str:
    """The commit of the source checkout, or "" when not run from a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance(model: str, settings: dict) -> dict:
    return {
        "leidensweep_version": __version__,
        "model": model,
        "solver_settings": json.dumps(settings, default=str),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git_commit": git_commit(),
        "Conventions": "CF-1.8",
    }


def annotate(ds):
    """Attach units and long_name to every variable and coordinate we know."""
    for name in list(ds.variables):
        if name in VARIABLES:
            u, ln = VARIABLES[name]
            ds[name].attrs.setdefault("units", u)
            ds[name].attrs.setdefault("long_name", ln)
    return ds


def solution_to_dataset(sol):
    """One solution as a Dataset: profiles over `node`, scalars and diagnostics."""
    import xarray as xr

    data = {
        "r": ("node", sol.r),
        "h": ("node", sol.h),
        "p": ("node", sol.p),
    }
    for k in ("lam", "h_center", "h_neck", "r_neck", "h0", "p_max", "iterations",
              "wall_time_s", "residual", "force_error", "mass_error"):
        data[k] = ((), float(getattr(sol, k)))
    data["converged"] = ((), np.int8(bool(sol.converged)))
    if sol.scales is not None:
        for k in ("l_H", "delta_H", "P_H", "h_center_m", "h_neck_m"):
            data[k] = ((), float(getattr(sol, k)))
        for k, v in sol.material.asdict().items():
            data[k] = ((), float(v))
    ds = xr.Dataset(data)
    ds.attrs.update(provenance(sol.model, sol.settings))
    ds.attrs["message"] = sol.message
    ds.attrs["geometry"] = sol.geometry
    return annotate(ds)


def fsync_replace(tmp: Path, final: Path) -> None:
    """Flush a finished temporary file to disk, then rename it over `final` (atomic)."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, final)


def write_atomic(ds, path: str | os.PathLike) -> Path:
    """Write a Dataset to netCDF4 under a temporary name, fsync it, then rename it into place
    (a reader never sees a half-written file; a crash leaves the old file or none)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
        fsync_replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def open_result(path: str | os.PathLike):
    """Open a leidensweep dataset; ValueError (one line) for anything else."""
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
    except Exception as e:  # netCDF4/h5py/xarray raise many types for a foreign file
        raise ValueError(f"not a netCDF file xarray can read ({type(e).__name__})") from None
    missing = [v for v in ("h_center", "h_neck", "r_neck", "converged", "r", "h", "p") if v not in ds.variables]
    if "leidensweep_version" not in ds.attrs or missing:
        ds.close()
        raise ValueError("not a leidensweep dataset" + (f" (no {', '.join(missing)})" if missing else ""))
    return ds
