"""``crosscheck report``: the validation report of one scenario across the backends.

Registered through ``crosscheck.cli.EXTENSIONS``; this module imports nothing heavy, so
building the parser stays cheap.  Exit status: 0, or 1 with ``--check`` when a backend
fails to run or breaks a declared tolerance (or a reference curve or the errata check
cannot be evaluated); 2 for a usage mistake (a reference curve or ``--softness`` file that
cannot be used is one, found before anything runs); 143 when stopped by SIGTERM, which, as a
Ctrl-C, ends the workers and leaves no staging directory.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import threading
from pathlib import Path

from ..options import add_overrides

EXIT_OK, EXIT_FAILED = 0, 1


def add_parser(subparsers) -> None:
    """Register the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="run every backend, compare them and write an HTML validation report",
        description="Run the backends on a scenario (in parallel processes), compare them "
        "with the reference backend and write DIR/index.html (one self-contained page, its "
        "figures embedded), metrics.json, metrics.csv, each backend's trajectory CSV and "
        "JSON, and manifest.json (the scenario file, its digest and the report's files).",
    )
    p.add_argument(
        "scenario",
        nargs="+",
        help="scenario TOML file(s) (see models/); with several, each report goes to "
        "DIR/<scenario name> and DIR/index.html tables their design loads",
    )
    add_overrides(p)
    p.add_argument(
        "--backends",
        default=None,
        metavar="A,B,...",
        help="backends to run, comma-separated (default: all registered)",
    )
    p.add_argument(
        "--reference",
        "--reference-backend",
        dest="reference",
        default=None,
        metavar="NAME",
        help="the backend the others are compared with (default: lagrange, the derived "
        "eq. 12; for a scenario it cannot run, a spatial one, the first backend that can); "
        "added to --backends when not there",
    )
    p.add_argument(
        "--reference-curve",
        dest="curves",
        action="append",
        default=[],
        metavar="FILE.csv",
        help="external curve to overlay and score: a 't' "
        "column and trajectory channel names (docs/model.md), SI units (repeatable)",
    )
    p.add_argument(
        "--convergence",
        action="store_true",
        help="add the work-precision study (several tolerances or steps each)",
    )
    p.add_argument(
        "--softness",
        default=None,
        metavar="FILE.json",
        help="a constraint-softness study to draw in the convergence section (the data of "
        "a benchmark such as benchmarks/mujoco_softness.py; its format: "
        "crosscheck.report.softness)",
    )
    p.add_argument(
        "--tolerance",
        dest="tolerances",
        action="append",
        default=[],
        metavar="BACKEND.METRIC=VALUE",
        help="override one tolerance of crosscheck.tolerances.AGREEMENT",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output directory (default: out/report/<scenario name>); it must be absent, "
        "empty or an earlier report of the same scenario; with several scenarios, the "
        "directory of the index and of one report directory each (default: out/report)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier report of another scenario (another file, or other "
        "content or --set values); a user's own files in DIR are kept in any case",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit with status 1 if any backend fails or breaks a tolerance",
    )
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="record the runs not finished after SECONDS as failed and stop them "
        "(default: no limit)",
    )
    p.add_argument(
        "--no-errata", dest="errata", action="store_false", help="skip the symbolic errata check"
    )
    p.add_argument(
        "--no-progress",
        dest="progress",
        action="store_const",
        const=False,
        default=None,
        help="no progress bar",
    )
    p.set_defaults(handler=run)


def parse_tolerance(text: str, known_backends) -> tuple[tuple[str, str], float]:
    """``BACKEND.METRIC=VALUE`` -> ((backend, metric), value); UsageError when malformed."""
    from ..errors import UsageError
    from .metrics import VERDICT_METRICS

    key, sep, raw = text.partition("=")
    backend, dot, metric = key.strip().rpartition(".")
    if not sep or not dot:
        raise UsageError(f"--tolerance {text!r}: expected BACKEND.METRIC=VALUE")
    if backend not in known_backends:
        raise UsageError(
            f"--tolerance {text!r}: unknown backend {backend!r} "
            f"(known: {', '.join(known_backends)})"
        )
    if metric not in VERDICT_METRICS:
        raise UsageError(
            f"--tolerance {text!r}: unknown metric {metric!r} (known: {', '.join(VERDICT_METRICS)})"
        )
    try:
        value = float(raw)
    except ValueError:
        raise UsageError(f"--tolerance {text!r}: {raw!r} is not a number") from None
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"--tolerance {text!r}: must be a finite number ≥ 0")
    return (backend, metric), value


def check_curves(paths) -> None:
    """Read every ``--reference-curve`` before anything runs: a file that is missing,
    empty, without ``t``, with a column that is not a channel, with fewer than two times or
    times that do not increase, or without one value, is a UsageError (one line)."""
    import numpy as np

    from ..compare import ComparisonError
    from ..errors import UsageError
    from .metrics import read_curve

    for path in paths:
        try:
            frame = read_curve(path)
        except ComparisonError as exc:
            raise UsageError(f"--reference-curve {exc}") from None
        t = frame["t"].to_numpy(dtype=float)
        if t.size < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            problem = "'t' must hold at least two finite times, increasing strictly"
        elif not np.isfinite(frame.drop(columns="t").to_numpy(dtype=float)).any():
            problem = "no finite value in any channel"
        else:
            continue
        raise UsageError(f"--reference-curve {path}: {problem}")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C's KeyboardInterrupt is, so that the same clean-up runs
    (a subclass: the paths that recognise an interrupt wrapped by an engine see it too)."""


@contextlib.contextmanager
def terminated_as_interrupt():
    """For the ``with`` block, SIGTERM ends the worker processes and raises
    :class:`Terminated` in this process (the staging directory is then discarded as on
    Ctrl-C); outside the main thread, a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        import multiprocessing

        # a Ctrl-C in a terminal reaches the workers too; SIGTERM reaches only this process,
        # whose pool would otherwise wait for the runs under way before the clean-up
        for child in multiprocessing.active_children():
            child.terminate()
        raise Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    """Handler of ``crosscheck report``."""
    from ..backends import REGISTRY
    from ..errors import UsageError
    from .build import ReportOptions, build_report

    if args.backends is None:
        names = list(REGISTRY)
    else:
        names = [n.strip() for n in args.backends.split(",") if n.strip()]
        if not names:
            raise UsageError("--backends: no backend named")
    chosen = args.reference is not None
    if not chosen:
        args.reference = "lagrange"
    for option, name in [*(("--backends", n) for n in names), ("--reference", args.reference)]:
        if name not in REGISTRY:
            raise UsageError(f"{option}: unknown backend {name!r} (known: {', '.join(REGISTRY)})")
    if args.out is not None:
        from .outdir import refuse_current_directory

        refuse_current_directory(Path(args.out))
    reference = args.reference
    if not chosen and args.backends is not None and len(args.scenario) == 1:
        from ..scenario import load_scenario
        from .build import with_reference

        scenario = load_scenario(args.scenario[0], args.overrides)
        stand_in = ReportOptions(args.scenario[0], tuple(names), reference_chosen=False)
        reference = with_reference(stand_in, scenario).reference  # a spatial one: another
    if args.backends is not None and reference not in names:
        print(
            f"note: the reference backend {reference} is not in --backends: it is "
            "added, the others are compared with it (choose another with --reference NAME)",
            file=sys.stderr,
        )
    if args.jobs < 1:
        raise UsageError(f"--jobs = {args.jobs}: must be at least 1")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout = {args.timeout:g}: must be positive")
    tolerances = dict(parse_tolerance(t, list(REGISTRY)) for t in args.tolerances)
    check_curves(args.curves)
    softness = None
    if args.softness is not None:
        from .softness import SoftnessError, read_softness

        try:
            softness = read_softness(args.softness)
        except SoftnessError as exc:
            raise UsageError(f"--softness {exc}") from None
    options = ReportOptions(
        scenario=args.scenario[0],
        backends=tuple(dict.fromkeys(names)),
        overrides=tuple(args.overrides),
        reference=args.reference,
        reference_chosen=chosen,
        curves=tuple(args.curves),
        convergence=args.convergence,
        out=args.out,
        tolerances=tolerances,
        jobs=args.jobs,
        errata=args.errata,
        progress=args.progress,
        timeout=args.timeout,
        force=args.force,
        softness=softness,
    )
    from ..locks import hold

    several = len(args.scenario) > 1
    if args.out is not None:
        out = Path(args.out)
    elif several:
        from .index import DEFAULT_ROOT

        out = DEFAULT_ROOT
    else:
        from ..scenario import load_scenario
        from .build import default_out

        out = default_out(load_scenario(args.scenario[0], args.overrides))
    try:
        with hold(out), terminated_as_interrupt():  # one command at a time in ``out``
            if several:
                from .index import build_reports

                outcomes, index = build_reports(options, args.scenario, out)
            else:
                outcomes, index = [build_report(options)], None
    except Terminated:
        print("terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    for outcome in outcomes:
        print(f"report: {outcome.out / 'index.html'} ({outcome.wall_time:.1f} s)")
        for failure in outcome.failures:
            print(f"  FAIL {failure}", file=sys.stderr)
    if index is not None:
        total = sum(o.wall_time for o in outcomes)
        print(f"index: {index} ({len(outcomes)} reports, {total:.1f} s)")
    if args.check and not all(o.passed for o in outcomes):
        return EXIT_FAILED
    return EXIT_OK
