"""What every study's session starts from, a sweep's or a Monte Carlo study's: the names it
runs (backends and metrics, checked in one line each) and the identity ``--resume``
compares.  :mod:`.study` and :mod:`.montecarlo.study` both start here."""

from __future__ import annotations

from collections.abc import Sequence

from ..backends import REGISTRY
from ..scenario import Scenario, ScenarioError
from .design import Design
from .outputs import METRICS, NEEDS_DESIGN, SPATIAL_METRICS

__all__ = ["check_names", "identity"]


def check_names(
    backends: Sequence[str], metrics: Sequence[str], scenario: Scenario | None = None
) -> None:
    """Unknown backend or metric names are one-line errors, and so are a metric of the design
    point for a ``scenario`` without a [design] table and a spatial metric for a planar one."""
    for b in backends:
        if b not in REGISTRY:
            raise ScenarioError(
                "--backends", "backend", b, f"unknown backend (known: {', '.join(REGISTRY)})"
            )
    for m in metrics:
        if m not in METRICS:
            raise ScenarioError(
                "--metrics", "metric", m, f"unknown metric (known: {', '.join(METRICS)})"
            )
    for m in metrics:
        if scenario is not None and not scenario.simulation.spatial and m in SPATIAL_METRICS:
            raise ScenarioError(
                "--metrics",
                "metric",
                m,
                f'{scenario.source} is planar: {m} needs simulation.model = "spatial"',
            )
        if scenario is not None and scenario.design is None and m in NEEDS_DESIGN:
            raise ScenarioError(
                "--metrics",
                "metric",
                m,
                f"{scenario.source} has no [design] table (altitude, speed) to give it",
            )
    if not backends or not metrics:
        raise ScenarioError(
            "--backends", "backends", ",".join(backends), "give at least one backend and one metric"
        )
    if scenario is not None and scenario.simulation.spatial:
        from ..backends.base import Capability

        able = [n for n, cls in REGISTRY.items() if Capability.SPATIAL in cls.capabilities]
        if not any(b in able for b in backends):  # every row would be "not applicable"
            raise ScenarioError(
                "--backends",
                "backends",
                ",".join(backends),
                f'none runs a spatial scenario (simulation.model = "spatial"); those that do: '
                f"{', '.join(able) or 'none yet'}",
            )


def identity(scenario: Scenario, design: Design, metrics: Sequence[str]) -> dict:
    """What ``--resume`` requires to be unchanged: the scenario, the design, the metrics."""
    return {"scenario": scenario.digest(), "metrics": list(metrics), **design.identity()}
