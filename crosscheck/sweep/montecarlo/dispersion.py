"""Landing dispersion of a Monte Carlo study of a spatial scenario: the footprint on the ground
that drop-zone planners ask for.  No I/O: :mod:`.study` writes ``dispersion.csv``.

From the landing points (x, z) = (``landing_x``, ``landing_z``) of one backend's drawn cases
whose run is ``ok`` and whose two coordinates are finite (case 0, the nominal point, is no
draw and is left out; a failed run or a NaN landing is counted, never used):

- ``mean_x``, ``mean_z`` (m): the mean point of impact;
- the covariance ellipse about the mean point holding the fraction p of a normal footprint,
  for p = 50 % (``ellipse50_*``) and 99.7 % (``ellipse997_*``): semi-axes √(λᵢ·χ²₂(p)),
  λ₁ ≥ λ₂ the eigenvalues of the sample covariance (n − 1 in the denominator) and
  χ²₂(p) = −2·ln(1 − p) the chi-square quantile with 2 degrees of freedom (1.386 and 11.62);
  ``*_major`` and ``*_minor`` (m), and ``ellipse_azimuth_deg``, the major axis's azimuth ψ
  (h(ψ) = (cos ψ, 0, sin ψ), MODEL.md §11.1) in (−90°, 90°], from +x toward +z; the two
  ellipses share it.  The ellipses assume a normal footprint;
- ``cep50``, ``cep90`` (m): the circular error probable, the radius of the circle about the
  mean point that holds half (90 %) of the landings: numpy's default (linear) sample quantile
  of the distances |(x, z) − mean point|.  Distribution-free.

Every statistic has a 95 % bootstrap interval.  The landing points are resampled (pairs, with
replacement) :data:`DISPERSION_RESAMPLES` times with a generator seeded from the study's seed,
the backend and n (:func:`dispersion_rng`: the same study gives the same intervals), and each
statistic is recomputed on each resample (about its own mean point):

- the CEPs: the **percentile** interval, the 2.5th and 97.5th percentiles of the resampled
  values (a quantile has no smooth jackknife for BCa's acceleration; the percentile interval
  covered 95–96 % in the synthetic check of tests/test_dispersion.py);
- the mean point, the ellipses and the azimuth: the **BCa** interval (Efron 1987), the
  resampled values' quantiles moved by the bias correction z0 and the acceleration a from the
  jackknife (its leave-one-out moments written out, O(n)); the percentile interval of the
  minor semi-axis, whose sample value is biased low (the eigenvalues repel), covered only
  88 % at n = 100, BCa 92 % (95 % at n = 300).  The azimuth's values are unwrapped to within
  90° of the estimate first (an axis at ψ is the axis at ψ + 180°).

An interval is widened, where needed, to hold its estimate.  Fewer than :data:`MIN_LANDINGS`
landings: every statistic NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..status import NOT_APPLICABLE, OK

__all__ = [
    "CEP_FRACTIONS",
    "ELLIPSE_FRACTIONS",
    "DISPERSION_RESAMPLES",
    "BCA_METHOD",
    "PERCENTILE_METHOD",
    "DISPERSION_OUTPUT",
    "MIN_LANDINGS",
    "STATISTICS",
    "chi2_2dof",
    "landing_points",
    "dispersion_estimates",
    "describe_dispersion",
    "cep_interval",
    "cep_convergence",
    "dispersion_rng",
    "dispersion_table",
]

CONF_LEVEL = 0.95
DISPERSION_RESAMPLES = 1000
BCA_METHOD = "bootstrap BCa"  # the mean point, the ellipses and their azimuth
PERCENTILE_METHOD = "bootstrap percentile"  # the CEPs
DISPERSION_OUTPUT = "landing"  # the ``output`` of dispersion.csv's rows (and agreement.csv's)
MIN_LANDINGS = 3  # a covariance needs three points not on one line
#: the CEPs: name -> fraction of the landings inside the circle
CEP_FRACTIONS = {"cep50": 0.5, "cep90": 0.9}
#: the ellipses: name -> fraction of a normal footprint inside
ELLIPSE_FRACTIONS = {"ellipse50": 0.5, "ellipse997": 0.997}
#: statistic -> unit, in the order of dispersion.csv
STATISTICS: dict[str, str] = {
    "mean_x": "m",
    "mean_z": "m",
    "cep50": "m",
    "cep90": "m",
    "ellipse50_major": "m",
    "ellipse50_minor": "m",
    "ellipse997_major": "m",
    "ellipse997_minor": "m",
    "ellipse_azimuth_deg": "deg",
}


def chi2_2dof(p: float) -> float:
    """The p-quantile of the chi-square distribution with 2 degrees of freedom, −2·ln(1 − p)
    (its CDF is 1 − exp(−x/2))."""
    return -2.0 * math.log1p(-p)


def landing_points(results: pd.DataFrame, backend: str) -> tuple[np.ndarray, int, int, int]:
    """(points (n, 2) of (landing_x, landing_z), failed, not applicable, NaN): the finite
    landing points of ``backend``'s ``ok`` drawn cases in case order, and the counts of the
    drawn runs left out."""
    rows = results[(results["backend"] == backend) & (results["case"].astype(int) >= 1)]
    rows = rows.sort_values("case")
    ok = rows["status"] == OK
    na = rows["status"] == NOT_APPLICABLE
    xz = rows[["landing_x", "landing_z"]].to_numpy(dtype=float)
    finite = ok.to_numpy() & np.isfinite(xz).all(axis=1)
    failed = int((~ok & ~na).sum())
    return xz[finite], failed, int(na.sum()), int(ok.sum() - finite.sum())


def _moment_statistics(mx, mz, sxx, szz, sxz) -> dict[str, np.ndarray]:
    """The mean point's, the ellipses' and the azimuth's statistics from the mean point and
    the covariance's entries (arrays of one shape)."""
    centre, half = 0.5 * (sxx + szz), np.hypot(0.5 * (sxx - szz), sxz)
    major, minor = centre + half, np.maximum(centre - half, 0.0)
    out = {"mean_x": mx, "mean_z": mz}
    for name, p in ELLIPSE_FRACTIONS.items():
        scale = chi2_2dof(p)
        out[f"{name}_major"] = np.sqrt(major * scale)
        out[f"{name}_minor"] = np.sqrt(minor * scale)
    azimuth = np.degrees(0.5 * np.arctan2(2.0 * sxz, sxx - szz))  # in (−180°, 180°]/2
    out["ellipse_azimuth_deg"] = np.where(azimuth <= -90.0, azimuth + 180.0, azimuth)
    return out


def dispersion_estimates(x: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
    """Every statistic of :data:`STATISTICS` of the landing points (x, z), each array (n,) or
    a batch (..., n) of samples; the result has the batch's shape."""
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    n = x.shape[-1]
    mx, mz = x.mean(axis=-1), z.mean(axis=-1)
    dx, dz = x - mx[..., None], z - mz[..., None]
    sxx = (dx * dx).sum(axis=-1) / (n - 1)
    szz = (dz * dz).sum(axis=-1) / (n - 1)
    sxz = (dx * dz).sum(axis=-1) / (n - 1)
    out = _moment_statistics(mx, mz, sxx, szz, sxz)
    radii = np.quantile(np.hypot(dx, dz), list(CEP_FRACTIONS.values()), axis=-1)
    out.update(zip(CEP_FRACTIONS, radii, strict=True))
    return {s: out[s] for s in STATISTICS}


def _jackknife(points: np.ndarray) -> dict[str, np.ndarray]:
    """The moment statistics (not the CEPs) of the n leave-one-out samples of ``points``
    (n, 2), from the sample's moments: m₋ᵢ = (n·m − pᵢ)/(n − 1) and
    S₋ᵢ = ((n − 1)·S − n/(n − 1)·dᵢdᵢᵀ)/(n − 2), dᵢ = pᵢ − m."""
    n = len(points)
    m = points.mean(axis=0)
    d = points - m
    s = d.T @ d / (n - 1)
    loo = (n * m - points) / (n - 1)
    k = n / (n - 1)

    def cov(i, j):
        return ((n - 1) * s[i, j] - k * d[:, i] * d[:, j]) / (n - 2)

    return _moment_statistics(loo[:, 0], loo[:, 1], cov(0, 0), cov(1, 1), cov(0, 1))


def _unwrap_axis(values: np.ndarray, estimate: float) -> np.ndarray:
    """Axis azimuths (an axis is the same at ψ and ψ + 180°) moved to within 90° of
    ``estimate``."""
    return estimate + np.mod(values - estimate + 90.0, 180.0) - 90.0


def _bca_bounds(
    estimate: float, boot: np.ndarray, jack: np.ndarray, conf: float
) -> tuple[float, float]:
    """The BCa interval's ends (Efron 1987): the bootstrap values' quantiles at
    Φ(z0 + (z0 + z)/(1 − a(z0 + z))), z = ±Φ⁻¹(1 − α/2), with the bias correction
    z0 = Φ⁻¹(fraction of values below the estimate, ties half) and the acceleration
    a = Σd³ / (6 (Σd²)^1.5), d the jackknife values' deviations from their mean."""
    from scipy.stats import norm

    below = (np.count_nonzero(boot < estimate) + 0.5 * np.count_nonzero(boot == estimate)) / len(
        boot
    )
    below = min(max(below, 0.5 / len(boot)), 1.0 - 0.5 / len(boot))
    z0 = float(norm.ppf(below))
    d = jack.mean() - jack
    spread = float((d * d).sum())
    accel = float((d**3).sum()) / (6.0 * spread**1.5) if spread > 0 else 0.0
    ends = []
    for z in (norm.ppf((1.0 - conf) / 2.0), norm.ppf((1.0 + conf) / 2.0)):
        level = float(norm.cdf(z0 + (z0 + z) / (1.0 - accel * (z0 + z))))
        ends.append(float(np.quantile(boot, min(max(level, 0.0), 1.0))))
    return ends[0], ends[1]


def describe_dispersion(
    points: np.ndarray,
    rng: np.random.Generator,
    conf: float = CONF_LEVEL,
    resamples: int = DISPERSION_RESAMPLES,
    statistics: Sequence[str] | None = None,
) -> list[dict[str, float | str]]:
    """Rows (statistic, unit, estimate, lower, upper, half_width, method) of the landing
    ``points`` (n, 2): the module docstring's statistics (or those named) with their BCa
    bootstrap intervals; NaN for fewer than :data:`MIN_LANDINGS` points."""
    names = list(STATISTICS if statistics is None else statistics)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < MIN_LANDINGS:
        return [_row(s, math.nan, math.nan, math.nan, "–") for s in names]
    estimates = dispersion_estimates(pts[:, 0], pts[:, 1])
    index = rng.integers(0, n, size=(resamples, n))
    boot = dispersion_estimates(pts[index, 0], pts[index, 1])
    jack = _jackknife(pts) if n > MIN_LANDINGS else {}
    a = (1.0 - conf) / 2.0
    rows = []
    for s in names:
        est = float(estimates[s])
        values = boot[s]
        if s in CEP_FRACTIONS or s not in jack:  # a quantile: no smooth jackknife
            lo, hi = (float(v) for v in np.quantile(values, [a, 1.0 - a]))
            method = PERCENTILE_METHOD
        else:
            leave_one_out = jack[s]
            if s == "ellipse_azimuth_deg":
                values, leave_one_out = _unwrap_axis(values, est), _unwrap_axis(leave_one_out, est)
            lo, hi = _bca_bounds(est, values, leave_one_out, conf)
            method = BCA_METHOD
        rows.append(_row(s, est, min(lo, est), max(hi, est), method))
    return rows


def cep_interval(
    points: np.ndarray, name: str, rng: np.random.Generator, conf: float = CONF_LEVEL
) -> tuple[float, float, float] | None:
    """(estimate, lower, upper) of the CEP ``name`` (``cep50``, ``cep90``) of ``points``
    (:func:`describe_dispersion`'s interval); None for fewer than :data:`MIN_LANDINGS`."""
    if len(points) < MIN_LANDINGS:
        return None
    row = describe_dispersion(points, rng, conf, statistics=[name])[0]
    return float(row["estimate"]), float(row["lower"]), float(row["upper"])


def _row(
    statistic: str, estimate: float, lower: float, upper: float, method: str
) -> dict[str, float | str]:
    return {
        "statistic": statistic,
        "unit": STATISTICS[statistic],
        "estimate": estimate,
        "lower": lower,
        "upper": upper,
        "half_width": (upper - lower) / 2.0,
        "method": method,
    }


def dispersion_rng(seed: int, backend: str, n: int) -> np.random.Generator:
    """The bootstrap's generator for ``backend``'s first ``n`` drawn cases of a study of
    ``seed`` (its own stream, as the statistics' of :mod:`.statistics`): dispersion.csv, the
    convergence rows and ``--until cep50`` at the same n resample alike."""
    from .draws import name_key

    key = (*name_key(f"{backend}:{DISPERSION_OUTPUT}"), n)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def cep_convergence(
    results: pd.DataFrame, backends: Sequence[str], counts: Sequence[int], seed: int = 1
) -> pd.DataFrame:
    """CEP50 and CEP90 with their intervals over the first n drawn cases, for each n of
    ``counts`` and each backend that gives landing points: rows (backend, output, cases,
    statistic, estimate, lower, upper, half_width, method) in convergence.csv's shape."""
    rows = []
    for b in backends:
        mine = results[(results["backend"] == b) & (results["case"].astype(int) >= 1)]
        mine = mine.sort_values("case")
        xz = mine[["landing_x", "landing_z"]].to_numpy(dtype=float)
        usable = (mine["status"] == OK).to_numpy() & np.isfinite(xz).all(axis=1)
        if usable.sum() < MIN_LANDINGS:
            continue
        for n in counts:
            points = xz[:n][usable[:n]]
            found = describe_dispersion(
                points, dispersion_rng(seed, b, n), statistics=CEP_FRACTIONS
            )
            for r in found:
                r = {k: v for k, v in r.items() if k != "unit"}
                rows.append({"backend": b, "output": DISPERSION_OUTPUT, "cases": n, **r})
    return pd.DataFrame(rows)


def dispersion_table(results: pd.DataFrame, backends: Sequence[str], seed: int = 1) -> pd.DataFrame:
    """dispersion.csv: one row per (backend, statistic) with its estimate, interval, the
    confidence level, the resamples and the counts of landings used and left out (failed runs,
    runs not applicable, NaN landings).  Empty without ``landing_x`` and ``landing_z``."""
    if not {"landing_x", "landing_z"} <= set(results.columns):
        return pd.DataFrame()
    rows = []
    for b in backends:
        points, failed, not_applicable, nan = landing_points(results, b)
        drawn = int(((results["backend"] == b) & (results["case"].astype(int) >= 1)).sum())
        rng = dispersion_rng(seed, b, drawn)  # the stream --until's check at n = drawn used
        for r in describe_dispersion(points, rng):
            rows.append(
                {
                    "backend": b,
                    "output": DISPERSION_OUTPUT,
                    **r,
                    "conf_level": CONF_LEVEL,
                    "resamples": DISPERSION_RESAMPLES,
                    "n": len(points),
                    "failed": failed,
                    "not_applicable": not_applicable,
                    "nan": nan,
                }
            )
    return pd.DataFrame(rows)
