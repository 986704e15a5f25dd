"""Monte Carlo draws: one random stream per parameter, keyed by the parameter's name.

Case 0 is the nominal point, as in every design; draw i (0-based) is case i + 1.  Draw i of
parameter ``key`` is x = F⁻¹(u), F the parameter's distribution (:mod:`.distributions`) and
u a uniform in (0, 1) made by one of two samplings:

``random``
    Independent uniforms.  They come in fixed blocks of :data:`RANDOM_BLOCK` draws, block
    b from the generator ``PCG64(SeedSequence(seed, spawn_key=(*name_key(key), b)))``, so
    draw i depends on the seed, the parameter's name and i only: not on the other
    parameters, the order of the ``--vary`` options, the number of cases or how they are
    batched.
``lhs``
    Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`) in blocks of ``block`` draws
    (default: every case in one block; with ``--until``, :data:`LHS_UNTIL_BLOCK`).  Each
    parameter's block is a one-dimensional LHS of its own stream, the same keyed seed
    sequence: in each block every parameter has exactly one draw in each of ``block``
    equal-probability strata, and the pairing of strata across parameters is random and
    independent, which is the multi-dimensional LHS (scipy's too draws one independent
    permutation per dimension).  So adding a parameter leaves the others' draws unchanged
    for LHS too.  The block size is part of the design: a different block gives other
    draws.  A study's first n cases (n not a whole number of blocks) are a prefix of the
    last block, whose points come in random stratum order, so each is still a draw from F.

The uniforms avoid 0 and 1 (F⁻¹ would be infinite there).  The draws are made once, stored
in the study's ``design.parquet`` and read back on ``--resume``: a new numpy or scipy may
give other streams, but never to a study already under way.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ...scenario import Scenario, ScenarioError
from ..design import DEFAULT_SAMPLES, Design, cases_frame, check_domain, check_seed, check_size
from ..spec import SOURCE, Parameter
from .distributions import parse_distribution, uniform

__all__ = [
    "SAMPLINGS",
    "RANDOM_BLOCK",
    "LHS_UNTIL_BLOCK",
    "MonteCarloDesign",
    "build_montecarlo",
    "name_key",
    "uniforms",
    "check_draws",
]

SAMPLINGS = ("random", "lhs")
RANDOM_BLOCK = 1024  # draws per seed sequence of plain random sampling (fixed: part of the draws)
LHS_UNTIL_BLOCK = 100  # Latin hypercube block of a study that stops by accuracy (--until)
_TINY = 2.0**-54  # uniforms are kept in [_TINY, 1 − _TINY]


@dataclass(frozen=True)
class MonteCarloDesign(Design):
    """A Monte Carlo design: ``cases`` holds the nominal case and ``samples`` draws.

    Its identity (what ``--resume`` checks) is the distributions, the seed, the sampling and
    its block, not the number of draws: a study stopped by accuracy, or resumed with a larger
    ``--samples``, extends the same sequence of draws.
    """

    sampling: str = "random"
    block: int | None = None  # LHS block (None for random sampling)

    def identity(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "seed": self.seed,
            "sampling": self.sampling,
            "block": self.block,
            "parameters": [
                {"key": p.key, "nominal": p.nominal, "distribution": p.distribution.text}
                for p in self.parameters
            ],
        }

    def prefix(self, n: int) -> MonteCarloDesign:
        """The design of the nominal case and the first ``n`` draws."""
        return dataclasses.replace(self, cases=self.cases.iloc[: n + 1], samples=n)

    def draws(self) -> pd.DataFrame:
        """The drawn cases (case ≥ 1), one column per parameter."""
        return self.cases.loc[self.cases["role"] == "sample", self.keys]

    def with_stored(self, stored: pd.DataFrame) -> MonteCarloDesign:
        """This design with the draws of an earlier session (``design.parquet``) in place
        of its own where both have the case, and the stored cases it lacks appended: a
        resumed study uses, and keeps, the stored draws."""
        stored = stored.set_index("case") if "case" in stored.columns else stored
        if not set(self.keys) <= set(stored.columns):
            return self
        common = self.cases.index.intersection(stored.index)
        cases = self.cases.copy()
        for k in self.keys:
            cases.loc[common, k] = stored.loc[common, k].to_numpy(dtype=float)
        extra = stored.index.difference(self.cases.index)
        if len(extra):
            cases = pd.concat([cases, stored.loc[extra, list(cases.columns)]])
            cases.index.name = "case"
        return dataclasses.replace(self, cases=cases, samples=len(cases) - 1)


def name_key(key: str) -> tuple[int, ...]:
    """Four 32-bit words of SHA-256(key): the parameter's branch of the seed sequence."""
    digest = hashlib.sha256(key.encode()).digest()
    return tuple(int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4))


def _generator(seed: int, key: str, block: int) -> np.random.Generator:
    sequence = np.random.SeedSequence(seed, spawn_key=(*name_key(key), block))
    return np.random.Generator(np.random.PCG64(sequence))


def _latin_hypercube(rng: np.random.Generator):
    from scipy.stats import qmc

    try:
        return qmc.LatinHypercube(d=1, rng=rng)
    except TypeError:  # scipy < 1.15 calls it seed
        return qmc.LatinHypercube(d=1, seed=rng)


def _block(seed: int, key: str, sampling: str, size: int, b: int) -> np.ndarray:
    rng = _generator(seed, key, b)
    if sampling == "random":
        # 53 random bits at the centre of their cell: in (0, 1), never 0 or 1
        return (rng.integers(0, 2**53, size=size, dtype=np.int64) + 0.5) / 2.0**53
    return _latin_hypercube(rng).random(size)[:, 0]


def uniforms(
    seed: int, key: str, n: int, sampling: str = "random", block: int | None = None
) -> np.ndarray:
    """The first ``n`` uniforms of parameter ``key`` (see the module docstring)."""
    size = RANDOM_BLOCK if sampling == "random" else int(block or n)
    blocks = -(-n // size) if n else 0
    u = np.concatenate([_block(seed, key, sampling, size, b) for b in range(blocks)] or [[]])
    return np.clip(u[:n], _TINY, 1.0 - _TINY)


def _check_options(samples: int, sampling: str, block: int | None) -> None:
    if sampling not in SAMPLINGS:
        raise ScenarioError(
            "--sampling", "sampling", sampling, f"must be one of {', '.join(SAMPLINGS)}"
        )
    if block is not None:
        if sampling != "lhs":
            raise ScenarioError("--lhs-block", "block", block, "only for --sampling lhs")
        if isinstance(block, bool) or not isinstance(block, int) or block < 2:
            raise ScenarioError("--lhs-block", "block", block, "must be an integer ≥ 2")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise ScenarioError("--samples", "samples", samples, "must be an integer ≥ 2")


def drawn(p: Parameter) -> Parameter:
    """``p`` with the distribution a study draws it from: its spec's, or the uniform one over
    a band's bounds; a list or a range is refused (one line)."""
    if p.spec.kind == "distribution":
        return dataclasses.replace(p, distribution=parse_distribution(p.key, p.spec.text))
    if p.spec.kind == "band" and p.bounds is not None:
        return dataclasses.replace(p, distribution=uniform(*p.bounds))
    raise ScenarioError(
        SOURCE,
        p.key,
        p.spec.text,
        "montecarlo needs a distribution, e.g. normal(0.062,0.002), "
        "uniform(0.05,0.07) or a ±N% band (uniform over it)",
    )


def build_montecarlo(
    parameters: Sequence[Parameter],
    samples: int | None = None,
    seed: int = 1,
    sampling: str = "random",
    block: int | None = None,
) -> MonteCarloDesign:
    """The nominal case and ``samples`` draws of every parameter (module docstring)."""
    samples = DEFAULT_SAMPLES["montecarlo"] if samples is None else samples
    check_seed(seed)
    _check_options(samples, sampling, block)
    parameters = tuple(drawn(p) for p in parameters)
    check_size("montecarlo", parameters, samples)
    if sampling == "lhs" and block is None:
        block = samples
    columns = [
        p.distribution.ppf(uniforms(seed, p.key, samples, sampling, block)) for p in parameters
    ]
    rows = [tuple(p.nominal for p in parameters)]
    rows += list(zip(*(c.tolist() for c in columns), strict=True)) if parameters else []
    cases = cases_frame(parameters, rows, ["nominal"] + ["sample"] * samples, [""] * (samples + 1))
    for p in parameters:  # a float column even where the nominal value is an integer
        cases[p.key] = cases[p.key].astype(float)
    return MonteCarloDesign("montecarlo", parameters, cases, samples, seed, None, sampling, block)


def check_draws(design: MonteCarloDesign, scenario: Scenario) -> None:
    """Refuse draws the scenario cannot take (a negative area from a wide normal): the
    design's domain check (:func:`~crosscheck.sweep.design.check_domain`), with the mend a
    distribution needs."""
    check_domain(
        design,
        scenario,
        "bound the distribution, e.g. truncnormal(mean,sd,lo,hi) or uniform(lo,hi)",
    )
