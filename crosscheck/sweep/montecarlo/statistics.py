"""Statistics of a Monte Carlo study, each with its confidence interval (95 %).

Per backend and output, over the drawn cases whose run is ``ok`` and whose value is finite
(case 0, the nominal point, is not a draw and is left out):

- the mean, with Student's t interval x̄ ± t·s/√n (the central limit theorem);
- the standard deviation s (n − 1 in the denominator), with the chi-square interval
  [s·√((n − 1)/χ²₀.₉₇₅), s·√((n − 1)/χ²₀.₀₂₅)] on n − 1 degrees of freedom: exact at every n
  for normal values (the asymptotic interval of s², s² ± z·√(var s²), covers only about 85 %
  at n = 10 and 90 % at n = 20); for values far from normal (a heavy tail) it is too narrow,
  and ``--interval bootstrap`` resamples instead;
- the percentiles :data:`PERCENTILES` (the 50th, 90th, 99th and 99.865th: the "3σ" load),
  estimated as numpy's default sample quantile (linear between order statistics).

An interval always holds its estimate.  Where the distribution-free interval of a percentile
cannot (a sample so small that its lower bound is the largest value while the estimate is
interpolated below it: the 99.865th percentile at n ≤ 18, the 99th at n = 2), the percentile
is not estimable at that n: estimate and bounds NaN, and :func:`estimable_from` gives the n
it needs.  A bootstrap interval that falls on one side of its estimate is widened to it.

The percentiles' intervals are, by default (``order``), distribution-free: [X₍ₗ₎, X₍ᵤ₎], the
l-th and u-th smallest values, with l and u from the binomial distribution of the number of
values below the true percentile ξ_q, B ~ Bin(n, q): P(X₍ₗ₎ ≤ ξ_q ≤ X₍ᵤ₎) = P(l ≤ B ≤ u − 1)
≥ 95 % for any continuous distribution, with at most 2.5 % missed at each end.  When the
sample is too small for such a bound (fewer than 2731 values for the 99.865th percentile's
upper end), that end is infinite: the study has not shown how large the percentile can be.

``bootstrap`` instead resamples the values :data:`BOOTSTRAP_RESAMPLES` times (with a seed
derived from the study's) and takes the 2.5th and 97.5th percentiles of each statistic over
the resamples.  A resample never exceeds the sample's largest value, so an extreme percentile
is only given where at least :data:`BOOTSTRAP_MIN_TAIL` values are expected beyond it
(n·(1 − q) ≥ 5, n ≥ 3704 for the 99.865th), NaN below.

The sampling distributions assume independent draws.  Latin hypercube draws are not
independent; for the smooth outputs here they vary less than random ones, so the intervals
are conservative for them.

:class:`Until` is ``--until OUTPUT:PERCENTILE:HALFWIDTH``: the study stops at the first
number of cases n, a multiple of :data:`CHECK_EVERY` (fixed, so that the answer does not
depend on how many cases run between checks), at which the interval of that percentile has
a half-width (upper − lower)/2 at most HALFWIDTH, in the output's unit or, with ``%``,
relative to the estimate, for every backend that gives the output.

The landing dispersion's CEPs (:mod:`.dispersion`) are outputs of ``--until`` too, without a
percentile (each is itself a quantile of the landing distances): ``--until cep50::5%`` stops
once the 95 % interval of CEP50 (its percentile bootstrap, :mod:`.dispersion`) has a
half-width at most 5 % of CEP50 (or at most that many metres without ``%``), for every
backend that gives landing points; a study of a spatial scenario only, checked every
:data:`DISPERSION_CHECK_EVERY` cases.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...scenario import Scenario, ScenarioError
from ..outputs import METRICS, available
from ..status import NOT_APPLICABLE, OK

__all__ = [
    "CONF_LEVEL",
    "PERCENTILES",
    "INTERVALS",
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_MIN_TAIL",
    "CHECK_EVERY",
    "DISPERSION_CHECK_EVERY",
    "DEFAULT_BATCH",
    "DEFAULT_UNTIL_SAMPLES",
    "Until",
    "parse_until",
    "order_ranks",
    "estimable",
    "estimable_from",
    "describe",
    "sample_values",
    "statistics_table",
    "agreement_table",
    "correlation_table",
    "convergence_table",
    "stopping_point",
    "until_given",
    "progress_note",
]

CONF_LEVEL = 0.95
PERCENTILES = (50.0, 90.0, 99.0, 99.865)
INTERVALS = ("order", "bootstrap")
BOOTSTRAP_RESAMPLES = 1000
BOOTSTRAP_MIN_TAIL = 5.0  # values expected beyond a percentile for its bootstrap interval
#: --until checks every this many cases (per interval method: a bootstrap costs more)
CHECK_EVERY = {"order": 10, "bootstrap": 100}
DISPERSION_CHECK_EVERY = 10  # --until cep50/cep90 checks every this many cases
DEFAULT_BATCH = 200  # cases run between two looks for the stopping point
DEFAULT_UNTIL_SAMPLES = 100_000  # the most cases a study stopped by accuracy draws


def stat_name(percentile: float) -> str:
    """``p99.865`` for the 99.865th percentile."""
    return f"p{percentile:g}"


# ----------------------------------------------------------------------------- intervals
@functools.lru_cache(maxsize=1024)
def order_ranks(n: int, q: float, conf: float = CONF_LEVEL) -> tuple[int, int, float]:
    """(l, u, coverage): the 1-based ranks of the distribution-free interval [X₍ₗ₎, X₍ᵤ₎] of
    the q-quantile (0 < q < 1) of n values, and its exact coverage for a continuous
    distribution.  l = 0 stands for −∞ and u = n + 1 for +∞ (no bound at that end).

    Kept per (n, q, conf): a study asks for the same ranks at every batch, and scipy's
    binomial calls cost about a millisecond (a frozen distribution more: it builds its
    docstrings)."""
    from scipy.stats import binom

    a = (1.0 - conf) / 2.0

    def cdf(k):
        return binom.cdf(k, n, q)

    k = int(binom.ppf(a, n, q))  # the smallest k with F(k) ≥ a
    low = k if cdf(k) <= a else k - 1  # the largest j with F(j) ≤ a: l − 1
    up = int(binom.ppf(1.0 - a, n, q))  # the smallest k with F(k) ≥ 1 − a: u − 1
    coverage = float((cdf(up) if up < n else 1.0) - (cdf(low) if low >= 0 else 0.0))
    return low + 1, up + 1, coverage


def _position(n: int, q: float) -> float:
    """The 0-based position (n − 1)·q of numpy's default (linear) sample quantile."""
    return (n - 1) * q


def estimable(n: int, q: float, conf: float = CONF_LEVEL) -> bool:
    """Whether the distribution-free interval of the q-quantile of n values holds the sample
    quantile (numpy's linear one) for every sample: its lower rank l at most ⌊h⌋ + 1 and its
    upper rank u at least ⌈h⌉ + 1, h = (n − 1)·q."""
    if n < 2:
        return False
    lo_rank, hi_rank, _ = order_ranks(n, q, conf)
    h = _position(n, q)
    return lo_rank <= math.floor(h) + 1 and hi_rank >= math.ceil(h) + 1


@functools.lru_cache(maxsize=256)
def estimable_from(q: float, conf: float = CONF_LEVEL) -> int:
    """The smallest n from which the q-quantile is :func:`estimable` at every larger n.

    l ≤ ⌊h⌋ + 1 holds iff F(⌊h⌋ + 1) > α/2 and u ≥ ⌈h⌉ + 1 iff F(⌈h⌉ − 1) < 1 − α/2, F the
    Bin(n, q) CDF; both hold once z²·n·q(1 − q) is well above 1 (the ranks' spread exceeds
    one place), so n is searched up to 20/(q(1 − q)), vectorised."""
    from scipy.stats import binom

    a = (1.0 - conf) / 2.0
    n = np.arange(2, int(20.0 / (q * (1.0 - q))) + 20)
    h = (n - 1) * q
    low_ok = binom.cdf(np.floor(h) + 1, n, q) > a
    up_ok = binom.cdf(np.ceil(h) - 1, n, q) < 1.0 - a
    bad = n[~(low_ok & up_ok)]
    return int(bad.max()) + 1 if bad.size else 2


def _quantile_interval(x: np.ndarray, q: float, conf: float) -> tuple[float, float, float]:
    """(estimate, lower, upper) of the q-quantile of the sorted values ``x``; NaN where it is
    not :func:`estimable` at this n (the interval would exclude its own estimate)."""
    n = len(x)
    if not estimable(n, q, conf):
        return math.nan, math.nan, math.nan
    est = float(np.quantile(x, q))
    lo_rank, hi_rank, _ = order_ranks(n, q, conf)
    lower = float(x[lo_rank - 1]) if lo_rank >= 1 else -math.inf
    upper = float(x[hi_rank - 1]) if hi_rank <= n else math.inf
    return est, lower, upper


def _holding(estimate: float, lower: float, upper: float) -> tuple[float, float]:
    """(lower, upper) widened, where needed, to hold ``estimate`` (NaN bounds stay NaN)."""
    if math.isnan(lower) or math.isnan(upper) or math.isnan(estimate):
        return lower, upper
    return min(lower, estimate), max(upper, estimate)


def _bootstrap(
    x: np.ndarray, percentiles: Sequence[float], conf: float, rng: np.random.Generator
) -> dict[str, tuple[float, float]]:
    n = len(x)
    a = (1.0 - conf) / 2.0
    resampled = x[rng.integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))]
    out = {
        "mean": tuple(np.quantile(resampled.mean(axis=1), [a, 1 - a])),
        "sd": tuple(np.quantile(resampled.std(axis=1, ddof=1), [a, 1 - a])),
    }
    qs = [p / 100.0 for p in percentiles]
    values = np.quantile(resampled, qs, axis=1)  # (len(qs), resamples)
    for p, q, v in zip(percentiles, qs, values, strict=True):
        if min(q, 1 - q) * n >= BOOTSTRAP_MIN_TAIL:
            out[stat_name(p)] = tuple(np.quantile(v, [a, 1 - a]))
        else:
            out[stat_name(p)] = (math.nan, math.nan)
    return {k: (float(lo), float(hi)) for k, (lo, hi) in out.items()}


def describe(
    values: np.ndarray,
    percentiles: Sequence[float] = PERCENTILES,
    interval: str = "order",
    conf: float = CONF_LEVEL,
    rng: np.random.Generator | None = None,
) -> list[dict[str, float | str]]:
    """Rows (statistic, percentile, estimate, lower, upper, method) of the finite ``values``
    (see the module docstring); NaN everywhere for fewer than two values."""
    from scipy import stats

    x = np.sort(np.asarray(values, dtype=float))
    x = x[np.isfinite(x)]
    n = len(x)
    names = ["mean", "sd", *(stat_name(p) for p in percentiles)]
    pct = [math.nan, math.nan, *percentiles]
    if n < 2:
        return [
            _row(s, p, math.nan, math.nan, math.nan, "–") for s, p in zip(names, pct, strict=True)
        ]
    mean, sd = float(x.mean()), float(x.std(ddof=1))
    if interval == "bootstrap":
        boot = _bootstrap(x, percentiles, conf, rng or np.random.default_rng(0))
        rows = [
            _row("mean", math.nan, mean, *_holding(mean, *boot["mean"]), "bootstrap"),
            _row("sd", math.nan, sd, *_holding(sd, *boot["sd"]), "bootstrap"),
        ]
        for p in percentiles:
            est = float(np.quantile(x, p / 100.0))
            bounds = _holding(est, *boot[stat_name(p)])
            rows.append(_row(stat_name(p), p, est, *bounds, "bootstrap"))
        return rows
    half = float(stats.t.ppf(0.5 + conf / 2, n - 1)) * sd / math.sqrt(n)
    a = (1.0 - conf) / 2.0
    chi_hi, chi_lo = (float(stats.chi2.ppf(p, n - 1)) for p in (1.0 - a, a))
    rows = [
        _row("mean", math.nan, mean, mean - half, mean + half, "t"),
        _row(
            "sd",
            math.nan,
            sd,
            sd * math.sqrt((n - 1) / chi_hi),
            sd * math.sqrt((n - 1) / chi_lo),
            "chi-square",
        ),
    ]
    for p in percentiles:
        rows.append(_row(stat_name(p), p, *_quantile_interval(x, p / 100.0, conf), "order"))
    return rows


def _row(statistic, percentile, estimate, lower, upper, method) -> dict[str, float | str]:
    return {
        "statistic": statistic,
        "percentile": percentile,
        "estimate": estimate,
        "lower": lower,
        "upper": upper,
        "half_width": (upper - lower) / 2.0,
        "method": method,
    }


def _rng(seed: int, backend: str, output: str, n: int) -> np.random.Generator:
    from .draws import name_key

    sequence = np.random.SeedSequence(seed, spawn_key=(*name_key(f"{backend}:{output}"), n))
    return np.random.Generator(np.random.PCG64(sequence))


# ----------------------------------------------------------------------------- tables
def sample_values(results: pd.DataFrame, backend: str, output: str) -> pd.Series:
    """The output of every drawn case of ``backend`` in case order (NaN for a failed run)."""
    rows = results[(results["backend"] == backend) & (results["case"].astype(int) >= 1)]
    rows = rows.sort_values("case")
    values = rows[output].where(rows["status"] == OK).astype(float)
    return pd.Series(values.to_numpy(), index=rows["case"].astype(int).to_numpy(), name=output)


def statistics_table(
    results: pd.DataFrame,
    backends: Sequence[str],
    outputs: Sequence[str],
    percentiles: Sequence[float] = PERCENTILES,
    interval: str = "order",
    seed: int = 1,
) -> pd.DataFrame:
    """One row per (backend, output, statistic): estimate, interval and the counts of
    values used, failed runs, runs not applicable and NaN values."""
    rows = []
    for b in backends:
        mine = results[(results["backend"] == b) & (results["case"].astype(int) >= 1)]
        failed = int((~mine["status"].isin([OK, NOT_APPLICABLE])).sum())
        not_applicable = int((mine["status"] == NOT_APPLICABLE).sum())
        for output in outputs:
            values = sample_values(results, b, output).to_numpy()
            ok = np.isfinite(values)
            nan = int(len(mine) - failed - not_applicable - ok.sum())
            rng = _rng(seed, b, output, len(values))
            for r in describe(values[ok], percentiles, interval, rng=rng):
                rows.append(
                    {
                        "backend": b,
                        "output": output,
                        "unit": METRICS[output].unit,
                        **r,
                        "conf_level": CONF_LEVEL,
                        "n": int(ok.sum()),
                        "failed": failed,
                        "not_applicable": not_applicable,
                        "nan": nan,
                    }
                )
    return pd.DataFrame(rows)


def agreement_table(statistics: pd.DataFrame) -> pd.DataFrame:
    """Per output and statistic, across the backends that give it: the estimates' spread
    (max − min) and whether every backend's estimate lies inside every other's interval
    (``agree``), i.e. the backends are indistinguishable at this number of cases."""
    rows = []
    given = statistics[(statistics["n"] >= 2) & statistics["estimate"].notna()]
    for (output, statistic), group in given.groupby(["output", "statistic"], sort=False):
        if group["backend"].nunique() < 2:
            continue
        est, lo, hi = (group[c].to_numpy(dtype=float) for c in ("estimate", "lower", "upper"))
        bounded = ~(np.isnan(lo) | np.isnan(hi))  # an infinite end bounds nothing, but is one
        if not bounded.any():
            verdict = "no interval"
        else:
            inside = est.max() <= hi[bounded].min() and est.min() >= lo[bounded].max()
            verdict = "agree" if inside else "differ"
        rows.append(
            {
                "output": output,
                "statistic": statistic,
                "unit": group["unit"].iloc[0],
                "backends": ",".join(group["backend"]),
                "lowest": float(est.min()),
                "highest": float(est.max()),
                "spread": float(est.max() - est.min()),
                "smallest_half_width": float(np.nanmin(group["half_width"]))
                if np.isfinite(group["half_width"]).any()
                else math.nan,
                "verdict": verdict,
            }
        )
    return pd.DataFrame(rows)


def correlation_table(
    results: pd.DataFrame, keys: Sequence[str], backends: Sequence[str], outputs: Sequence[str]
) -> pd.DataFrame:
    """Spearman's rank correlation of each output with each drawn input, per backend, with
    the 95 % interval of Fisher's z (standard error 1.03/√(n − 3), Fieller et al. 1957)."""
    from scipy import stats

    rows = []
    z = float(stats.norm.ppf(0.5 + CONF_LEVEL / 2))
    for b in backends:
        mine = results[(results["backend"] == b) & (results["case"].astype(int) >= 1)]
        mine = mine[mine["status"] == OK]
        for output in outputs:
            y = mine[output].to_numpy(dtype=float)
            for key in keys:
                x = mine[key].to_numpy(dtype=float)
                ok = np.isfinite(x) & np.isfinite(y)
                n = int(ok.sum())
                rho = lo = hi = math.nan
                if n >= 4 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                    rho = float(stats.spearmanr(x[ok], y[ok]).statistic)
                    zr, half = math.atanh(min(max(rho, -0.999999), 0.999999)), z * 1.03
                    lo = math.tanh(zr - half / math.sqrt(n - 3))
                    hi = math.tanh(zr + half / math.sqrt(n - 3))
                rows.append(
                    {
                        "backend": b,
                        "output": output,
                        "parameter": key,
                        "n": n,
                        "spearman": rho,
                        "lower": lo,
                        "upper": hi,
                    }
                )
    return pd.DataFrame(rows)


def convergence_points(n: int, first: int = 10, count: int = 24) -> list[int]:
    """Numbers of cases for a convergence plot: geometric from ``first`` to n, n included."""
    if n <= first:
        return list(range(2, n + 1)) if n >= 2 else []
    grid = np.unique(np.geomspace(first, n, count).round().astype(int))
    return [int(v) for v in grid]


def convergence_table(
    results: pd.DataFrame,
    backends: Sequence[str],
    outputs: Sequence[str],
    percentiles: Sequence[float] = PERCENTILES,
    interval: str = "order",
    seed: int = 1,
) -> pd.DataFrame:
    """The statistics of the first n cases (in case order) at :func:`convergence_points`."""
    rows = []
    for b in backends:
        for output in outputs:
            values = sample_values(results, b, output).to_numpy()
            if not np.isfinite(values).any():
                continue
            for n in convergence_points(len(values)):
                head = values[:n]
                head = head[np.isfinite(head)]
                rng = _rng(seed, b, output, n)
                for r in describe(head, percentiles, interval, rng=rng):
                    rows.append({"backend": b, "output": output, "cases": n, **r})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- stopping
_UNTIL = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):([^:]*):([^:]+?)(%?)$")


@dataclass(frozen=True)
class Until:
    """``--until OUTPUT:PERCENTILE:HALFWIDTH`` or ``--until cep50::HALFWIDTH`` (see the
    module docstring)."""

    output: str  # a metric, or a CEP of the landing dispersion (``percentile`` NaN)
    percentile: float
    half_width: float  # in the output's unit, or a fraction of the estimate when relative
    relative: bool
    text: str

    @property
    def dispersion(self) -> bool:
        """Whether the criterion is on a CEP of the landing dispersion."""
        from .dispersion import CEP_FRACTIONS

        return self.output in CEP_FRACTIONS

    @property
    def outputs(self) -> tuple[str, ...]:
        """The study outputs the criterion is computed from."""
        return ("landing_x", "landing_z") if self.dispersion else (self.output,)

    @property
    def unit(self) -> str:
        return "m" if self.dispersion else METRICS[self.output].unit

    @property
    def statistic(self) -> str:
        """``p99.865``, or ``cep50``."""
        return self.output if self.dispersion else stat_name(self.percentile)

    def check_every(self, interval: str) -> int:
        """Cases between two looks (:data:`CHECK_EVERY`, :data:`DISPERSION_CHECK_EVERY`)."""
        return DISPERSION_CHECK_EVERY if self.dispersion else CHECK_EVERY[interval]

    def met(self, estimate: float, lower: float, upper: float) -> bool:
        half = (upper - lower) / 2.0
        if not (math.isfinite(half) and math.isfinite(estimate)):
            return False
        limit = self.half_width * abs(estimate) if self.relative else self.half_width
        return bool(half <= limit)

    def achieved(self, estimate: float, lower: float, upper: float) -> float:
        """The half-width, in the criterion's terms (a fraction when relative)."""
        half = (upper - lower) / 2.0
        return half / abs(estimate) if self.relative and estimate else half


def parse_until(text: str, scenario: Scenario) -> Until:
    """Parse ``--until``; an unknown output, or one the scenario cannot give, is an error."""
    from .dispersion import CEP_FRACTIONS

    def fail(problem: str) -> ScenarioError:
        return ScenarioError("--until", "until", text, problem)

    m = _UNTIL.match(text.strip())
    if not m:
        raise fail(
            "expected OUTPUT:PERCENTILE:HALFWIDTH, e.g. opening_load:99.865:2%, or "
            "cep50::HALFWIDTH, e.g. cep50::5%"
        )
    output, pct, width, percent = m.groups()
    if output in CEP_FRACTIONS:
        return _parse_cep_until(text, output, pct, width, percent, scenario, fail)
    if output not in METRICS:
        raise fail(
            f"unknown output {output!r} (known: {', '.join(METRICS)}; "
            f"{', '.join(CEP_FRACTIONS)} as {next(iter(CEP_FRACTIONS))}::HALFWIDTH)"
        )
    if not available(output, scenario):
        raise fail(
            f"{scenario.source} gives no {output}: it needs {METRICS[output].needs} "
            "(every run would be NaN)"
        )
    try:
        percentile, half = float(pct), float(width)
    except ValueError:
        raise fail("PERCENTILE and HALFWIDTH must be numbers") from None
    if not 0.0 < percentile < 100.0:
        raise fail(f"the percentile {pct} must lie strictly between 0 and 100")
    if not (math.isfinite(half) and half > 0.0):
        raise fail(f"the half-width {width}{percent} must be a positive number")
    relative = percent == "%"
    return Until(output, percentile, half / 100.0 if relative else half, relative, text)


def _parse_cep_until(text, output, pct, width, percent, scenario, fail) -> Until:
    """``cep50::HALFWIDTH`` (no percentile: a CEP is itself one), for a spatial scenario."""
    if pct.strip():
        raise fail(
            f"{output} is itself a quantile of the landing distances: give no percentile, "
            f"{output}::HALFWIDTH (e.g. {output}::5%)"
        )
    if not scenario.simulation.spatial:
        raise fail(
            f"{scenario.source} is planar: {output} needs the landing points of "
            'simulation.model = "spatial"'
        )
    try:
        half = float(width)
    except ValueError:
        raise fail("HALFWIDTH must be a number") from None
    if not (math.isfinite(half) and half > 0.0):
        raise fail(f"the half-width {width}{percent} must be a positive number")
    relative = percent == "%"
    return Until(output, math.nan, half / 100.0 if relative else half, relative, text)


def _interval_at(
    values: np.ndarray, n: int, until: Until, interval: str, seed: int, backend: str
) -> tuple[float, float, float] | None:
    """(estimate, lower, upper) of the stopping percentile (or CEP) over the first ``n`` cases
    of one backend's ``values`` ((n,), or the landing points (n, 2) for a CEP); None for too
    few finite values."""
    head = values[:n]
    if until.dispersion:
        from .dispersion import cep_interval, dispersion_rng

        points = head[np.isfinite(head).all(axis=1)]
        return cep_interval(points, until.output, dispersion_rng(seed, backend, n))
    head = head[np.isfinite(head)]
    if len(head) < 2:
        return None
    if interval == "order":
        return _quantile_interval(np.sort(head), until.percentile / 100.0, CONF_LEVEL)
    row = describe(head, [until.percentile], interval, rng=_rng(seed, backend, until.output, n))
    return row[-1]["estimate"], row[-1]["lower"], row[-1]["upper"]


def stopping_point(
    results: pd.DataFrame,
    backends: Sequence[str],
    until: Until,
    interval: str,
    seed: int,
    after: int,
    upto: int,
) -> tuple[int, dict[str, dict[str, float]]] | None:
    """The first n in (after, upto], a multiple of :data:`CHECK_EVERY`, at which the
    criterion holds for every backend that gives the output over the first n cases; with the
    backends' (estimate, lower, upper, achieved) there.  None when it holds nowhere."""
    step = until.check_every(interval)
    series = _series(results, backends, until)
    if not series:
        return None
    for n in range(step * (after // step + 1), upto + 1, step):
        found: dict[str, dict[str, float]] = {}
        for b, values in series.items():
            got = _interval_at(values, n, until, interval, seed, b)
            if got is None or not until.met(*got):
                break
            est, lo, hi = got
            found[b] = {
                "estimate": est,
                "lower": lo,
                "upper": hi,
                "achieved": until.achieved(est, lo, hi),
            }
        else:
            return n, found
    return None


def _series(results: pd.DataFrame, backends: Sequence[str], until: Until) -> dict:
    """Per backend that gives the criterion's outputs, their values in case order (the
    landing points (n, 2) for a CEP, a row NaN where either coordinate is)."""
    series = {}
    for b in backends:
        columns = [sample_values(results, b, o).to_numpy() for o in until.outputs]
        values = columns[0] if len(columns) == 1 else np.column_stack(columns)
        finite = np.isfinite(values) if values.ndim == 1 else np.isfinite(values).all(axis=1)
        if finite.any():
            series[b] = values
    return series


def until_given(results: pd.DataFrame, backends: Sequence[str], until: Until) -> bool:
    """Whether any backend gives the criterion's outputs in ``results``."""
    return bool(_series(results, backends, until))


def progress_note(
    results: pd.DataFrame,
    backends: Sequence[str],
    until: Until,
    interval: str,
    seed: int,
    n: int,
    ceiling: int,
) -> str:
    """The stopping percentile's current half-width over the first ``n`` cases against its
    target (the widest backend's), for a study's progress: ``p99.865 of opening_load:
    half-width 4.1 % (target 2 %) at 400 cases of at most 100000``."""
    widths = []
    for b, values in _series(results, backends, until).items():
        got = _interval_at(values, n, until, interval, seed, b)
        if got is not None:
            widths.append(until.achieved(*got))
    known = [w for w in widths if math.isfinite(w)]
    unit = "%" if until.relative else f" {until.unit}"
    scale = 100.0 if until.relative else 1.0
    if known and len(known) == len(widths):
        now = f"half-width {max(known) * scale:.3g}{unit}"
    else:
        now = "half-width not bounded yet"
    return (
        f"{until.statistic}"
        + ("" if until.dispersion else f" of {until.output}")
        + f": {now} (target "
        f"{until.half_width * scale:g}{unit}) at {max(n, 0)} cases of at most {ceiling}"
    )
