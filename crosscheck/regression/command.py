"""``crosscheck regress SCENARIO... --reference DIR [--backends a,b] [--update] [--set k=v]``.

``--backends`` takes comma-separated names, as every list option of crosscheck does; the old
space-separated form (``--backends lagrange newton``) is refused with a line that shows the
comma form, rather than taking ``newton`` for a scenario file.

Exit status: 0 every check passed (or the references were updated); 1 a check failed or a
backend failed; 2 a user mistake: a bad scenario, an unknown backend, or a reference or
tolerance file that cannot be used (missing, corrupt, missing columns, too short an overlap).
Every reference is read before any backend runs, so a bad one fails fast.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import EXIT_FAILED, EXIT_OK
from ..options import add_overrides

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .references import Reference
    from .tolerance_file import ToleranceTable


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "regress",
        help="check runs against stored reference curves (or --update them)",
        description="Run the backends on each scenario and compare every channel with the "
        "reference curves in DIR/<scenario name>/<backend>.csv, with the tolerances declared "
        "in DIR/tolerances.toml. On failure print the table (channel, metric, value, "
        "tolerance, time of the worst deviation) and exit 1. --update rewrites the "
        "references and prints what changed.",
    )
    p.add_argument("scenario", nargs="+", help="scenario TOML file(s) (see models/)")
    p.add_argument(
        "--reference",
        required=True,
        metavar="DIR",
        help="reference directory (holds tolerances.toml)",
    )
    p.add_argument(
        "--backends",
        nargs="+",  # to refuse the old space-separated form with a clear line, not parse it
        default=None,
        metavar="NAME,NAME",
        help="comma-separated backends to check (default: every backend with a reference)",
    )
    p.add_argument(
        "--update",
        action="store_true",
        help="rewrite the references from fresh runs and report the changes",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="with --update, also overwrite references that were not written by "
        "crosscheck (e.g. a digitised curve stored under a backend's name)",
    )
    add_overrides(p)
    p.add_argument(
        "-v", "--verbose", action="store_true", help="print the table for passing runs too"
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..compare import ComparisonError
    from ..errors import UsageError
    from .references import ReferenceStoreError
    from .tolerance_file import read_tolerances

    root = Path(args.reference)
    _refuse_space_separated(args)
    try:
        table = read_tolerances(root)
        jobs = [_plan(path, root, args, table) for path in args.scenario]
        if args.update:
            return _update(jobs, root, table, args.overrides)
        return _regress(jobs, table, args)
    except (ReferenceStoreError, ComparisonError) as exc:
        raise UsageError(str(exc)) from None


def _refuse_space_separated(args: argparse.Namespace) -> None:
    """``--backends a b`` makes ``b`` a scenario path: say how to write the list instead."""
    from ..backends import REGISTRY
    from ..errors import UsageError

    given = list(args.backends or [])
    if len(given) > 1:
        raise UsageError(
            f"--backends {' '.join(given)}: names are comma-separated, as in every crosscheck "
            f"command: --backends {','.join(given)}"
        )
    for path in args.scenario:
        if path in REGISTRY and not Path(path).exists():
            given = ",".join([*given, path])
            raise UsageError(
                f"{path!r} is a backend name, not a scenario file: --backends takes "
                f"comma-separated names, e.g. --backends {given}"
            )


def _checked_step(path: str, step: float | None, args, where: str) -> None:
    """The output step a reference (or the tolerance file) imposes must give a valid run:
    its mistake is named as the file's, before any backend runs."""
    from ..scenario import ScenarioError
    from .references import ReferenceStoreError

    if any(o.split("=", 1)[0].strip() == "simulation.output_step" for o in args.overrides):
        return  # the user's own --set wins, and is checked as theirs
    try:
        _scenario(path, step, args.overrides)
    except ScenarioError as exc:
        if exc.key != "simulation.output_step":
            raise
        raise ReferenceStoreError(f"{where}: output_step = {step!r}: {exc.problem}") from None


def _plan(path: str, root: Path, args, table: ToleranceTable):
    """(scenario path, scenario name, [(backend, reference or problem)]) for one scenario."""
    from ..backends import UnknownBackendError, get_backend
    from ..errors import UsageError
    from ..scenario import load_scenario
    from .references import Reference, ReferenceStoreError, read_reference, stored_backends

    name = load_scenario(path, args.overrides).meta.name
    if args.update:
        _checked_step(path, table.output_step, args, f"{table.source}: settings")
    names = _backend_names(args.backends) or stored_backends(root, name)
    if not names and not args.update and not _runnable(load_scenario(path, args.overrides)):
        # a scenario no backend can represent yet (a spatial one before its backends) has no
        # references to hold: said, not an error
        print(f"{name}: skipped, no backend can run it (each lacks a capability it needs)")
        return path, name, []
    if not names:
        hint = "give --backends" if args.update else "create them with --update --backends"
        raise UsageError(f"no references for scenario {name!r} in {root / name} ({hint})")
    stored, backends = stored_backends(root, name), []
    for b in names:
        try:
            backend = get_backend(b)
        except UnknownBackendError as exc:
            raise UsageError(f"--backends: {exc}") from None
        if args.update:
            try:  # the old reference, to report the changes
                old: Reference | str | None = read_reference(root, name, b)
            except ReferenceStoreError as exc:
                if b in stored and not args.force:
                    # unreadable: it may be a hand-made one whose JSON is missing or broken
                    raise UsageError(
                        f"{exc}; --update would overwrite it: add --force to do so"
                    ) from None
                old = str(exc) if b in stored else None
            if (
                isinstance(old, Reference)
                and "crosscheck_version" not in old.meta
                and not args.force
            ):
                raise UsageError(
                    f"{old.path}: not written by crosscheck (a hand-made or "
                    "digitised reference?); --update would overwrite it: add "
                    "--force to do so"
                )
        else:
            old = read_reference(root, name, b)  # a bad reference stops here, before any run
            _checked_step(path, old.output_step, args, str(old.path.with_suffix(".json")))
        backends.append((backend, old))
    return path, name, backends


def _runnable(scenario: Scenario) -> bool:
    """Whether some backend of the registry has every capability ``scenario`` needs."""
    from ..backends import REGISTRY
    from ..backends.base import required_capabilities

    need = required_capabilities(scenario)
    return any(need in cls.capabilities for cls in REGISTRY.values())


def _backend_names(given: list[str] | None) -> list[str]:
    """The names of a comma-separated ``--backends`` (one argument), in order, each once."""
    from ..errors import UsageError

    if not given:
        return []
    given = given[0]
    names = [n.strip() for n in given.split(",")]
    if not all(names):
        raise UsageError(f"--backends = {given!r}: an empty name (write NAME,NAME)")
    return list(dict.fromkeys(names))


def _scenario(path: str, output_step: float | None, overrides: list[str]) -> Scenario:
    from ..scenario import load_scenario

    step = [f"simulation.output_step={output_step!r}"] if output_step else []
    return load_scenario(path, [*step, *overrides])


def _execute(backend, scenario: Scenario):
    from ..backends import BackendError

    try:
        return backend.run(scenario)
    except BackendError as exc:
        print(f"{scenario.meta.name} / {backend.name}: FAIL, the run failed: {exc}")
        return None


def _regress(jobs, table: ToleranceTable, args) -> int:
    from .check import check_reference

    failed = total = 0
    for path, name, backends in jobs:
        for backend, reference in backends:
            total += 1
            trajectory = _execute(backend, _scenario(path, reference.output_step, args.overrides))
            if trajectory is None:
                failed += 1
                continue
            verdict = check_reference(trajectory, reference, table, name)
            if verdict.passed and not args.verbose:
                print(verdict.summary())
                for note in verdict.notes:
                    print(f"  note: {note}")
            else:
                print(verdict.table())
            failed += not verdict.passed
    print(f"regress: {total - failed} passed, {failed} failed")
    return EXIT_FAILED if failed else EXIT_OK


def _update(jobs, root: Path, table: ToleranceTable, overrides: list[str]) -> int:
    from .references import write_reference

    failed = 0
    for path, name, backends in jobs:
        for backend, old in backends:
            scenario = _scenario(path, table.output_step, overrides)
            trajectory = _execute(backend, scenario)
            if trajectory is None:
                failed += 1
                continue
            declared = table.resolve(name, backend.name)
            channels = list(
                dict.fromkeys(
                    c for d in declared for c in (("x_b", "y_b") if d == "position" else (d,))
                )
            )
            new = write_reference(root, scenario, trajectory, channels)
            print(
                f"{name} / {backend.name}: wrote {new.path} ({len(new.frame)} rows, "
                f"{len(new.channels)} channels, output step {new.output_step:g} s)"
            )
            for line in _changes(old, new, declared):
                print(f"  {line}")
    print(f"regress --update: {sum(len(b) for *_, b in jobs) - failed} written, {failed} failed")
    return EXIT_FAILED if failed else EXIT_OK


def _changes(old: Reference | str | None, new: Reference, declared) -> list[str]:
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
