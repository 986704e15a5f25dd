"""The backend registry: an explicit dict from name to class (``base.REGISTRY``, filled here).

Heavy engines (exudyn, pymunk, mujoco, sympy) are imported inside their backend's methods, so this
module imports without them.
"""

from __future__ import annotations

from ..errors import UnknownBackendError
from .base import REGISTRY, Backend, BackendError, Capability, RawSolution
from .exudyn.backend import ExudynBackend
from .exudyn.tree import ExudynTreeBackend
from .lagrange import LagrangeBackend
from .mujoco.backend import MujocoBackend
from .newton import NewtonBackend
from .point_mass import PointMassBackend
from .pymunk.backend import PymunkBackend
from .symbolic import SymbolicBackend

# the one registry object, base.REGISTRY, filled here with every backend
REGISTRY.update(
    {
        LagrangeBackend.name: LagrangeBackend,
        ExudynBackend.name: ExudynBackend,
        ExudynTreeBackend.name: ExudynTreeBackend,
        PymunkBackend.name: PymunkBackend,
        MujocoBackend.name: MujocoBackend,
        SymbolicBackend.name: SymbolicBackend,
        NewtonBackend.name: NewtonBackend,
        PointMassBackend.name: PointMassBackend,
    }
)


def get_backend(name: str) -> Backend:
    """An instance of the backend called ``name``; a clear error lists the known ones."""
    try:
        return REGISTRY[name]()
    except KeyError:
        raise UnknownBackendError(
            f"unknown backend {name!r} (known: {', '.join(REGISTRY)})"
        ) from None


__all__ = [
    "Backend",
    "BackendError",
    "Capability",
    "RawSolution",
    "REGISTRY",
    "get_backend",
    "UnknownBackendError",
]
