"""Storage: results as xarray Datasets written with netCDF4.

Owns the variable names, units and long names of docs/datasets.md, the one encoder from
solve records to a Dataset (:func:`encode`, used by `solve --save`, sweeps and checkpoints'
records), the provenance attributes (package version, model, solver settings, creation
time, git commit), the atomic write (:func:`write_atomic`) and the reader that refuses
foreign files (:func:`open_result`).
"""

from __future__ import annotations

import datetime as _dt
import errno
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from . import __version__, code_digest
from .dynamics.scene import Outcome
from .models import registry
from .scales import LONG_NAMES as MATERIAL_LONG_NAMES
from .scales import UNITS as MATERIAL_UNITS

#: (units, long_name) of every result variable.
VARIABLES = {
    "lam": ("1", "elastic Leidenfrost number lambda (Eq. 4)"),
    "h_center": ("1", "gap at the centre h~(0) in units of delta_H"),
    "h_neck": ("1", "minimum gap (neck) in units of delta_H"),
    "r_neck": ("1", "radius of the minimum gap in units of l_H (0: no neck)"),
    "p_neck": ("1", "film pressure at the neck in units of P_H"),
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
    "lH_over_R": ("1", "finite-size parameter l_H / R"),
    "slenderness": ("1", "film slenderness: gap / lateral film scale, h(0) / (a l_H)"),
    "valid": ("1", "1: the scene is inside the assumptions of the model used; 0: not (see warning)"),
    "warning": ("1", "why the point is not valid for its model (empty when valid)"),
    **{f"error_{q}": ("1", f"measured relative error of {q} for the rung used at this point (discretisation,"
                           " finite size, lateral coupling; NaN: not measured)")
       for q in ("h_center", "h_neck", "r_neck", "p_max")},
}
for _k, _u in MATERIAL_UNITS.items():
    VARIABLES[_k] = (_u, MATERIAL_LONG_NAMES[_k])
# each model's own per-point results (its extras), as the model declares them
for _m in registry.REGISTRY.values():
    VARIABLES.update({_k: (_u, f"{_m.name}: {_ln}") for _k, (_u, _ln) in _m.variables.items()})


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
        "leidensweep_code_digest": code_digest(),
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


#: Scalars of one solve, in every dataset and checkpoint.
SCALARS = ("lam", "h_center", "h_neck", "r_neck", "p_neck", "h0", "p_max", "iterations", "wall_time_s",
           "residual", "force_error", "mass_error")
#: Profiles of one solve, over `node`.
PROFILES = ("r", "h", "p")
#: Evidence kept even for a failed solve (its values are NaN).
_KEPT_IF_FAILED = ("iterations", "wall_time_s", "residual")


def record(sol) -> dict:
    """The plain-data record of one solve (what checkpoints hold and :func:`encode` reads)."""
    rec = {k: float(getattr(sol, k)) for k in SCALARS}
    rec.update(converged=bool(sol.converged), message=sol.message, model_used=sol.rung, r=sol.r, h=sol.h,
               p=sol.p, warnings=list(sol.warnings), slenderness=float(sol.slenderness))
    for k, v in sol.extras.items():
        rec[f"x_{k}"] = v
    for q, v in sol.accuracy.items():  # stored beside the model's extras (checkpoints keep them)
        rec[f"x_error_{q}"] = float(v)
    return rec


def extra_names(records: list[dict]) -> list[str]:
    """The model's extra results present in these records (`x_<name>` keys), in order."""
    return list(dict.fromkeys(k for r in records for k in r if k.startswith("x_")))


def encode(records: list[dict], *, dims: tuple = (), shape: tuple = (), coords: dict | None = None,
           scales: list | None = None, material: dict | None = None, attrs: dict | None = None,
           checks: list | None = None):
    """The one encoder: records of solves (C order over `dims`) to an xarray Dataset.

    Scalars over `dims`, profiles over `dims + ("node",)` NaN-padded to the longest mesh
    (with a NaN fill value in `.encoding`), `converged`, `message`, `model_used`; with
    `scales` (one Scales per record) the Hertzian scales, l_H/R and the heights in metres;
    `material` adds the fixed material parameters as scalars.  Every point gets `valid`
    and `warning`, dimensional ones also `slenderness`, from `checks` (one (slenderness,
    warnings) per record, as the model judged it: :func:`leidensweep.models.registry.assess`);
    this function only encodes.  A record that did not
    converge has NaN values (and keeps its iteration count, time and residual): a failed
    solve is never written as a number.  Units and long names come from VARIABLES.
    """
    import xarray as xr

    n = len(records)
    nodes = max((len(r["r"]) for r in records if "r" in r), default=1)
    data = {k: np.full(n, np.nan) for k in SCALARS}
    conv = np.zeros(n, dtype=np.int8)
    prof = {k: np.full((n, nodes), np.nan) for k in PROFILES}
    for i, rec in enumerate(records):
        conv[i] = rec["converged"]
        for k in SCALARS if rec["converged"] else _KEPT_IF_FAILED:
            data[k][i] = rec.get(k, np.nan)
        data["lam"][i] = rec["lam"]
        if rec["converged"]:
            for k in PROFILES:
                prof[k][i, : len(rec[k])] = rec[k]
    coords = dict(coords or {})
    var = {k: (dims, data[k].reshape(shape)) for k in SCALARS if k not in coords}
    var["converged"] = (dims, conv.reshape(shape))
    var["message"] = (dims, np.array([str(r.get("message", "")) for r in records], dtype=str).reshape(shape))
    var["model_used"] = (dims, np.array([str(r.get("model_used", "")) for r in records], dtype=str).reshape(shape))
    for k in PROFILES:
        var[k] = (dims + ("node",), prof[k].reshape(shape + (nodes,)))
    valid = np.ones(n, dtype=np.int8)
    warning = [""] * n
    if scales is not None:
        for k in ("l_H", "delta_H", "P_H", "lH_over_R"):
            var[k] = (dims, np.array([getattr(sc, k) for sc in scales], dtype=float).reshape(shape))
        var["h_center_m"] = (dims, data["h_center"].reshape(shape) * var["delta_H"][1])
        var["h_neck_m"] = (dims, data["h_neck"].reshape(shape) * var["delta_H"][1])
        slender = np.array([c[0] for c in checks], dtype=float)
        var["slenderness"] = (dims, slender.reshape(shape))
        for i, (_, w) in enumerate(checks):
            valid[i], warning[i] = not w, "; ".join(w)
    var["valid"] = (dims, valid.reshape(shape))
    var["warning"] = (dims, np.array(warning, dtype=str).reshape(shape))
    var.update(_extra_variables(records, dims, shape))
    for k, v in (material or {}).items():
        if k not in coords:
            var[k] = ((), float(v))
    ds = xr.Dataset(var, coords=coords)
    for k in PROFILES:
        ds[k].encoding["_FillValue"] = np.nan
    ds.attrs.update(attrs or {})
    return annotate(ds)


def _extra_variables(records, dims, shape) -> dict:
    """A model's own per-point results (drop: outcome, event times), one variable each."""
    out = {}
    for k in extra_names(records):
        vals = [r.get(k) for r in records]
        if any(isinstance(v, str) for v in vals):
            out[k[2:]] = (dims, np.array([str(v or "") for v in vals], dtype=str).reshape(shape))
        else:
            out[k[2:]] = (dims, np.array([np.nan if v is None else float(v) for v in vals]).reshape(shape))
    return out


def solution_to_dataset(sol):
    """One solution as a Dataset (`solve --save`): profiles over `node`, scalars, evidence."""
    attrs = {**provenance(sol.model, sol.settings), "message": sol.message, "geometry": sol.geometry}
    return encode([record(sol)], scales=None if sol.scales is None else [sol.scales],
                  material=None if sol.material is None else sol.material.asdict(), attrs=attrs,
                  checks=[(sol.slenderness, list(sol.warnings))])


#: (units, long_name) of a drop's variables (dimensional, SI)
DROP_VARIABLES = {
    "time": ("s", "time since release"),
    "D": ("m", "height of the undeformed lowest point above the plate"),
    "V": ("m/s", "rate of change of D (negative: moving down)"),
    "force": ("1", "film force / weight"),
    "support": ("1", "support force / weight"),
    "h_center": ("m", "gap at the centre"),
    "h_neck": ("m", "minimum gap"),
    "r_neck": ("m", "radius of the minimum gap (0: no neck)"),
    "min_gap": ("m", "minimum gap over the film"),
    "r_contact": ("m", "largest radius with the gap below the contact height (0: none)"),
    "kinetic": ("J", "kinetic energy of the sphere"),
    "gravity": ("J", "gravitational energy W D"),
    "film_work": ("J", "work done on the sphere by the film since the start"),
    "support_work": ("J", "work done on the sphere by the support since the start"),
    "elastic": ("J", "elastic energy of a ringing sphere (its modes and static correction; 0 when quasi-static)"),
    "contact_work": ("J", "work done on the sphere by the plate's contact law since the start"),
    "damping_work": ("J", "energy dissipated by the gel's damping since the start"),
    "collocation_work": ("J", "work of the load through the antisymmetric part of a ringing sphere's collocated"
                         " compliance since the start (not stored as elastic energy; a discretisation's residue)"),
    "mass_error": ("1", "vapour mass balance of the step: |storage - production + outflow| / production"),
    "evaporated": ("m^3", "vapour volume produced since the start"),
    "ablated": ("m^3", "gel volume ablated since the start"),
    "frame_time": ("s", "time of a stored profile"),
    "r": ("m", "radius on the plate"),
    "h": ("m", "gap h(r, t) at the stored frames"),
    "p": ("Pa", "film pressure P(r, t) at the stored frames"),
    "a": ("m", "ablated depth a(r, t) at the stored frames"),
}


def drop_dataset(run):
    """A drop (:class:`leidensweep.dynamics.run.DropRun`) as a Dataset over `time` (every
    step) and `frame` x `node` (stored profiles), SI units, with its outcome, events and
    evidence as attributes."""
    import xarray as xr

    res, u = run.result, run.units
    sc, H = u.scales, res.history
    W, dH, lH = sc.F, sc.delta_H, sc.l_H
    t = run.time_s
    series = {"D": H.h0 * dH, "V": H.V * dH / u.T, "force": H.force, "support": H.support,
              "h_center": H.h_center * dH, "h_neck": H.h_neck * dH, "r_neck": H.r_neck * lH,
              "min_gap": H.min_gap * dH, "r_contact": H.r_contact * lH, "kinetic": H.kinetic * W * dH,
              "gravity": H.gravity * W * dH, "film_work": H.film_work * W * dH,
              "support_work": H.support_work * W * dH, "elastic": H.elastic * W * dH,
              "contact_work": H.contact_work * W * dH, "damping_work": H.damping_work * W * dH,
              "collocation_work": H.collocation_work * W * dH,
              "mass_error": H.mass_error, "evaporated": H.evaporated * dH * lH**2,
              "ablated": H.ablated * dH * lH**2}
    data = {k: ("time", v) for k, v in series.items()}
    data["frame_time"] = ("frame", (H.frame_t + res.t_start) * u.T)
    data["h"] = (("frame", "node"), H.frame_h * dH)
    data["p"] = (("frame", "node"), H.frame_p * sc.P_H)
    data["a"] = (("frame", "node"), H.frame_a * dH)
    data["r"] = ("node", res.r * lH)
    data["converged"] = ((), np.int8(res.outcome != Outcome.FAILED))
    summ = run.summary()
    attrs = {**provenance("drop", {"compliance": run.compliance, **res.settings}),
             "outcome": res.outcome, "message": res.message, "steps": res.steps,
             "lam": res.lam, "valid": int(run.valid), "warnings": "; ".join(run.warnings),
             "scene": json.dumps(run.scene.__dict__, default=str),
             "material": json.dumps(u.material.asdict()), "summary": json.dumps(summ),
             "l_H": sc.l_H, "delta_H": sc.delta_H, "P_H": sc.P_H, "film_time_s": u.T}
    ds = xr.Dataset(data, coords={"time": t}, attrs=attrs)
    for k, (unit, ln) in DROP_VARIABLES.items():
        if k in ds.variables:
            ds[k].attrs.update(units=unit, long_name=ln)
    return ds


def displacement_dataset(sol):
    """The displacement field of a finite-sphere solution (vertices of the FE mesh),
    dimensional when the solve was dimensional, else in units of R; written by
    `solve --model fem --save`."""
    import xarray as xr

    f = sol.field
    R = sol.material.R if sol.material is not None else 1.0
    E = sol.material.E if sol.material is not None else 1.0
    unit = "m" if sol.material is not None else "R"
    return xr.Dataset(
        {"r": ("vertex", f.r * R, {"units": unit, "long_name": "radius of the mesh vertex"}),
         "z": ("vertex", f.z * R, {"units": unit, "long_name": "height above the sphere centre"}),
         "u_r": ("vertex", f.u_r * R, {"units": unit, "long_name": "radial displacement"}),
         "u_z": ("vertex", f.u_z * R, {"units": unit, "long_name": "vertical displacement (top pole fixed)"}),
         "triangles": (("triangle", "corner"), f.triangles, {"units": "1", "long_name": "mesh connectivity"})},
        attrs={"lam": sol.lam, "lH_over_R": f.lH_over_R, "nu": f.nu, "E_scale_Pa": E},
    )


def save_solution(sol, path, overwrite: bool = True) -> list[Path]:
    """`solve --save`: the solution's dataset at `path`, and for a fem solution that kept its
    FE field (the reference path) the displacement field beside it (`.displacement.nc`)."""
    out = [write_atomic(solution_to_dataset(sol), path, overwrite)]
    if getattr(sol, "field", None) is not None:
        out.append(write_atomic(displacement_dataset(sol), Path(path).with_suffix(".displacement.nc"), overwrite))
    return out


def fsync_replace(tmp: Path, final: Path, overwrite: bool = True) -> None:
    """Flush a finished temporary file to disk, then rename it over `final` (atomic).  With
    overwrite False it is published only if `final` does not exist at that instant (a hard
    link, atomic: of two writers racing for one new name, one wins and the other gets
    FileExistsError); where hard links are not supported, the name is claimed by an
    exclusive create first."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    if overwrite:
        os.replace(tmp, final)
        return
    try:
        os.link(tmp, final)
    except FileExistsError:
        raise
    except OSError:   # no hard links here: claim the name, then replace our own claim
        os.close(os.open(final, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        os.replace(tmp, final)
        return
    os.unlink(tmp)


def write_atomic(ds, path: str | os.PathLike, overwrite: bool = True) -> Path:
    """Write a Dataset to netCDF4 under a temporary name, fsync it, then rename it into place
    (a reader never sees a half-written file; a crash leaves the old file or none).  With
    overwrite False an existing file is never replaced, even one created meanwhile
    (FileExistsError; fsync_replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        try:
            ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
        except RuntimeError as e:
            raise _netcdf_write_error(e, path) from None
        fsync_replace(tmp, path, overwrite)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _netcdf_write_error(e: RuntimeError, path: Path) -> OSError:
    """The OSError for a failed netCDF write: the netCDF-C library reports a full disk as a
    RuntimeError ("NetCDF: HDF error"), which says neither the file nor the cause."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:  # pragma: no cover - the folder went away meanwhile
        free = 0
    full = free < 16 << 20
    return OSError(errno.ENOSPC if full else errno.EIO,
                   f"the netCDF library could not write it ({e})"
                   + (f": its disk is full ({free / 1e6:.3g} MB free)" if full else ""), str(path))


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
