"""The model ladder (docs/physics.md): the closed-form rungs (rigid, hertz, the cylinder's),
the halfspace solver, the finite sphere (fem) and the Picard baseline.

Submodules are imported where they are used (``from leidensweep.models import rigid``);
this package imports none of them itself, so a low layer (the geometries) can use the
closed forms without loading the solvers.
"""
