"""Start-up that matches the command: what a small command imports, checked in a fresh process.

``crosscheck --version``, ``--help``, ``backends`` and ``errata --help`` import neither numba
nor pandas nor scipy; ``import crosscheck`` imports none of them either, and the public API
still works (each name imported on first use).  No timing here: the times are the business
of ``benchmarks/cold_start.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.conftest import ROOT, VERIFICATION

HEAVY = ("numba", "pandas", "scipy")

#: runs the command line's main() on the arguments in argv[1] (JSON), then prints, as its
#: last line, the heavy modules that were imported
PROBE = """
import json, sys
from crosscheck.cli import main
try:
    main(json.loads(sys.argv[1]))
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)))
"""


def heavy_imports(args: list[str]) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY), json.dumps(args)],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("args", [["--version"], ["--help"], ["errata", "--help"]])
def test_a_small_command_imports_neither_numba_nor_pandas_nor_scipy(args):
    assert heavy_imports(args) == []


def test_backends_lists_the_registry_without_importing_it():
    """The first ``backends`` of a version of the source reads the registry (and keeps what
    it lists); every later one reads that alone."""
    heavy_imports(["backends"])  # the first of this source, maybe
    assert heavy_imports(["backends"]) == []


def test_the_catalog_of_backends_is_the_registry(tmp_path, monkeypatch, capsys):
    from crosscheck import _numba_cache, cli
    from crosscheck.backends import REGISTRY

    monkeypatch.setattr(_numba_cache, "cache_directory", lambda digest=None: tmp_path)
    fresh = cli.backend_catalog()  # from the registry
    assert (tmp_path / "backends.pickle").is_file()
    assert cli.backend_catalog() == fresh  # from the file
    assert [row["name"] for row in fresh] == list(REGISTRY)
    for row in fresh:
        cls = REGISTRY[row["name"]]
        assert row["description"] == cls.description
        assert row["integrator"] == cls.integrator
        assert row["apparent_mass"] == cls.capabilities.apparent_mass
        assert row["capabilities"].split(", ") == (cls.capabilities.names() or ["trajectory only"])
    # a damaged file is read again from the registry, not trusted
    _numba_cache.store_derived(tmp_path / "backends.pickle", [{"name": "bogus"}])
    assert cli.backend_catalog() == fresh
    assert cli.main(["backends"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in REGISTRY)


def test_each_lazy_command_shows_its_own_modules_help_line():
    """``crosscheck --help`` shows the help lines of :data:`crosscheck.cli.EXTENSIONS`
    without importing the modules: each must be the line the module gives its parser."""
    from crosscheck import cli

    for name, (module, line) in cli.EXTENSIONS.items():
        parser = cli.build_parser(name)
        sub = next(a for a in parser._actions if a.dest == "command")
        (own,) = [a.help for a in sub._choices_actions if a.dest == name]
        assert own == line, (module, own)
        assert sub.choices[name].get_default("handler") is not None


def test_import_crosscheck_is_light_and_the_api_still_works():
    code = f"""
import sys, crosscheck
heavy = sorted(m for m in {HEAVY!r} if m in sys.modules)
assert heavy == [], heavy
assert set(crosscheck.__all__) <= set(dir(crosscheck))
for name in crosscheck.__all__:
    getattr(crosscheck, name)
assert issubclass(crosscheck.ScenarioError, crosscheck.CrosscheckError)
scenario = crosscheck.load_scenario({str(VERIFICATION / "steady_descent.toml")!r})
trajectory = crosscheck.run(scenario, "point-mass")
assert isinstance(trajectory, crosscheck.Trajectory) and len(trajectory) > 10
from numba.core import config
from crosscheck import _numba_cache
assert config.CACHE_DIR == str(_numba_cache.cache_directory()), config.CACHE_DIR
import crosscheck.compare
assert callable(crosscheck.compare) and not isinstance(crosscheck.compare, type(sys))
print("ok")
"""
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_the_first_kernel_module_points_numbas_cache_at_the_source_digests_directory():
    """configure() runs when the first module that defines a kernel is imported, before it
    defines one: not at ``import crosscheck``."""
    code = """
import crosscheck, sys
assert "numba" not in sys.modules
import crosscheck.physics.loads as loads
from numba.core import config
from crosscheck import _numba_cache
assert config.CACHE_DIR == str(_numba_cache.cache_directory()), config.CACHE_DIR
assert loads.drag_area._cache._cache_path.startswith(config.CACHE_DIR)  # set before it
print("ok")
"""
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
