"""Checkpoints of a sweep: each finished chunk written atomically (fsync, rename) to
`.<output>.part/chunk-NNNNN.npz` as plain arrays, read back with ``allow_pickle=False`` (a
crafted file cannot run code), bounded in size and typed per entry, and tied to the config
digest, the run digest (solver settings and package version), the names of the point keys
and the chunk's grid points; a damaged or foreign chunk is not used (its caller solves it
again)."""

from __future__ import annotations

import json
import os
import shutil
import stat
import sys
from pathlib import Path

import numpy as np

from .store import PROFILES, SCALARS, extra_names, fsync_replace


# -- checkpoints ---------------------------------------------------------------------------
def part_dir(path: Path) -> Path:
    return path.with_name(f".{path.name}.part")


def chunk_file(pdir: Path, idx: int) -> Path:
    return pdir / f"chunk-{idx:05d}.npz"


def encode_chunk(records: list[dict], meta: dict) -> dict:
    """A chunk as plain arrays (no object arrays: it is read back with allow_pickle=False)."""
    n = len(records)
    width = len(meta["key_names"])
    keys = np.array([[np.nan if v is None else v for v in r["key"]] for r in records], float).reshape(n, width)
    arrs = {"meta": np.array(json.dumps(meta)), "keys": keys}
    for k in SCALARS:
        arrs[k] = np.array([float(r.get(k, np.nan)) for r in records])
    arrs["converged"] = np.array([bool(r["converged"]) for r in records])
    arrs["message"] = np.array([str(r.get("message", "")) for r in records], dtype=str)
    arrs["model_used"] = np.array([str(r.get("model_used", "")) for r in records], dtype=str)
    arrs["warnings"] = np.array([json.dumps(r.get("warnings", [])) for r in records], dtype=str)
    arrs["slenderness"] = np.array([float(r.get("slenderness", np.nan)) for r in records])
    for k in extra_names(records):
        vals = [r.get(k) for r in records]
        if any(isinstance(v, str) for v in vals):
            arrs[f"xs{k}"] = np.array([str(v or "") for v in vals], dtype=str)
        else:
            arrs[f"xf{k}"] = np.array([np.nan if v is None else float(v) for v in vals])
    sizes = np.array([r["r"].size if "r" in r else 0 for r in records], dtype=np.int64)
    arrs["sizes"] = sizes
    for k in PROFILES:
        parts = [np.asarray(r[k], float) for r in records if "r" in r]
        arrs[k] = np.concatenate(parts) if parts else np.zeros(0)
    return arrs


def decode_chunk(z) -> list[dict]:
    out = []
    offs = np.concatenate(([0], np.cumsum(z["sizes"])))
    for i, key in enumerate(z["keys"]):
        rec = {k: float(z[k][i]) for k in SCALARS}
        rec.update(key=[None if np.isnan(v) else float(v) for v in key], converged=bool(z["converged"][i]),
                   message=str(z["message"][i]), model_used=str(z["model_used"][i]),
                   warnings=json.loads(str(z["warnings"][i])), slenderness=float(z["slenderness"][i]))
        for name in z.files:
            if name.startswith(("xsx_", "xfx_")):
                rec[name[2:]] = str(z[name][i]) if name.startswith("xs") else float(z[name][i])
        if z["sizes"][i] > 0:
            for k in PROFILES:
                rec[k] = np.array(z[k][offs[i] : offs[i + 1]])
        out.append(rec)
    return out


def write_chunk(pdir: Path, idx: int, records: list[dict], meta: dict) -> None:
    """Checkpoint one finished chunk atomically: an npz of plain arrays, fsynced, renamed."""
    final = chunk_file(pdir, idx)
    tmp = final.with_suffix(".tmp")
    try:
        remove_entry(tmp)   # whatever a killed run (or anyone) left there
        with open(tmp, "wb") as fh:
            np.savez(fh, **encode_chunk(records, {**meta, "chunk": idx}))
        fsync_replace(tmp, final)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write checkpoint {final}: {e.strerror or e}; the chunks finished"
                          f" so far are kept in {pdir}: free space (or fix permissions) and re-run"
                          " the same command") from None


#: Uncompressed bytes a checkpoint may hold: the arrays of a chunk's records (profiles of a
#: few thousand nodes each) are far below this; a member that inflates past it is refused
#: before it is decompressed.
MAX_CHUNK_BYTES = 64 << 20


_CHUNK_BYTES_PER_POINT = 1 << 20


#: dtype kind each checkpoint array must have (b bool, f float, i int, U text)
_CHUNK_KINDS = {"keys": "f", "converged": "b", "message": "U", "model_used": "U", "warnings": "U",
                "slenderness": "f", "sizes": "i", "meta": "U", **{k: "f" for k in SCALARS},
                **{k: "f" for k in PROFILES}}


def remove_entry(path: Path) -> None:
    """Remove whatever sits at a path this run owns (a file, link, FIFO or folder)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _check_chunk(fh, z, n_keys: int) -> None:
    """Bound and type a checkpoint before decoding it (ValueError says why)."""
    if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
        raise ValueError("not a regular file")
    limit = MAX_CHUNK_BYTES + n_keys * _CHUNK_BYTES_PER_POINT
    if sum(i.file_size for i in z.zip.infolist()) > limit:
        raise ValueError(f"its arrays inflate past {limit >> 20} MiB")
    for name in z.files:
        kind = _CHUNK_KINDS.get(name) or ("U" if name.startswith("xs") else "f" if name.startswith("xf") else None)
        if kind is None:
            raise ValueError(f"unexpected array {name}")
        if z[name].dtype.kind != kind:
            raise ValueError(f"array {name} is {z[name].dtype}, not of kind {kind}")


def read_chunk(file: Path, meta: dict, keys: list[tuple]) -> list[dict] | None:
    """The records of a checkpoint, or None (with a one-line notice) when it is damaged,
    oversized, mistyped, not a regular file, or belongs to another run: other config,
    settings, package version or chunk plan."""
    why = None
    try:
        if not file.is_file() or file.is_symlink():   # a FIFO would block, a folder wedge
            raise ValueError("not a regular file")
        # our own handle (non-blocking: a FIFO swapped in after the check must not hang);
        # np.load leaves the file open when it raises on a damaged one
        fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            _check_chunk(fh, z, len(keys))
            got = json.loads(str(z["meta"][()]))
            if not isinstance(got, dict):
                why = "no run metadata"
            elif got.get("version") != meta["version"]:
                why = f"made by leidensweep {got.get('version')}, this is {meta['version']}"
            elif got.get("code") != meta["code"]:
                why = f"made by other code (digest {got.get('code')}, this is {meta['code']})"
            elif got.get("config_digest") != meta["config_digest"]:
                why = "it belongs to another config"
            elif got.get("run_digest") != meta["run_digest"]:
                why = "it was solved with other solver settings"
            elif got.get("key_names") != list(meta["key_names"]):
                why = (f"its points are keyed by ({', '.join(got.get('key_names') or ['lam, l_H/R, nu'])}),"
                       f" this run's by ({', '.join(meta['key_names'])})")
            elif got.get("chunk") != meta["chunk"]:
                why = f"it holds chunk {got.get('chunk')}, not {meta['chunk']}"
            if why is None:
                recs = decode_chunk(z)
                if [tuple(r["key"]) for r in recs] != [tuple(k) for k in keys]:
                    why = "its grid points are not this chunk's"
    except ValueError as e:
        # numpy's own text suggests allow_pickle=True: a checkpoint is never loaded that way
        why = ("it holds Python objects (pickled data), which a checkpoint never loads" if "pickle" in str(e)
               else str(e) if str(e) else "unreadable (ValueError)")
    except Exception as e:  # damaged files come in every shape: zip, npy, json, key errors
        why = f"unreadable ({type(e).__name__})"
    if why is not None:
        print(f"leidensweep: notice: re-solving checkpoint {file}: {why}", file=sys.stderr, flush=True)
        remove_entry(file)
        return None
    return recs


class OutputError(Exception):
    """An output or checkpoint could not be written (disk full, permissions)."""
