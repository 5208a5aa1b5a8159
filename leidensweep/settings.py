"""Numerical settings of the film solvers and the named accuracy presets.

One place for the solver knobs (tolerances, caps, the mesh family, the method) so that
configs, the CLI, the API, checkpoints and the model ladder all read the same definitions.
The presets' measured accuracy and cost: docs/benchmarks.md.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from enum import StrEnum

from .errors import ParameterError
from .mesh import MeshSpec

class Method(StrEnum):
    """The film solver: Newton (the solver) or the paper's Picard fixed point (a baseline)."""

    NEWTON = "newton"
    PICARD = "picard"


METHODS = tuple(m.value for m in Method)


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of a film solve.

    tol, step_tol: Newton stops when max |R_i| < tol, or when the relative change of h in
    a step is below step_tol and max |R_i| < sqrt(tol) (round-off floor, see film.newton);
    max_iter / max_time_s: hard caps (a capped solve is returned with converged=False;
    max_time_s bounds the whole solve: operator builds, pre-solves and iterations);
    mesh: the mesh family (:class:`leidensweep.mesh.MeshSpec`); method: "newton" (the
    solver) or "picard" (the paper's fixed-point scheme, kept as a benchmark baseline);
    h_floor: a Newton step may shrink the gap to at most this fraction; relax: Picard's
    under-relaxation of the gap update.
    """

    tol: float = 1e-9
    step_tol: float = 1e-11
    max_iter: int = 80
    max_time_s: float = 60.0
    mesh: MeshSpec = field(default_factory=MeshSpec)
    method: Method = Method.NEWTON
    h_floor: float = 0.2
    relax: float = 0.5

    def __post_init__(self):
        if self.method not in METHODS:
            raise ParameterError("method", self.method, "one of " + ", ".join(METHODS))
        object.__setattr__(self, "method", Method(self.method))
        if not (0 < self.relax <= 1):
            raise ParameterError("relax", self.relax, "0 < relax <= 1")

    def asdict(self) -> dict:
        d = asdict(self)
        d["method"] = self.method.value   # plain data: JSON, digests and attributes
        return d


class Preset(StrEnum):
    """The accuracy presets: the film-mesh families (fast, default, fine), and the finite
    sphere's FE paths (reference: the film on the FE mesh's own nodes; deformed: that path
    with the film on the deformed surface)."""

    FAST = "fast"
    DEFAULT = "default"
    FINE = "fine"
    REFERENCE = "reference"
    DEFORMED = "deformed"


#: Named accuracy presets (mesh families).
PRESETS = {
    Preset.FAST: MeshSpec(n_core=40.0, n_neck=12.0, grading=0.12, far_growth=0.12, trunc=200.0),
    Preset.DEFAULT: MeshSpec(),
    Preset.FINE: MeshSpec(refine=2.0),
}


def settings_for(preset: str = Preset.DEFAULT, **overrides) -> SolverSettings:
    """SolverSettings for a named preset; keyword overrides go to SolverSettings."""
    if preset not in PRESETS:
        raise ParameterError("preset", preset, "one of " + ", ".join(PRESETS))
    return SolverSettings(mesh=PRESETS[preset], **overrides)


def presets_digest() -> str:
    """Digest of the preset definitions and solver defaults (tables measured with them,
    like the model ladder, are stale when it changes)."""
    d = SolverSettings()
    newton = {k: getattr(d, k) for k in ("tol", "step_tol", "max_iter", "h_floor")}
    blob = json.dumps({k: asdict(v) for k, v in PRESETS.items()} | {"newton": newton}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
