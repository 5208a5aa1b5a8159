"""leidensweep: steady elastic Leidenfrost floating of soft spheres.

Physics: Binysh et al., "Modeling Leidenfrost levitation of soft elastic solids" (see
docs/physics.md).  Layers, each importing only the ones before it:

* :mod:`~leidensweep.errors`, :mod:`~leidensweep.scales` (parameters, Table S1, Eq. 4,
  the accepted lambda range), :mod:`~leidensweep.regimes` (named regime boundaries);
* :mod:`~leidensweep.kernels` (deflection and Reynolds operators), the closed-form rungs
  (:mod:`leidensweep.laws.rigid`, ``hertz``, ``cylinder``), :mod:`~leidensweep.solution` (the result type), :mod:`~leidensweep.geometry`
  (sphere and cylinder, the registry), :mod:`~leidensweep.mesh`, :mod:`~leidensweep.settings`;
* :mod:`~leidensweep.film` (the film problem and Newton), the models (halfspace, picard,
  fem, auto), :mod:`~leidensweep.scene` (the validated scene schema),
  :mod:`~leidensweep.api` (:func:`solve`);
* :mod:`~leidensweep.config`, :mod:`~leidensweep.executors`, :mod:`~leidensweep.store`,
  :mod:`~leidensweep.sweep`, :mod:`~leidensweep.fit`, :mod:`~leidensweep.power`,
  :mod:`~leidensweep.figures`, :mod:`~leidensweep.reports`, and :mod:`~leidensweep.cli`.

`import leidensweep` is cheap: :func:`solve` and the rest load on first use.
"""

import hashlib
import importlib
from functools import lru_cache
from pathlib import Path

__version__ = "0.1.0"


@lru_cache(maxsize=1)
def code_digest() -> str:
    """A digest of the code and shipped tables that compute results (every module and
    data file of the package): stored results and checkpoints are tied to it, so a change
    of the code makes them stale even where `__version__` did not move."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted([*root.rglob("*.py"), *root.glob("data/*.json")]):
        if "__pycache__" in f.parts:
            continue
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]

_LAZY = {"solve": "api", "drop": "api", "ParameterError": "errors", "Material": "scales", "Scales": "scales",
         "scales": "scales", "Scene": "scene"}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'leidensweep' has no attribute {name!r}")


__all__ = ["solve", "drop", "ParameterError", "Material", "Scales", "scales", "Scene", "__version__", "code_digest"]
