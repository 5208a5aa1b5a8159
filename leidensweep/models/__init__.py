"""The model ladder (docs/physics.md): rigid and hertz closed forms, the halfspace solver."""

from .result import Solution
from .rigid import solve_rigid
from .hertz import solve_hertz
from .halfspace import SolverSettings, solve_halfspace

__all__ = ["Solution", "SolverSettings", "solve_rigid", "solve_hertz", "solve_halfspace"]
