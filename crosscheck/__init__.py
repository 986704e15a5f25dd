"""crosscheck: multibody cross-check of a planar parachute-projectile system.

The public API, in five lines::

    import crosscheck
    scenario = crosscheck.load_scenario("models/zhu_liu_2009.toml")
    trajectory = crosscheck.run(scenario, "lagrange")     # a Trajectory
    frame = trajectory.to_frame()                         # its pandas DataFrame
    crosscheck.compare(trajectory, crosscheck.run(scenario, "newton"))  # metrics per channel
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from . import _numba_cache

_numba_cache.configure()  # before any module that defines a cached kernel is imported

try:
    __version__ = version("crosscheck")
except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
    __version__ = "0+unknown"

# the submodule crosscheck.compare is loaded here, before the function of the same name below
# replaces it as the package's attribute (a later import finds it loaded and leaves that be)
from . import compare as _comparison  # noqa: E402
from .errors import (  # noqa: E402
    BackendError,
    CrosscheckError,
    NotApplicableError,
    ScenarioError,
    UsageError,
)
from .scenario import Scenario, load_scenario  # noqa: E402
from .trajectory import Trajectory  # noqa: E402

__all__ = [
    "__version__",
    "load_scenario",
    "Scenario",
    "run",
    "backend_names",
    "compare",
    "Trajectory",
    "CrosscheckError",
    "ScenarioError",
    "UsageError",
    "BackendError",
    "NotApplicableError",
]


def backend_names() -> list[str]:
    """The names of the registered backends."""
    from .backends import REGISTRY

    return list(REGISTRY)


def run(scenario: Scenario | str, backend: str = "lagrange", **settings) -> Trajectory:
    """Run ``backend`` on ``scenario`` (a :class:`Scenario` or the path of a scenario file).

    ``settings`` override the backend's numerical settings (``rtol=1e-12``).  Raises
    :class:`BackendError` on a numerical failure and :class:`ScenarioError` on a bad value.
    """
    from .backends import get_backend

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return get_backend(backend).run(scenario, **settings)


def compare(trajectory: Trajectory, reference: Trajectory):
    """Metrics of ``trajectory`` against ``reference`` on their common time grid, per channel
    (:func:`crosscheck.compare.compare`)."""
    return _comparison.compare(trajectory, reference)
