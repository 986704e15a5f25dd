"""Sweep designs: which parameter values each case runs.

Every design's case 0 is the nominal point (the scenario's own values, role ``nominal``);
the cases that follow have role ``sample``:

``grid``
    The full Cartesian product of every parameter's levels (a list, a range or a band's
    levels), the first parameter varying slowest.
``oat``
    One at a time around the nominal point: each parameter over its levels with all others
    nominal (a level equal to the nominal value is not repeated: case 0 covers it).  The
    ``varied`` column names the parameter a case moves.
``morris``
    Morris elementary effects, SALib's trajectory sampler: ``samples`` trajectories of
    D + 1 cases each over the parameters' bounds, 4 levels.
``sobol``
    Saltelli's extension of the Sobol' sequence (SALib, scrambled, first and total order
    only): ``samples`` · (D + 2) cases; ``samples`` should be a power of 2.
``montecarlo``
    ``samples`` draws from each parameter's distribution: :mod:`.montecarlo.draws`, whose
    design extends :class:`Design` (the study's :func:`~.study.make_design` dispatches).

Morris and Sobol need numeric bounds on every parameter; grid and one-at-a-time take any
values; a distribution is for Monte Carlo only.  The design is deterministic for a given
seed, which is what ``--resume`` relies on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..scenario import ScenarioError
from .limits import CASES_VARIABLE, MAX_CASES, too_many
from .spec import SOURCE, Parameter

__all__ = [
    "METHODS",
    "SWEEP_METHODS",
    "DEFAULT_SAMPLES",
    "MORRIS_LEVELS",
    "MAX_SEED",
    "Design",
    "build_design",
    "case_count",
    "cases_frame",
    "check_size",
    "check_seed",
    "check_domain",
]

SWEEP_METHODS = ("grid", "oat", "morris", "sobol")  # what :func:`build_design` builds
METHODS = (*SWEEP_METHODS, "montecarlo")
DEFAULT_SAMPLES = {"morris": 10, "sobol": 64, "montecarlo": 1000}
MORRIS_LEVELS = 4
MAX_SEED = 2**32 - 1  # numpy's legacy seeding, which SALib uses, takes 0 … 2**32 − 1


@dataclass(frozen=True)
class Design:
    """The cases of a sweep.

    ``cases`` is indexed by case id (0 = nominal) and holds ``role``, ``varied`` and one
    column per parameter key.  ``problem`` is SALib's problem dict (Morris and Sobol only).
    """

    method: str
    parameters: tuple[Parameter, ...]
    cases: pd.DataFrame
    samples: int | None
    seed: int
    problem: dict[str, Any] | None = None

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.parameters]

    def overrides(self, case: int) -> dict[str, Any]:
        """``{key: value}`` of one case, ready for :meth:`Scenario.replace`."""
        row = self.cases.loc[case]
        return {k: _python(row[k]) for k in self.keys}

    def count_text(self) -> str:
        """Where the number of cases comes from: ``3 × 5 = 15 grid points, plus the nominal
        case`` (one-at-a-time, Morris, Sobol and Monte Carlo in their own terms)."""
        n = len(self.cases) - 1
        d = len(self.parameters)
        if self.method == "grid":
            sizes = [len(p.levels) for p in self.parameters]
            product = " × ".join(map(str, sizes)) + " = " if d > 1 else ""
            made = f"{product}{n} grid point{'s' * (n != 1)}"
        elif self.method == "oat":
            moves = [sum(repr(v) != repr(p.nominal) for v in p.levels) for p in self.parameters]
            made = (" + ".join(map(str, moves)) + " = " if d > 1 else "") + (
                f"{n} level{'s' * (n != 1)} one at a time (a level equal to the nominal "
                "value is the nominal case itself)"
            )
        elif self.method in ("morris", "sobol"):
            extra = 1 if self.method == "morris" else 2
            what = "trajectories" if self.method == "morris" else "base samples"
            made = f"{self.samples} {what} × ({d} + {extra}) = {n} points"
        else:
            made = f"{n} draw{'s' * (n != 1)}"
        return made + ", plus the nominal case"

    def samples_frame(self) -> pd.DataFrame:
        """The non-nominal cases in design order (the order SALib expects)."""
        return self.cases[self.cases["role"] == "sample"]

    def identity(self) -> dict[str, Any]:
        """What makes two designs the same (checked by ``--resume``)."""
        return {
            "method": self.method,
            "samples": self.samples,
            "seed": self.seed,
            "parameters": [{"key": p.key, "nominal": p.nominal} for p in self.parameters],
            "cases_digest": self.digest(),
        }

    def digest(self) -> str:
        text = json.dumps(
            {k: [_python(v) for v in self.cases[k]] for k in self.cases.columns},
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _python(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def cases_frame(
    parameters: Sequence[Parameter],
    rows: list[tuple[Any, ...]],
    roles: list[str],
    varied: list[str],
) -> pd.DataFrame:
    data: dict[str, Any] = {"role": roles, "varied": varied}
    for i, p in enumerate(parameters):
        column = [r[i] for r in rows]
        data[p.key] = (
            column
            if not all(isinstance(v, float) for v in column)
            else np.asarray(column, dtype=float)
        )
    frame = pd.DataFrame(data)
    frame.index.name = "case"
    return frame


def _problem(parameters: Sequence[Parameter], method: str) -> dict[str, Any]:
    for p in parameters:
        if p.bounds is None:
            raise ScenarioError(
                SOURCE,
                p.key,
                p.spec.text,
                f"{method} needs numeric bounds: a range, a ±N% band or a list "
                "of at least two numbers",
            )
    return {
        "num_vars": len(parameters),
        "names": [p.key for p in parameters],
        "bounds": [list(p.bounds) for p in parameters],
    }


def case_count(method: str, parameters: Sequence[Parameter], samples: int | None) -> int:
    """The number of cases ``build_design`` makes, nominal case included, computed exactly
    (Python integers, no overflow) before any case is generated."""
    d = len(parameters)
    if method == "grid":
        return 1 + math.prod(len(p.levels) for p in parameters)
    if method == "oat":
        return 1 + sum(
            sum(repr(level) != repr(p.nominal) for level in p.levels) for p in parameters
        )
    if method == "montecarlo":
        return 1 + int(samples or 0)
    return 1 + int(samples or 0) * (d + (1 if method == "morris" else 2))


def check_size(method: str, parameters: Sequence[Parameter], samples: int | None) -> None:
    problem = too_many("cases", case_count(method, parameters, samples), MAX_CASES, CASES_VARIABLE)
    if problem is None:
        return
    if method == "montecarlo":
        raise ScenarioError("--samples", "samples", samples, f"montecarlo {problem}")
    if method in ("morris", "sobol"):
        raise ScenarioError(
            "--samples",
            "samples",
            samples,
            f"{method} over {len(parameters)} parameter{'s' * (len(parameters) != 1)} {problem}",
        )
    levels = " × ".join(str(len(p.levels)) for p in parameters)
    raise ScenarioError(SOURCE, method, f"{levels} levels", problem)


def check_seed(seed: int) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ScenarioError("--seed", "seed", seed, f"must be an integer in 0 … {MAX_SEED}")


def build_design(
    method: str,
    parameters: Sequence[Parameter],
    samples: int | None = None,
    seed: int = 1,
) -> Design:
    """The cases of ``method`` (one of :data:`SWEEP_METHODS`) over ``parameters`` (see the
    module docstring).  A Monte Carlo design is :func:`.montecarlo.draws.build_montecarlo`'s.

    The design's size is checked against the case limit (``CROSSCHECK_MAX_CASES``, default
    :data:`~.limits.MAX_CASES`) before anything is generated.
    """
    if method not in METHODS:
        raise ScenarioError("--method", "method", method, f"must be one of {', '.join(METHODS)}")
    if method not in SWEEP_METHODS:
        raise ValueError(f"{method} designs are built by crosscheck.sweep.montecarlo.draws")
    check_seed(seed)
    parameters = tuple(parameters)
    for p in parameters:
        if p.spec.kind == "distribution":
            raise ScenarioError(
                SOURCE,
                p.key,
                p.spec.text,
                f"a distribution is for --method montecarlo; {method} takes a list, a "
                "range or a ±N% band",
            )
    nominal = tuple(p.nominal for p in parameters)
    rows, roles, varied = [nominal], ["nominal"], [""]
    problem = None
    if method in ("grid", "oat"):
        if samples is not None:
            raise ScenarioError(
                "--samples",
                "samples",
                samples,
                "only morris and sobol take a sample count (a grid's or a "
                "one-at-a-time sweep's levels come from the specs)",
            )
        check_size(method, parameters, None)
        if method == "grid":
            for combo in itertools.product(*(p.levels for p in parameters)):
                rows.append(combo)
                roles.append("sample")
                varied.append("")
        else:
            for i, p in enumerate(parameters):
                for level in p.levels:
                    if repr(level) == repr(p.nominal):
                        continue
                    rows.append(nominal[:i] + (level,) + nominal[i + 1 :])
                    roles.append("sample")
                    varied.append(p.key)
    else:
        samples = DEFAULT_SAMPLES[method] if samples is None else int(samples)
        if samples < 2:
            raise ScenarioError("--samples", "samples", samples, "must be at least 2")
        problem = _problem(parameters, method)
        if method == "sobol" and samples & (samples - 1):
            raise ScenarioError(
                "--samples",
                "samples",
                samples,
                "sobol needs a power of 2 (the Sobol' sequence's balance "
                "properties hold only then), e.g. 32, 64, 128",
            )
        check_size(method, parameters, samples)
        x = _salib_sample(method, problem, samples, seed)
        for r in x:
            rows.append(tuple(float(v) for v in r))
            roles.append("sample")
            varied.append("")
    return Design(
        method, parameters, cases_frame(parameters, rows, roles, varied), samples, seed, problem
    )


def _salib_sample(method: str, problem: dict[str, Any], samples: int, seed: int) -> np.ndarray:
    if method == "morris":
        from SALib.sample import morris

        return morris.sample(problem, samples, num_levels=MORRIS_LEVELS, seed=seed)
    from SALib.sample import sobol

    with warnings.catch_warnings():
        # SALib warns when N exceeds skip_values; the scrambled sequence needs no skip
        warnings.simplefilter("ignore", UserWarning)
        return sobol.sample(problem, samples, calc_second_order=False, scramble=True, seed=seed)


def check_domain(design: Design, scenario: Any, hint: str = "") -> None:
    """Refuse, before any case runs, a case value the scenario cannot take (a grid level
    below a key's lower limit, a draw of a wide normal that makes an area negative).

    Each parameter's values are tried alone, the others nominal, through the scenario's own
    validation (:meth:`~crosscheck.scenario.Scenario.replace`): the smallest and the largest
    of a numeric parameter (every key's domain is an interval), each distinct value of any
    other.  The error names the key, the spec, the value and its first case; ``hint`` says
    how to mend it.  One check for every design: a grid, a one-at-a-time sweep, Morris,
    Sobol and Monte Carlo.
    """
    cases = design.samples_frame()
    for p in design.parameters:
        column = cases[p.key].tolist()
        if not column:
            continue
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in column):
            if not all(math.isfinite(float(v)) for v in column):
                raise ScenarioError(SOURCE, p.key, p.spec.text, "gives a value that is not finite")
            tried = [min(column, key=float), max(column, key=float)]
        else:
            tried = list(dict.fromkeys(column))
        for value in tried:
            try:
                scenario.replace(**{p.key: _python(value)})
            except ScenarioError as exc:
                case = int(cases.index[column.index(value)])
                shown = f"{value:.6g}" if isinstance(value, float) else repr(value)
                word = "draws" if design.method == "montecarlo" else "gives the level"
                raise ScenarioError(
                    SOURCE,
                    p.key,
                    p.spec.text,
                    f"{word} {shown} (case {case}), where the scenario's key {exc.problem}"
                    + (f"; {hint}" if hint else ""),
                ) from None
