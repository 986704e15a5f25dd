"""What ``crosscheck regress`` does, apart from its command line: plan the checks (every
reference read, every setting checked, before any backend runs), run them, or rewrite the
references and say what changed.  :mod:`.command` parses the arguments, calls these and
prints what they give.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..trajectory import Trajectory
    from .check import RegressionVerdict
    from .references import Reference
    from .tolerance_file import ToleranceTable


@dataclass(frozen=True)
class Job:
    """One scenario's checks: its file, its name, and each backend with its reference (for
    an update: the old reference, the problem that makes it unusable, or None)."""

    path: str
    name: str
    backends: list[tuple[Any, Reference | str | None]] = field(default_factory=list)
    #: why the scenario is not checked at all (no backend can represent it yet), else None
    skipped: str | None = None
    #: the registered backends that cannot represent it (a planar one on a spatial scenario)
    not_applicable: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Outcome:
    """One backend on one scenario: the verdict of its check, or ``error``, the one line of
    a run that failed; for an update, ``written`` and ``changes`` instead of a verdict."""

    scenario: str
    backend: str
    verdict: RegressionVerdict | None = None
    error: str | None = None
    #: why the check was not run at all (the reference is of another scenario), else None
    refused: str | None = None
    written: Reference | None = None
    changes: tuple[str, ...] = ()


def _checked_step(path: str, step: float | None, overrides: Sequence[str], where: str) -> None:
    """The output step a reference (or the tolerance file) imposes must give a valid run:
    its mistake is named as the file's, before any backend runs."""
    from ..scenario import ScenarioError
    from .references import ReferenceStoreError

    if any(o.split("=", 1)[0].strip() == "simulation.output_step" for o in overrides):
        return  # the user's own --set wins, and is checked as theirs
    try:
        scenario_for(path, step, overrides)
    except ScenarioError as exc:
        if exc.key != "simulation.output_step":
            raise
        raise ReferenceStoreError(f"{where}: output_step = {step!r}: {exc.problem}") from None


def plan(
    path: str,
    root: Path,
    table: ToleranceTable,
    names: Sequence[str],
    *,
    overrides: Sequence[str],
    update: bool,
    force: bool,
) -> Job:
    """The checks of the scenario at ``path`` by the backends ``names`` (none given: every
    backend with a reference); a bad reference or setting stops here, before any run."""
    from ..backends import UnknownBackendError, get_backend
    from ..errors import UsageError
    from ..scenario import load_scenario
    from .references import Reference, ReferenceStoreError, read_reference, stored_backends

    loaded = load_scenario(path, list(overrides))
    name = loaded.meta.name
    if update:
        _checked_step(path, table.output_step, overrides, f"{table.source}: settings")
    names = list(names) or stored_backends(root, name)
    if not names and not update and not _runnable(loaded):
        # a scenario no backend can represent yet (a spatial one before its backends) has no
        # references to hold: said, not an error
        return Job(path, name, skipped="no backend can run it (each lacks a capability it needs)")
    if not names:
        hint = "give --backends" if update else "create them with --update --backends"
        raise UsageError(f"no references for scenario {name!r} in {root / name} ({hint})")
    stored, backends = stored_backends(root, name), []
    for b in names:
        try:
            backend = get_backend(b)
        except UnknownBackendError as exc:
            raise UsageError(f"--backends: {exc}") from None
        if update:
            if not table.resolve(name, b):  # nothing to store: refused before any run
                raise UsageError(
                    f"{table.source}: declares no tolerance for {name} / {b}, so --update "
                    "would store no channel: declare one (e.g. [default] v_b = "
                    "{ max_abs = 1e-5 })"
                )
            try:  # the old reference, to report the changes
                old: Reference | str | None = read_reference(root, name, b)
            except ReferenceStoreError as exc:
                if b in stored and not force:
                    # unreadable: it may be a hand-made one whose JSON is missing or broken
                    raise UsageError(
                        f"{exc}; --update would overwrite it: add --force to do so"
                    ) from None
                old = str(exc) if b in stored else None
            if isinstance(old, Reference) and "crosscheck_version" not in old.meta and not force:
                raise UsageError(
                    f"{old.path}: not written by crosscheck (a hand-made or "
                    "digitised reference?); --update would overwrite it: add "
                    "--force to do so"
                )
        else:
            old = read_reference(root, name, b)  # a bad reference stops here, before any run
            _checked_step(path, old.output_step, overrides, str(old.path.with_suffix(".json")))
        backends.append((backend, old))
    return Job(path, name, backends, not_applicable=_not_applicable(loaded))


def _not_applicable(scenario: Scenario) -> frozenset[str]:
    """The registered backends that lack a capability ``scenario`` needs."""
    from ..backends import REGISTRY
    from ..backends.base import required_capabilities

    need = required_capabilities(scenario)
    return frozenset(name for name, cls in REGISTRY.items() if need not in cls.capabilities)


def other_model(run) -> set[str]:
    """The fixed columns only the other model has (a planar run has no ``z_b``, a spatial
    one no ``theta_b``, MODEL.md §11.5): a tolerance declared for one of them is not stored
    for a run of this model."""
    from ..trajectory import COLUMNS, SPATIAL_COLUMNS

    own, other = (
        (SPATIAL_COLUMNS, COLUMNS) if run.model == "spatial" else (COLUMNS, SPATIAL_COLUMNS)
    )
    return set(other) - set(own)


def _runnable(scenario: Scenario) -> bool:
    """Whether some backend of the registry has every capability ``scenario`` needs."""
    from ..backends import REGISTRY
    from ..backends.base import required_capabilities

    need = required_capabilities(scenario)
    return any(need in cls.capabilities for cls in REGISTRY.values())


def scenario_for(path: str, output_step: float | None, overrides: Sequence[str]) -> Scenario:
    """The scenario at ``path`` with the reference's output step and then the user's
    ``--set`` values."""
    from ..scenario import load_scenario

    step = [f"simulation.output_step={output_step!r}"] if output_step else []
    return load_scenario(path, [*step, *overrides])


def override_mismatch(path: str, reference: Reference, given: Sequence[str]) -> str | None:
    """Why ``reference``, written with ``--set`` overrides, is not of the scenario run with
    ``given`` (None when it is).  Each recorded override must be in effect: applied after
    ``given`` it changes nothing (the same digest, so that ``a=1e4`` and ``a = 10000``
    agree).  Further ``--set`` values are what-ifs, as against any reference; a reference that
    records none (hand-made, or written before they were recorded) is not checked."""
    from ..scenario import ScenarioError

    recorded = (reference.meta.get("scenario") or {}).get("overrides")
    if not isinstance(recorded, list) or not recorded or list(recorded) == list(given):
        return None
    recorded = [str(o) for o in recorded]
    try:
        run = scenario_for(path, reference.output_step, given).digest()
        same = scenario_for(path, reference.output_step, [*given, *recorded]).digest() == run
    except ScenarioError:  # a recorded override the scenario no longer takes
        same = False
    if same:
        return None
    shown = " ".join(f"--set {o}" for o in recorded)
    now = " ".join(f"--set {o}" for o in given) or "none"
    return (
        f"{reference.path.with_suffix('.json')} was written with {shown}, not in effect in "
        f"this regress (it gives {now}): give the same --set, or rewrite the reference with "
        "--update"
    )


def _execute(backend, scenario: Scenario) -> Trajectory | str:
    """The backend's run, or the one line of its failure."""
    from ..backends import BackendError

    try:
        return backend.run(scenario)
    except BackendError as exc:
        return str(exc)


def check_all(
    jobs: Sequence[Job], table: ToleranceTable, overrides: Sequence[str]
) -> Iterator[Outcome]:
    """Run every backend of every job and check it against its reference, one by one."""
    from .check import check_reference

    for job in jobs:
        for backend, reference in job.backends:
            mismatch = override_mismatch(job.path, reference, overrides)
            if mismatch is not None:  # another scenario than the reference's: not run
                yield Outcome(job.name, backend.name, refused=mismatch)
                continue
            run = _execute(backend, scenario_for(job.path, reference.output_step, overrides))
            if isinstance(run, str):
                yield Outcome(job.name, backend.name, error=run)
            else:
                verdict = check_reference(run, reference, table, job.name)
                yield Outcome(job.name, backend.name, verdict=verdict)


def update_all(
    jobs: Sequence[Job], root: Path, table: ToleranceTable, overrides: Sequence[str]
) -> Iterator[Outcome]:
    """Run every backend of every job and write its reference anew, one by one, with what
    changed from the old one."""
    from ..outputs import writing
    from .references import write_reference

    for job in jobs:
        for backend, old in job.backends:
            scenario = scenario_for(job.path, table.output_step, overrides)
            run = _execute(backend, scenario)
            if isinstance(run, str):
                yield Outcome(job.name, backend.name, error=run)
                continue
            declared = table.resolve(job.name, backend.name)
            channels = list(
                dict.fromkeys(
                    c for d in declared for c in (("x_b", "y_b") if d == "position" else (d,))
                )
            )
            channels = [c for c in channels if c in run.columns or c not in other_model(run)]
            with writing(f"the reference of {job.name} / {backend.name} in {root}"):
                new = write_reference(root, scenario, run, channels, overrides)
            yield Outcome(
                job.name, backend.name, written=new, changes=tuple(changes(old, new, declared))
            )


def changes(old: Reference | str | None, new: Reference, declared) -> list[str]:
    """What changed from ``old`` to ``new``: per channel max |Δ| and where, vs tolerance."""
    from ..compare import ComparisonError, compare_frames

    if old is None:
        return ["new reference"]
    if isinstance(old, str):
        return [f"replaced an unusable reference: {old}"]
    lines = []
    for key, label in (("digest", "scenario digest"), ("engine", "engine")):
        a = old.digest if key == "digest" else old.meta.get(key)
        b = new.digest if key == "digest" else new.meta.get(key)
        if a != b:
            lines.append(f"{label}: {a} → {b}")
    common = [c for c in new.channels if c in old.channels]
    if {"x_b", "y_b"} <= set(common):
        common.insert(0, "position")
    gone = [c for c in old.channels if c not in new.channels]
    added = [c for c in new.channels if c not in old.channels]
    if gone or added:
        lines.append(f"channels: removed {gone or 'none'}, added {added or 'none'}")
    if not common:
        return [*lines, "no channel in common with the old reference"]
    try:
        comparison = compare_frames(
            new.frame, old.frame, name="new", reference_name="old", channels=common
        )
    except ComparisonError as exc:
        return [*lines, f"not comparable with the old reference: {exc}"]
    if old.frame["t"].iloc[-1] != new.frame["t"].iloc[-1] or len(old.frame) != len(new.frame):
        lines.append(
            f"span: {old.frame['t'].iloc[-1]:.6g} s ({len(old.frame)} rows) → "
            f"{new.frame['t'].iloc[-1]:.6g} s ({len(new.frame)} rows)"
        )
    moved = [(c, m) for c, m in comparison.channels.items() if m.max_abs > 0]
    if not moved:
        return [*lines, "curves unchanged (max |Δ| = 0 in every channel)"]
    small = []
    for c, m in moved:
        tol = declared.get(c, {}).get("max_abs")
        if tol and m.max_abs < 0.01 * tol:
            small.append(c)
            continue
        share = f" ({m.max_abs / tol:.3g} × its max_abs tolerance)" if tol else ""
        lines.append(f"{c}: max |Δ| = {m.max_abs:.4g} at t = {m.t_worst:.3f} s{share}")
    if small:
        lines.append(f"moved by less than 1% of their max_abs tolerance: {', '.join(small)}")
    return lines
