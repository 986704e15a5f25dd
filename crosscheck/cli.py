"""The ``crosscheck`` command line.

Every user mistake (a bad scenario, an unknown backend or option value) ends in one line on
stderr and exit status 2; a numerical failure of a backend in one line and status 1.  No
traceback is shown unless ``CROSSCHECK_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, ScenarioError, UsageError

#: modules that add a subcommand: each has ``add_parser(subparsers)``, which registers its
#: parser with ``set_defaults(handler=run)``; ``run(args) -> int`` may raise ScenarioError or
#: UsageError for user mistakes.
EXTENSIONS: list[str] = [
    "crosscheck.calibrate",
    "crosscheck.report.command",
    "crosscheck.regression.command",
    "crosscheck.sweep.command",
]


def _add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file (see models/)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a scenario key (repeatable)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crosscheck",
        description="Multibody cross-check of a planar parachute-projectile system.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "run",
        help="run one backend on a scenario, write NAME.csv and NAME.json",
        description="Run one backend on a scenario; write DIR/NAME.csv (MODEL.md "
        "§7 columns, then extras) and DIR/NAME.json (settings, events, warnings).",
    )
    _add_scenario(p)
    p.add_argument("--backend", default="lagrange", help="backend name (see `crosscheck backends`)")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--parquet", action="store_true", help="also write NAME.parquet")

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

    for module in EXTENSIONS:
        importlib.import_module(module).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args) if hasattr(args, "handler") else COMMANDS[args.command](args)
    except ScenarioError as exc:
        return _fail(f"error: {exc}", EXIT_USAGE)
    except UsageError as exc:
        return _fail(f"error: {exc}", EXIT_USAGE)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
    except BrokenPipeError:  # e.g. `crosscheck errata | head`
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (silence the flush at exit)
        return EXIT_OK


def _fail(message: str, code: int) -> int:
    if os.environ.get("CROSSCHECK_DEBUG") == "1":
        raise
    print(message, file=sys.stderr)
    return code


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
    from .backends import BackendError
    from .trajectory import atomic_write_text, to_jsonable

    backend = _backend(args.backend)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out = {args.out!r}: {exc.strerror or exc}") from None
    csv, meta_path = out / f"{backend.name}.csv", out / f"{backend.name}.json"
    # an earlier run's files must not survive a run that fails, whatever the reason
    csv.unlink(missing_ok=True)
    meta_path.unlink(missing_ok=True)
    scenario = _load(args)
    backend.settings_for(scenario)  # a bad setting is a usage error before anything runs
    try:
        trajectory = backend.run(scenario)
    except BackendError as exc:
        # never leave a plausible-looking table behind
        csv.unlink(missing_ok=True)
        record = {
            "backend": backend.name,
            "status": "failed",
            "error": str(exc),
            "scenario": {"name": scenario.meta.name, "source": scenario.source},
        }
        atomic_write_text(meta_path, json.dumps(to_jsonable(record), indent=2) + "\n")
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    trajectory.to_csv(csv)
    trajectory.to_json(meta_path)
    if args.parquet:
        trajectory.to_parquet(out / f"{backend.name}.parquet")
    ev = trajectory.meta["events"]
    print(
        f"{backend.name}: {len(trajectory)} samples, t = {ev['deployment']['t']:.3f} … "
        f"{ev['stop']['t']:.3f} s, wall {trajectory.meta['wall_time']:.3f} s → {csv}"
    )
    if "design_altitude" in ev:
        d = ev["design_altitude"]
        print(f"  1000 m crossing at t = {d['t']:.3f} s, v_b = {d['v_b']:.3f} m/s")
    if "peak_tension" in ev:
        pk = ev["peak_tension"]
        print(f"  peak riser tension {pk['tension']:.1f} N at t = {pk['t']:.3f} s")
    print(f"  stop at x_b = {ev['stop']['x_b']:.2f} m, v_b = {ev['stop']['v_b']:.3f} m/s")
    for w in trajectory.meta["warnings"]:
        print(f"  warning: {w}")
    return EXIT_OK


def cmd_backends(args) -> int:
    from .backends import REGISTRY

    width = max(len(n) for n in REGISTRY)
    for name, cls in REGISTRY.items():
        caps = cls.capabilities.names() or ["trajectory only"]
        print(f"{name:<{width}}  {cls.description}")
        print(
            f"{'':<{width}}  capabilities: {', '.join(caps)}; apparent mass: "
            f"{cls.capabilities.apparent_mass}; integrator: {cls.integrator}"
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
