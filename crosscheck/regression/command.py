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

from ..errors import EXIT_FAILED, EXIT_OK
from ..options import add_overrides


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
    from ..locks import hold
    from .session import check_all, update_all
    from .tolerance_file import read_tolerances

    root = Path(args.reference)
    _refuse_space_separated(args)
    table = read_tolerances(root)  # a file that cannot be used is a UsageError by its class
    names = _backend_names(args.backends)
    if args.update:  # one --update at a time in DIR (crosscheck.locks)
        with hold(root, option="--reference"):
            jobs = _plan_all(args, root, table, names)
            return _print_updates(update_all(jobs, root, table, args.overrides), jobs)
    jobs = _plan_all(args, root, table, names)
    for job in jobs:
        if job.skipped:
            print(f"{job.name}: skipped, {job.skipped}")
    return _print_checks(check_all(jobs, table, args.overrides), args.verbose, jobs, bool(names))


def _plan_all(args: argparse.Namespace, root: Path, table, names: list[str]):
    from .session import plan

    return [
        plan(
            path,
            root,
            table,
            names,
            overrides=args.overrides,
            update=args.update,
            force=args.force,
        )
        for path in args.scenario
    ]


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


def _print_failure(outcome) -> None:
    print(f"{outcome.scenario} / {outcome.backend}: FAIL, the run failed: {outcome.error}")


def _print_checks(outcomes, verbose: bool, jobs, chosen: bool) -> int:
    failed = total = 0
    engines: dict[tuple[str, str], int] = {}  # (backend, "engine A → B") -> references
    for outcome in outcomes:
        total += 1
        if outcome.refused is not None:
            print(f"{outcome.scenario} / {outcome.backend}: FAIL, {outcome.refused}")
            failed += 1
            continue
        if outcome.error is not None:
            _print_failure(outcome)
            failed += 1
            continue
        verdict = outcome.verdict
        if verdict.passed and not verbose:
            print(verdict.summary())
            for note in verdict.notes:
                if note.startswith("engine "):  # the same for every reference: once, below
                    key = (outcome.backend, note)
                    engines[key] = engines.get(key, 0) + 1
                else:
                    print(f"  note: {note}")
        else:
            print(verdict.table())
        failed += not verdict.passed
    for (backend, note), count in engines.items():
        print(f"note: {backend}: {note} since {_references(count)} were written")
    if not chosen:
        for line in _skipped(jobs):
            print(line)
    print(f"regress: {total - failed} passed, {failed} failed")
    return EXIT_FAILED if failed else EXIT_OK


def _references(count: int) -> str:
    return "the reference" if count == 1 else f"the {count} references"


def _skipped(jobs) -> list[str]:
    """One line per registered backend that has no reference for some of the scenarios (and
    so was not checked there), naming them: without ``--backends``, ``regress`` checks only
    the backends with a reference."""
    from ..backends import REGISTRY

    missing: dict[str, list[str]] = {}
    jobs = [job for job in jobs if job.skipped is None]  # said apart
    for job in jobs:
        stored = {backend.name for backend, _ in job.backends}
        for b in REGISTRY:
            if b not in stored and b not in job.not_applicable:
                missing.setdefault(b, []).append(job.name)
    lines = []
    for b, names in missing.items():
        where = f"all {len(jobs)} scenarios" if len(names) == len(jobs) > 1 else ", ".join(names)
        lines.append(f"skipped, no reference: {b} ({where})")
    return lines


def _print_updates(outcomes, jobs) -> int:
    failed = 0
    for outcome in outcomes:
        if outcome.error is not None:
            _print_failure(outcome)
            failed += 1
            continue
        new = outcome.written
        print(
            f"{outcome.scenario} / {outcome.backend}: wrote {new.path} ({len(new.frame)} rows, "
            f"{len(new.channels)} channels, output step {new.output_step:g} s)"
        )
        for line in outcome.changes:
            print(f"  {line}")
    written = sum(len(job.backends) for job in jobs) - failed
    print(f"regress --update: {written} written, {failed} failed")
    return EXIT_FAILED if failed else EXIT_OK
