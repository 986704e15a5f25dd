"""Probability distributions of Monte Carlo parameters: ``--vary KEY=NAME(ARGS)``.

``normal(mean, sd)``
    sd > 0.
``uniform(lo, hi)``
    lo < hi.
``triangular(lo, mode, hi)``
    lo ≤ mode ≤ hi, lo < hi.
``lognormal(median, sigma)``
    X = median · exp(sigma · Z), Z standard normal: ``median`` > 0 is the median of X (the
    exponential of the mean of ln X) and ``sigma`` > 0 the standard deviation of ln X.  The
    mean of X is median · exp(sigma²/2).  A quantity known as "0.062 within a factor of
    1.1 at one sigma" is ``lognormal(0.062, 0.0953)`` (ln 1.1 = 0.0953).
``truncnormal(mean, sd, lo[, hi])``
    A normal of ``mean`` and ``sd`` (those of the parent normal, not of the truncated one)
    restricted to [lo, hi]; without ``hi``, to [lo, ∞).  For a quantity that must stay
    positive: ``truncnormal(0.062, 0.002, 0)``.

Each is a frozen :mod:`scipy.stats` distribution.  Draws are made by the inverse transform,
x = F⁻¹(u) (``ppf``), from uniforms u in (0, 1): that is what lets plain random sampling and
Latin hypercube sampling (stratified u) share one code path (:mod:`.draws`).  Every mistake
is a one-line :class:`~crosscheck.scenario.ScenarioError` with source ``--vary``.
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...scenario import ScenarioError

__all__ = ["DISTRIBUTIONS", "Distribution", "parse_distribution", "uniform"]

SOURCE = "--vary"
#: name → the names of its parameters, in the order they are written
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "normal": ("mean", "sd"),
    "uniform": ("lo", "hi"),
    "triangular": ("lo", "mode", "hi"),
    "lognormal": ("median", "sigma"),
    "truncnormal": ("mean", "sd", "lo", "hi"),
}
_OPTIONAL_LAST = {"truncnormal"}  # hi may be left out: no upper limit
_CALL = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)$", re.DOTALL)


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: its name, its parameters and scipy's frozen form."""

    name: str
    args: tuple[float, ...]

    @property
    def text(self) -> str:
        """The canonical spelling, ``normal(0.062, 0.002)`` (the study's identity uses it)."""
        return f"{self.name}({', '.join(repr(float(a)) for a in self.args)})"

    @property
    def parameters(self) -> dict[str, float]:
        return dict(zip(DISTRIBUTIONS[self.name], self.args, strict=False))

    def frozen(self):
        """The :mod:`scipy.stats` frozen distribution (one per distribution and process:
        building one takes about a millisecond, and a study asks at every batch)."""
        return _frozen(self.name, self.args)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The inverse CDF at the uniforms ``u`` in (0, 1)."""
        return np.asarray(self.frozen().ppf(u), dtype=float)

    def support(self) -> tuple[float, float]:
        lo, hi = self.frozen().support()
        return float(lo), float(hi)

    def mean(self) -> float:
        return float(self.frozen().mean())

    def std(self) -> float:
        return float(self.frozen().std())


@functools.lru_cache(maxsize=256)
def _frozen(name: str, a: tuple[float, ...]):
    from scipy import stats

    if name == "normal":
        return stats.norm(loc=a[0], scale=a[1])
    if name == "uniform":
        return stats.uniform(loc=a[0], scale=a[1] - a[0])
    if name == "triangular":
        lo, mode, hi = a
        return stats.triang(c=(mode - lo) / (hi - lo), loc=lo, scale=hi - lo)
    if name == "lognormal":
        return stats.lognorm(s=a[1], scale=a[0])
    mean, sd, lo = a[:3]
    hi = a[3] if len(a) > 3 else math.inf
    return stats.truncnorm((lo - mean) / sd, (hi - mean) / sd, loc=mean, scale=sd)


def uniform(lo: float, hi: float) -> Distribution:
    """The uniform distribution a ±N % band stands for in a Monte Carlo study."""
    return Distribution("uniform", (float(lo), float(hi)))


def _fail(key: str, spec: str, problem: str) -> ScenarioError:
    return ScenarioError(SOURCE, key, spec, problem)


def _number(key: str, spec: str, raw: str, what: str) -> float:
    raw = raw.strip()
    try:
        value: Any = tomllib.loads(f"v = {raw}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        value = None
    if isinstance(value, bool) or not isinstance(value, int | float):
        shown = raw if len(raw) <= 30 else raw[:27] + "..."
        raise _fail(key, spec, f"{what} {shown!r} is not a number")
    try:
        value = float(value)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        raise _fail(key, spec, f"{what} {raw[:30]!r} is not a finite number")
    return value


def _usage(name: str) -> str:
    names = list(DISTRIBUTIONS[name])
    if name in _OPTIONAL_LAST:
        names[-1] = f"[{names[-1]}]"
    return f"{name}({', '.join(names)})"


def parse_distribution(key: str, spec: str) -> Distribution:
    """Parse ``NAME(a, b, ...)`` (see the module docstring) and check its parameters."""
    text = spec.strip()
    m = _CALL.match(text)
    if not m:
        raise _fail(key, spec, "expected a distribution NAME(a,b,...), e.g. normal(0.062,0.002)")
    name = m.group(1)
    if name not in DISTRIBUTIONS:
        known = ", ".join(_usage(n) for n in DISTRIBUTIONS)
        raise _fail(key, spec, f"unknown distribution {name!r} (known: {known})")
    names = DISTRIBUTIONS[name]
    raw = [s for s in m.group(2).split(",")]
    if len(raw) == 1 and not raw[0].strip():
        raw = []
    if any(not s.strip() for s in raw):
        raise _fail(key, spec, f"empty parameter: expected {_usage(name)}")
    least = len(names) - (1 if name in _OPTIONAL_LAST else 0)
    if not least <= len(raw) <= len(names):
        count = f"{least} or {len(names)}" if least != len(names) else str(len(names))
        raise _fail(key, spec, f"{name} takes {count} numbers, {_usage(name)}; got {len(raw)}")
    args = tuple(_number(key, spec, r, n) for r, n in zip(raw, names, strict=False))
    _check(key, spec, name, dict(zip(names, args, strict=False)))
    dist = Distribution(name, args)
    if name == "truncnormal":
        median = float(dist.ppf(np.array([0.5]))[0])
        if not math.isfinite(median):
            raise _fail(
                key,
                spec,
                "the interval [lo, hi] lies too far in the normal's tail to sample "
                "(its probability is numerically zero)",
            )
    return dist


def _check(key: str, spec: str, name: str, v: dict[str, float]) -> None:
    def need(ok: bool, problem: str) -> None:
        if not ok:
            raise _fail(key, spec, problem)

    for scale in ("sd", "sigma"):
        if scale in v:
            what = "standard deviation" if scale == "sd" else "standard deviation of ln X"
            need(v[scale] > 0, f"the {what} {scale} = {v[scale]:g} must be positive")
    if "lo" in v and "hi" in v:
        need(v["lo"] < v["hi"], f"lo = {v['lo']:g} must be below hi = {v['hi']:g}")
    if name == "triangular":
        need(
            v["lo"] <= v["mode"] <= v["hi"],
            f"the mode {v['mode']:g} must lie in [lo, hi] = [{v['lo']:g}, {v['hi']:g}]",
        )
    if name == "lognormal":
        need(v["median"] > 0, f"the median {v['median']:g} must be positive")
