"""leidensweep: steady elastic Leidenfrost floating of soft spheres.

Physics: Binysh et al., "Modeling Leidenfrost levitation of soft elastic solids" (see
docs/).  Layout: :mod:`leidensweep.scales` (parameters, Hertzian scales, lambda),
:mod:`leidensweep.mesh` and :mod:`leidensweep.kernels` (discretisation),
:mod:`leidensweep.models` (the model ladder), :mod:`leidensweep.store` (netCDF output),
:mod:`leidensweep.cli` (the command line, a thin layer over :func:`solve`).
"""

__version__ = "0.1.0"

from .api import solve  # noqa: E402
from .errors import ParameterError  # noqa: E402
from .scales import Material, Scales, scales  # noqa: E402

__all__ = ["solve", "ParameterError", "Material", "Scales", "scales", "__version__"]
