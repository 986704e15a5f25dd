"""crosscheck: multibody cross-check of a planar parachute-projectile system.

The public API, in five lines::

    import crosscheck
    scenario = crosscheck.load_scenario("models/zhu_liu_2009.toml")
    trajectory = crosscheck.run(scenario, "lagrange")     # a Trajectory
    frame = trajectory.to_frame()                         # its pandas DataFrame
    crosscheck.compare(trajectory, crosscheck.run(scenario, "newton"))  # metrics per channel

``import crosscheck`` loads nothing heavy: each name of the API is imported on first use (a
module ``__getattr__``, as numpy and scipy do), so that ``crosscheck --version`` or
``crosscheck backends`` start without numba, pandas or scipy.  numba's cache is pointed at
its directory by the first module that defines a kernel (:mod:`crosscheck.physics`,
:mod:`crosscheck.integrate`), not here.
"""

from __future__ import annotations

import sys
import types
from importlib import import_module
from typing import TYPE_CHECKING

from ._version import __version__

if TYPE_CHECKING:  # for type checkers and editors; at run time __getattr__ imports them
    from .errors import (
        BackendError,
        CrosscheckError,
        NotApplicableError,
        ScenarioError,
        UsageError,
    )
    from .scenario import Scenario, load_scenario
    from .trajectory import Trajectory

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

#: the names of the API that another module defines: name -> that module (imported on use)
_LAZY = {
    "load_scenario": ".scenario",
    "Scenario": ".scenario",
    "Trajectory": ".trajectory",
    "CrosscheckError": ".errors",
    "ScenarioError": ".errors",
    "UsageError": ".errors",
    "BackendError": ".errors",
    "NotApplicableError": ".errors",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(module, __name__), name)
    globals()[name] = value  # found at once the next time
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def backend_names() -> list[str]:
    """The names of the registered backends.

    Returns
    -------
    list of str
        The registry's names, as ``crosscheck backends`` lists them.
    """
    from .backends import REGISTRY

    return list(REGISTRY)


def run(scenario: Scenario | str, backend: str = "lagrange", **settings) -> Trajectory:
    """Run one backend on a scenario.

    Parameters
    ----------
    scenario : Scenario or str or pathlib.Path
        A scenario, or the path of a scenario file.
    backend : str
        A registered backend's name (:func:`backend_names`); default ``"lagrange"``.
    **settings
        Overrides of the backend's numerical settings, e.g. ``rtol=1e-12`` (each backend's
        ``Settings`` dataclass documents its fields and defaults).

    Returns
    -------
    Trajectory
        The samples from deployment to the stop, with the run's record in ``meta``.

    Raises
    ------
    ScenarioError
        When the file or a setting is wrong (one line naming the key and the value).
    NotApplicableError
        When the backend cannot represent the scenario (a spatial case for a planar backend).
    BackendError
        When the integration fails (one line).
    """
    from .backends import get_backend
    from .scenario import Scenario, load_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return get_backend(backend).run(scenario, **settings)


def compare(trajectory: Trajectory, reference: Trajectory):
    """Metrics of a trajectory against a reference on their common time grid, per channel.

    Parameters
    ----------
    trajectory : Trajectory
        The run compared.
    reference : Trajectory
        The run it is compared with.

    Returns
    -------
    crosscheck.compare.Comparison
        Per channel: the largest absolute difference, RMS, normalised RMS and Theil's U, read with
        ``comparison.metric(channel, name)`` or ``comparison.to_frame()``.

    Raises
    ------
    ComparisonError
        When the two runs share no time span.
    """
    from .compare import compare as compare_trajectories

    return compare_trajectories(trajectory, reference)


class _Package(types.ModuleType):
    """The package's module type: it keeps the function :func:`compare` as the attribute
    ``crosscheck.compare`` when the submodule of the same name is imported later (the import
    system binds every loaded submodule as an attribute of its package)."""

    def __setattr__(self, name: str, value) -> None:
        if name == "compare" and isinstance(value, types.ModuleType):
            return  # the submodule stays reachable as sys.modules["crosscheck.compare"]
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
