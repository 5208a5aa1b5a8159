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

import importlib

__version__ = "0.1.0"

_LAZY = {"solve": "api", "drop": "api", "ParameterError": "errors", "Material": "scales", "Scales": "scales",
         "scales": "scales", "Scene": "scene"}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'leidensweep' has no attribute {name!r}")


__all__ = ["solve", "drop", "ParameterError", "Material", "Scales", "scales", "Scene", "__version__"]
