"""The pytest plugin: a ``crosscheck_regression`` fixture for a user's own reference curves.

Installed with crosscheck (the ``pytest11`` entry point ``crosscheck``), it gives every test
the fixture ``crosscheck_regression``, in the style of pytest-regressions::

    import crosscheck

    def test_paper_case_descent(crosscheck_regression):
        scenario = crosscheck.load_scenario("models/zhu_liu_2009.toml")
        trajectory = crosscheck.run(scenario, "lagrange")
        crosscheck_regression.check(trajectory, "paper_case")

Where the references live
    Beside the test module, in a folder named after it (pytest-regressions' ``datadir``):
    ``tests/test_descent.py`` keeps ``tests/test_descent/<name>/<backend>.csv`` and
    ``<backend>.json``.  That folder is a reference store of ``crosscheck regress``'s format
    (:mod:`crosscheck.regression.references`, written and read by the same code): the CSV
    holds ``t`` and the checked channels in SI units, the JSON the run's record (scenario
    digest and source, engine, settings, the CSV's extent, which is checked on reading).
    ``<name>`` takes the place of the scenario's name, so the same name holds one curve per
    backend.  Without a name the test's own name is used.

First use, and ``--crosscheck-update``
    A missing reference is written and the test **fails**, saying which file it wrote; the next run
    compares with it.  With ``--crosscheck-update`` a reference the run does not match (or that
    cannot be used) is rewritten, the test fails and its message lists what changed (per channel the
    largest difference against its tolerance, as ``regress --update`` prints); a reference the run
    matches is left as it is and the test passes.  This is what pytest-regressions does
    (``--force-regen``), on purpose: a run that wrote a reference has checked nothing, so it must
    not look like a passing one (a reference not committed would otherwise pass unseen on every CI
    run).  Commit the files it writes.

Tolerances
    Per channel and metric, as in :func:`crosscheck.testing.assert_trajectory_matches`:
    ``check(trajectory, "name", tolerances={"v_b": 1e-3, "tension": {"max_abs": 5,
    "nrms": 1e-3}})`` (a bare number is ``max_abs``; ``position`` is the distance between the
    two runs' projectile positions, m).
    Without ``tolerances=`` the table comes from ``--crosscheck-tolerances FILE`` (or the ini
    value ``crosscheck_tolerances``), a file in the layout of ``tolerances.toml``
    (:mod:`crosscheck.regression.tolerance_file`; ``[scenario.NAME]`` there applies to the
    references named ``NAME``, ``[backend.NAME]`` to a backend, ``[settings] min_overlap``
    to all), else from :data:`DEFAULT_TOLERANCES`, which ask for the curve to be reproduced
    to numerical noise.  The channels written are those the tolerances name (all-NaN ones,
    a quantity the backend does not model, left out).

How it differs from pytest-regressions' ``dataframe_regression``
    ``dataframe_regression`` compares a table cell by cell with the stored one: the same
    shape, the same rows, one ``rtol``/``atol`` per column.  Here a run is a curve in time:
    the run is interpolated onto the reference's sample times on the **overlap** of the two
    time spans (which must cover ``min_overlap``, 90 %, of the reference's), so a run with
    another output step, a few event rows more, or a descent a little longer or shorter is
    still compared; and each channel is judged by one or more **metrics** (``max_abs``,
    ``rms``, ``nrms``, ``theil``, :data:`crosscheck.compare.METRICS`) with their own
    tolerances, plus ``position``, a derived channel.  A failure is the readable table of
    :meth:`crosscheck.regression.check.RegressionVerdict.table` (channel, metric, value,
    tolerance, time of the worst deviation) with notes such as a changed scenario digest,
    not a list of differing cells.  The comparison is
    :func:`crosscheck.regression.check.check_reference`, the one ``crosscheck regress`` and
    :mod:`crosscheck.testing` use.

A user's mistake (not a Trajectory, a name that is not a plain file name, an unknown channel
or metric, a bad tolerance file) fails the test with one line, no traceback.

Loading the plugin imports nothing but this module and the light :mod:`crosscheck` package
(``import crosscheck`` defers numpy, pandas and numba): everything else is imported inside
the fixture, so pytest starts as fast for a project that has crosscheck installed and does
not use it.  ``-p no:crosscheck`` disables it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from .regression.check import RegressionVerdict
    from .regression.tolerance_file import ToleranceTable
    from .trajectory import Trajectory

__all__ = ["DEFAULT_TOLERANCES", "CrosscheckRegression"]

#: The tolerances without ``tolerances=`` or a tolerance file: those of the project's own
#: references (reports/reference/tolerances.toml, ``[default]``), which an unchanged run
#: meets to the CSV's rounding and a 1 % change of a parameter does not: position 1e-4 m,
#: speeds 1e-5 m/s, the riser tension 1e-4 N.
DEFAULT_TOLERANCES: Mapping[str, Mapping[str, float]] = {
    "position": {"max_abs": 1e-4},
    "v_b": {"max_abs": 1e-5},
    "v_p": {"max_abs": 1e-5},
    "tension": {"max_abs": 1e-4},
}

_UPDATE = "--crosscheck-update"


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("crosscheck", "crosscheck reference curves (crosscheck_regression)")
    group.addoption(
        _UPDATE,
        action="store_true",
        default=False,
        help="rewrite the reference curves that a run does not match (those tests fail, "
        "listing what changed)",
    )
    group.addoption(
        "--crosscheck-tolerances",
        default=None,
        metavar="FILE",
        help="tolerance file (the layout of crosscheck regress's tolerances.toml) for "
        "crosscheck_regression.check without tolerances=",
    )
    parser.addini(
        "crosscheck_tolerances",
        "tolerance file for crosscheck_regression (relative to the rootdir)",
        default=None,
    )


@pytest.fixture
def crosscheck_regression(request: pytest.FixtureRequest) -> CrosscheckRegression:
    """Check a run against its reference curve beside the test module (see
    :mod:`crosscheck.pytest_plugin`): ``crosscheck_regression.check(trajectory, "name")``."""
    return CrosscheckRegression(request)


class CrosscheckRegression:
    """The object the ``crosscheck_regression`` fixture gives a test.

    Parameters
    ----------
    request : pytest.FixtureRequest
        The test's request: its module names the reference store (``datadir``), its
        configuration the options ``--crosscheck-update`` and ``--crosscheck-tolerances``.
    """

    def __init__(self, request: pytest.FixtureRequest):
        self._request = request
        config = request.config
        module = Path(request.path)
        #: the test module's reference store: ``<module's folder>/<module's stem>/``
        self.datadir: Path = module.parent / module.stem
        self.update: bool = bool(config.getoption(_UPDATE))
        given = config.getoption("--crosscheck-tolerances")
        if given:
            self._tolerance_file: Path | None = Path(config.invocation_params.dir, given)
        elif config.getini("crosscheck_tolerances"):
            self._tolerance_file = Path(config.rootpath, config.getini("crosscheck_tolerances"))
        else:
            self._tolerance_file = None
        self._root = Path(config.rootpath)

    def check(
        self,
        trajectory: Trajectory,
        name: str | None = None,
        *,
        tolerances: Mapping[str, float | Mapping[str, float]] | None = None,
    ) -> RegressionVerdict | None:
        """Compare ``trajectory`` with the reference ``name`` of its backend, or write it.

        Parameters
        ----------
        trajectory : Trajectory
            The run checked.
        name : str, optional
            The reference's name, a plain file name; default the test's name.
        tolerances : mapping, optional
            Channel → ``max_abs`` or ``{metric: tolerance}``; they replace the tolerance
            file's or :data:`DEFAULT_TOLERANCES`.

        Returns
        -------
        RegressionVerdict or None
            The verdict when the run matches its reference.

        Raises
        ------
        pytest.fail.Exception
            With the verdict's table when the run does not match, after writing a reference
            (first use, ``--crosscheck-update``), and in one line on a user's mistake.
        """
        from .compare import ComparisonError
        from .errors import ReferenceStoreError
        from .regression.check import check_reference
        from .regression.references import read_reference
        from .trajectory import Trajectory

        if not isinstance(trajectory, Trajectory):
            _fail(
                "crosscheck_regression.check: expected a crosscheck.Trajectory (what "
                f"crosscheck.run returns), got {type(trajectory).__name__}"
            )
        name = self._name(name)
        backend = trajectory.backend
        csv, side = self._files(name, backend)
        old: Any = None  # what a write replaces: None (nothing), the reference, or its problem
        verdict = problem = None
        try:
            table = self._table(tolerances)
            declared = table.resolve(name, backend)
            if not declared:
                raise ReferenceStoreError(f"{table.source}: declares no tolerance for {name}")
            channels = _stored_channels(trajectory, declared)
            try:
                old = read_reference(self.datadir, name, backend)
            except ReferenceStoreError as exc:
                if csv.exists() or side.exists():
                    old = _unusable(str(exc), self.update)
            if old is not None and not isinstance(old, str):
                try:
                    verdict = check_reference(trajectory, old, table, name)
                except ComparisonError as exc:
                    _unusable(str(exc), self.update)
        except ReferenceStoreError as exc:
            problem = self._shown(exc)
        if problem is not None:  # failed outside the handler: the one line, no chain
            _fail(f"crosscheck_regression: {problem}")
        if verdict is None:  # no reference yet, or (with --crosscheck-update) an unusable one
            return self._write(trajectory, name, channels, declared, old)
        absent = [c for c in channels if c not in old.channels]
        if verdict.passed and not absent:
            return _without_position_parts(verdict)
        if self.update:
            return self._write(trajectory, name, channels, declared, old)
        if verdict.passed:  # a channel declared since the reference was written
            _fail(
                f"crosscheck_regression: {self._relative(csv)} lacks the channels "
                f"{', '.join(absent)} that the tolerances name (rewrite it with {_UPDATE})"
            )
        table_text = _without_position_parts(verdict).table()
        _fail(f"{table_text}\n(the reference: {self._relative(csv)}; {_UPDATE} rewrites it)")

    # ------------------------------------------------------------------------ helpers
    def _name(self, name: str | None) -> str:
        if name is None:  # the test's name, a parametrized test's id made a plain name
            name = re.sub(r"[/\\\x00]", "_", self._request.node.name)
        if (
            not isinstance(name, str)
            or not name
            or name in (".", "..")
            or any(c in name for c in "/\\\x00")
        ):
            _fail(
                f"crosscheck_regression.check: name = {name!r}: expected a plain file name "
                f"(a folder of {self._relative(self.datadir)})"
            )
        return name

    def _files(self, name: str, backend: str) -> tuple[Path, Path]:
        folder = self.datadir / name
        return folder / f"{backend}.csv", folder / f"{backend}.json"

    def _table(self, tolerances: Mapping[str, Any] | None) -> ToleranceTable:
        from .regression.tolerance_file import normalise, parse_tolerances, read_tolerance_file

        if tolerances is not None:
            source = "crosscheck_regression.check(tolerances=...)"
            if not isinstance(tolerances, Mapping):
                return parse_tolerances({"default": tolerances}, source)  # says what is wrong
            given = normalise(tolerances, source)
            return parse_tolerances({"default": {c: dict(m) for c, m in given.items()}}, source)
        if self._tolerance_file is not None:
            return read_tolerance_file(self._tolerance_file)
        return parse_tolerances(
            {"default": {c: dict(m) for c, m in DEFAULT_TOLERANCES.items()}},
            "crosscheck.pytest_plugin.DEFAULT_TOLERANCES",
        )

    def _write(self, trajectory, name, channels, declared, old) -> None:
        from .errors import ReferenceStoreError
        from .regression.references import write_reference
        from .regression.session import changes

        try:
            new = write_reference(self.datadir, _AsRun(trajectory, name), trajectory, channels)
        except (ReferenceStoreError, OSError) as exc:
            csv = self._files(name, trajectory.backend)[0]
            problem = f"cannot write the reference {self._relative(csv)}: {exc}"
        else:
            problem = None
        if problem is not None:
            _fail(f"crosscheck_regression: {problem}")
        where = self._relative(new.path)
        if old is None:
            _fail(
                f"crosscheck_regression: no reference yet: wrote {where} and its .json "
                f"({len(new.frame)} rows, {', '.join(new.channels)}): check and commit them; "
                "the test compares with them from the next run"
            )
        lines = "\n".join(f"  {line}" for line in changes(old, new, declared))
        _fail(f"crosscheck_regression: {_UPDATE}: rewrote {where}:\n{lines}")

    def _relative(self, path: Path) -> str:
        try:
            return str(Path(path).relative_to(self._root))
        except ValueError:
            return str(path)

    def _shown(self, exc: Exception) -> str:
        """The one line of ``exc`` with the store's paths relative to the rootdir."""
        return str(exc).replace(f"{self._root}/", "")


class _AsRun:
    """What :func:`~crosscheck.regression.references.write_reference` records of the scenario,
    taken from the run's own record (``trajectory.meta``): its source, digest and output step,
    with the reference's ``name`` in the place of the scenario's name."""

    def __init__(self, trajectory: Trajectory, name: str):
        record = trajectory.meta.get("scenario") or {}
        self.meta = SimpleNamespace(name=name)
        self.source = record.get("source", "")
        self._digest = record.get("digest")
        step = (trajectory.meta.get("output") or {}).get("output_step")
        self.simulation = SimpleNamespace(output_step=step)

    def digest(self) -> str | None:
        return self._digest


def _unusable(problem: str, update: bool) -> str:
    """A reference that cannot be used: an error, or with ``--crosscheck-update`` the problem
    that its rewrite reports."""
    from .errors import ReferenceStoreError

    if not update:
        raise ReferenceStoreError(f"{problem} (rewrite it with {_UPDATE})")
    return problem


def _without_position_parts(verdict: RegressionVerdict) -> RegressionVerdict:
    """The verdict without the note that x_b, y_b (z_b) are not checked on their own when
    ``position``, which is made of them, is."""
    import dataclasses

    if not any(c.channel == "position" for c in verdict.checks):
        return verdict
    notes = []
    prefix = "not checked (no tolerance declared): "
    for note in verdict.notes:
        if note.startswith(prefix):
            rest = [c for c in note[len(prefix) :].split(", ") if c not in ("x_b", "y_b", "z_b")]
            if not rest:
                continue
            note = prefix + ", ".join(rest)
        notes.append(note)
    return dataclasses.replace(verdict, notes=tuple(notes))


def _stored_channels(trajectory: Trajectory, declared: Mapping[str, Any]) -> list[str]:
    """The columns a reference holds for ``declared`` (``position``: x_b and y_b, with z_b
    for a spatial run), those all NaN in the run (not modelled by its backend) left out."""
    import numpy as np

    from .errors import ReferenceStoreError
    from .regression.session import other_model

    wanted: list[str] = []
    for c in declared:
        if c == "position":
            wanted += ["x_b", "y_b", *(["z_b"] if "z_b" in trajectory.columns else [])]
        else:
            wanted.append(c)
    # a tolerance file's channels of the other model (z_b for a planar run) do not apply
    wanted = list(dict.fromkeys(wanted))
    other = [c for c in wanted if c not in trajectory.columns and c in other_model(trajectory)]
    wanted = [c for c in wanted if c not in other]
    if not wanted:
        raise ReferenceStoreError(
            f"the tolerances name only {', '.join(other)}, of the other model: this "
            f"{trajectory.model} run has none"
        )
    absent = [c for c in wanted if c not in trajectory.columns]
    if absent:
        raise ReferenceStoreError(
            f"the {trajectory.backend} run has no column {', '.join(absent)} (a "
            f"{trajectory.model} run's channels: {', '.join(trajectory.columns[1:])})"
        )
    kept = [c for c in wanted if np.isfinite(np.asarray(trajectory[c], dtype=float)).any()]
    if not kept:
        raise ReferenceStoreError(f"the {trajectory.backend} run has no finite channel to store")
    return kept


def _fail(message: str):
    """Fail the test with ``message`` alone (no traceback: the message says it all)."""
    __tracebackhide__ = True
    pytest.fail(message, pytrace=False)
