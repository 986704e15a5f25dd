"""The ``crosscheck`` command line.

Every user mistake (a bad scenario, an unknown backend or option value) ends in one line on
stderr and exit status 2; a numerical failure of a backend, or an output that cannot be
written, in one line and status 1.  Anything unexpected (a bug) is one line too, naming the
command and the log file that holds the full trace (under ``$CROSSCHECK_LOG_DIR``, else
``$XDG_CACHE_HOME/crosscheck/logs`` or ``~/.cache/crosscheck/logs``).  With
``CROSSCHECK_DEBUG=1`` the traceback is shown instead.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

from .errors import (
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    CrosscheckError,
    ScenarioError,
    UsageError,
    caused_by_interrupt,
)
from .options import add_overrides

#: the subcommands that other modules add, name -> (module, the line ``crosscheck --help``
#: shows).  Each module has ``add_parser(subparsers)``, which registers its parser with
#: ``set_defaults(handler=run)``; ``run(args) -> int`` may raise ScenarioError or UsageError
#: for user mistakes.  A module is imported only when its command is the one given (to run
#: or to show its help): a command imports what it uses, and ``--version``, ``--help`` or
#: ``backends`` never load what ``sweep`` needs.  (tests/test_startup.py checks each line
#: against its module's own.)
EXTENSIONS: dict[str, tuple[str, str]] = {
    "calibrate": (
        "crosscheck.calibrate",
        "find the launch elevation that meets the design point",
    ),
    "report": (
        "crosscheck.report.command",
        "run every backend, compare them and write an HTML validation report",
    ),
    "regress": (
        "crosscheck.regression.command",
        "check runs against stored reference curves (or --update them)",
    ),
    "sweep": (
        "crosscheck.sweep.command",
        "parameter sensitivity sweep (grid, one-at-a-time, Morris, Sobol)",
    ),
}


def _add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file (see models/)")
    add_overrides(p)


def package_version() -> str:
    """The installed distribution's version (the source tree's when not installed)."""
    from ._version import __version__

    return __version__


def positive_seconds(text: str) -> float:
    """argparse type of ``--timeout``: a finite number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number of seconds > 0")
    return value


def command_of(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` names: its first word that is not an option (the top level
    has only ``--help`` and ``--version``, which take no value); None when there is none."""
    return next((a for a in argv if not a.startswith("-")), None)


EVERY_COMMAND = "*"  # build_parser's command: every command in full


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser: every built-in command in full, and the command of
    :data:`EXTENSIONS` named ``command`` (every one with :data:`EVERY_COMMAND`); each other one
    is a stand-in that carries only its name and help line, so that its module is not
    imported."""
    parser = argparse.ArgumentParser(
        prog="crosscheck",
        description="Multibody cross-check of a parachute-projectile system, in the plane of "
        "fire or in three dimensions.",
    )
    parser.add_argument("--version", action="version", version=f"crosscheck {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "run",
        help="run one backend on a scenario, write NAME.csv and NAME.json",
        description="Run one backend on a scenario; write DIR/NAME.csv (the trajectory "
        "columns of docs/model.md, then extras) and DIR/NAME.json (scenario file, overrides, "
        "settings, timings, events, warnings).  NAME is the backend, or BACKEND-TAG with "
        "--tag: give each variant of a run its own tag (or --out) to keep them apart.",
    )
    _add_scenario(p)
    p.add_argument(
        "--backend",
        default=None,
        help="backend name (see `crosscheck backends`; default: lagrange, or newton for a "
        'scenario with [simulation] model = "spatial", which lagrange cannot run)',
    )
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument(
        "--tag",
        default=None,
        metavar="TAG",
        help="name the outputs BACKEND-TAG.csv/.json/.parquet, so that runs with different "
        "--set values do not replace each other",
    )
    p.add_argument("--parquet", action="store_true", help="also write NAME.parquet")
    p.add_argument(
        "--timeout",
        type=positive_seconds,
        default=None,
        metavar="SECONDS",
        help="fail the run (status 1, no table) if it computes longer than SECONDS",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace NAME.csv/.json/.parquet even when no earlier run of crosscheck wrote them",
    )

    sub.add_parser(
        "backends",
        help="list the backends and their capabilities",
        description="List the registered backends with their capabilities.",
    )

    p = sub.add_parser(
        "errata",
        help="check the paper's printed T, A, B, C against the derivation",
        description="Derive eq. 12 from the kinetic energy with sympy and compare "
        "entry by entry with the printed eqs. 5, 11 and 12 (as transcribed).",
    )
    p.add_argument("--format", choices=("table", "json"), default="table")

    for name, (module, line) in EXTENSIONS.items():
        if command == EVERY_COMMAND or name == command:
            importlib.import_module(module).add_parser(sub)
        else:
            sub.add_parser(name, help=line, add_help=False)
    return parser


def complete_parser() -> argparse.ArgumentParser:
    """The parser with every command in full: the documentation's CLI reference.

    Returns
    -------
    argparse.ArgumentParser
        ``crosscheck``'s parser, each command's options included.
    """
    return build_parser(EVERY_COMMAND)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(command_of(words))
    args = parser.parse_args(words)
    try:
        return args.handler(args) if hasattr(args, "handler") else COMMANDS[args.command](args)
    except (ScenarioError, UsageError) as exc:
        return _fail(f"error: {exc}", EXIT_USAGE)
    except CrosscheckError as exc:  # a backend's failure, an output that cannot be written
        return _fail(f"error: {exc}", EXIT_FAILED)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
    except BrokenPipeError:  # e.g. `crosscheck errata | head`
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (silence the flush at exit)
        return EXIT_OK
    except Exception as exc:  # a bug: one line, the trace in a log file
        if caused_by_interrupt(exc):  # a Ctrl-C that an engine handed back wrapped
            return _fail("interrupted", 130)
        if os.environ.get("CROSSCHECK_DEBUG") == "1":
            raise
        log = log_trace(args.command, sys.argv if argv is None else ["crosscheck", *argv])
        print(
            f"error: crosscheck {args.command} failed unexpectedly ({_one_line(exc)}); "
            f"the full trace is in {log}",
            file=sys.stderr,
        )
        return EXIT_FAILED


def _fail(message: str, code: int) -> int:
    if os.environ.get("CROSSCHECK_DEBUG") == "1":
        raise
    print(message, file=sys.stderr)
    return code


def _one_line(exc: BaseException, limit: int = 200) -> str:
    text = " ".join(str(exc).split())
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def log_directory() -> Path:
    """Where unexpected failures are logged: ``$CROSSCHECK_LOG_DIR``, else
    ``$XDG_CACHE_HOME/crosscheck/logs``, else ``~/.cache/crosscheck/logs``."""
    if os.environ.get("CROSSCHECK_LOG_DIR"):
        return Path(os.environ["CROSSCHECK_LOG_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache) / "crosscheck" / "logs"


def log_trace(command: str, argv: Sequence[str]) -> str:
    """Write the current exception's trace to a new log file; returns its path (or, when
    even that fails, a note saying so)."""
    import tempfile

    stamp = time.strftime("%Y%m%d-%H%M%S")
    text = (
        f"crosscheck {package_version()}, Python {sys.version.split()[0]}\n"
        f"command: {' '.join(argv)}\n\n{traceback.format_exc()}"
    )
    for directory in (log_directory(), Path(tempfile.gettempdir())):
        path = directory / f"crosscheck-{command}-{stamp}-{os.getpid()}.log"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
        except OSError:
            continue
        return str(path)
    return "<no log: neither the log directory nor the temporary directory is writable>"


def _backend(name: str):
    from .backends import UnknownBackendError, get_backend

    try:
        return get_backend(name)
    except UnknownBackendError as exc:
        raise UsageError(f"--backend = {name!r}: {exc}") from None


def _load(args):
    from .scenario import load_scenario

    return load_scenario(args.scenario, args.overrides)


# ----------------------------------------------------------------------------- commands
def cmd_run(args) -> int:
    """``crosscheck run``, holding its output name in ``--out`` (:mod:`.locks`): a second run
    of the same backend and tag into the same directory is refused while this one runs."""
    from . import locks, outputs

    if args.backend is None:  # the paper's formulation, or newton where it cannot run
        args.backend = "newton" if _load(args).simulation.spatial else "lagrange"
    stem = outputs.run_stem(_backend(args.backend).name, outputs.check_tag(args.tag))
    with locks.hold(Path(args.out), name=stem):
        return _run(args)


def _run(args) -> int:
    """``crosscheck run``: everything is checked before anything is computed or deleted.

    Order: the backend, the tag, the scenario and its settings, the output files
    (:class:`crosscheck.outputs.RunFiles`: the policy of which files a run may replace);
    then the run; then the files.  A run that fails leaves a ``status: failed`` JSON and no
    table of its name.
    """
    from . import deadline
    from .backends import BackendError
    from .outputs import RunFiles, check_tag
    from .physics.deployment import deployment_state
    from .physics.spatial_deployment import spatial_deployment_state

    backend = _backend(args.backend)
    check_tag(args.tag)
    scenario = _load(args)
    backend.settings_for(scenario)  # a bad setting is a usage error before anything runs
    # so is a stop altitude above the deployment
    (spatial_deployment_state if scenario.simulation.spatial else deployment_state)(scenario)
    files = RunFiles.plan(
        Path(args.out), backend.name, args.tag, parquet=args.parquet, force=args.force
    )
    record = {
        "file": str(Path(args.scenario).resolve()),
        "overrides": list(args.overrides),
        "tag": args.tag,
        "timeout": args.timeout,
    }
    try:
        with deadline.limit(args.timeout):
            trajectory = backend.run(scenario)
    except BackendError as exc:
        files.write_failed(
            {
                "backend": backend.name,
                "status": "failed",
                "error": str(exc),
                "scenario": {
                    "name": scenario.meta.name,
                    "source": scenario.source,
                    "digest": scenario.digest(),
                    "overrides": list(args.overrides),
                },
                "run": record,
            }
        )
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    trajectory.meta["scenario"]["overrides"] = list(args.overrides)
    trajectory.meta["run"] = record
    files.write(trajectory)
    _print_run(trajectory, scenario, files.csv, files.json)
    return EXIT_OK


def _print_run(trajectory, scenario, csv: Path, record: Path) -> None:
    from .summary import design_crossing, load_event_lines, peak_tension_label

    meta, ev = trajectory.meta, trajectory.events
    print(
        f"{meta['backend']}: {len(trajectory)} samples, t = {ev['deployment']['t']:.3f} … "
        f"{ev['stop']['t']:.3f} s → {csv}, {record.name}"
    )
    print(
        f"  time: computing {meta['wall_time']:.3f} s (wall_time); preparation "
        f"{meta.get('prepare_time', 0.0):.3f} s (prepare_time: compilation, model set-up)"
    )
    if scenario.design is not None:
        d = design_crossing(trajectory, scenario.design.altitude)
        where = f"{scenario.design.altitude:g} m"
        if d is None:
            print(f"  design altitude {where} not reached")
        else:
            print(
                f"  design altitude {where} crossed at t = {d['t']:.3f} s, v_b = "
                f"{d['v_b']:.3f} m/s (design speed {scenario.design.speed:g} m/s)"
            )
    if "peak_tension" in ev:
        pk = ev["peak_tension"]
        label = peak_tension_label(trajectory, scenario)
        print(f"  {label} {pk['tension']:.1f} N at t = {pk['t']:.3f} s")
    for line in load_event_lines(trajectory):
        print(f"  {line}")
    cross = f", z_b = {ev['stop']['z_b']:.2f} m" if "z_b" in ev["stop"] else ""  # spatial
    print(f"  stop at x_b = {ev['stop']['x_b']:.2f} m{cross}, v_b = {ev['stop']['v_b']:.3f} m/s")
    for w in meta["warnings"]:
        print(f"  warning: {w}")


def backend_catalog() -> list[dict[str, str]]:
    """What ``crosscheck backends`` lists: each backend's name, description, capabilities,
    apparent mass and integrator, in the registry's order.

    Read from the registry once per version of the source (importing it imports every
    backend's module, and with them numba, numpy and pandas) and kept beside the compiled
    kernels, in the directory named by the source's digest; every later call reads that file
    and imports none of them.  A cache that cannot be read or written is read again from
    the registry.
    """
    from . import _numba_cache

    path = _numba_cache.cache_directory() / "backends.pickle"
    catalog = _numba_cache.load_derived(path)
    if isinstance(catalog, list) and all(
        isinstance(row, dict) and set(row) == set(CATALOG_FIELDS) for row in catalog
    ):
        return catalog
    from .backends import REGISTRY

    catalog = [
        {
            "name": name,
            "description": cls.description,
            "capabilities": ", ".join(cls.capabilities.names() or ["trajectory only"]),
            "apparent_mass": cls.capabilities.apparent_mass,
            "integrator": cls.integrator,
        }
        for name, cls in REGISTRY.items()
    ]
    _numba_cache.store_derived(path, catalog)
    return catalog


CATALOG_FIELDS = ("name", "description", "capabilities", "apparent_mass", "integrator")


def cmd_backends(args) -> int:
    catalog = backend_catalog()
    width = max(len(row["name"]) for row in catalog)
    for row in catalog:
        print(f"{row['name']:<{width}}  {row['description']}")
        print(
            f"{'':<{width}}  capabilities: {row['capabilities']}; apparent mass: "
            f"{row['apparent_mass']}; integrator: {row['integrator']}"
        )
    return EXIT_OK


def cmd_errata(args) -> int:
    from .errata import check_errata, errata_as_json, format_table

    records = check_errata()
    if args.format == "json":
        print(json.dumps(errata_as_json(records), indent=2, ensure_ascii=False))
    else:
        print(format_table(records))
    return EXIT_OK


COMMANDS = {
    "run": cmd_run,
    "backends": cmd_backends,
    "errata": cmd_errata,
}

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
