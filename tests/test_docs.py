"""The documentation site (issue 31): it builds with warnings as errors (a broken reference
or a stale name fails), its API reference lists every public name, and its CLI reference is
the parsers' own.

The build runs on a copy of docs/ in a temporary directory (sphinx-gallery writes its pages
beside the sources), against the checkout's package and examples, as README's command does.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest

import crosscheck
import crosscheck.errors
import crosscheck.testing
from crosscheck.cli import EXTENSIONS

from .conftest import ROOT

pytest.importorskip("sphinx")


def _build(source, out, extra_page: str | None = None) -> subprocess.CompletedProcess:
    """Build a copy of docs/, with ``extra_page`` added to it.  The examples' pages are made
    without running them (``plot_gallery=0``): tests/test_examples.py runs each one and checks
    its result; README's command runs them into the pages."""
    docs = source / "docs"
    shutil.copytree(ROOT / "docs", docs, ignore=shutil.ignore_patterns("auto_examples", "sg_*"))
    if extra_page is not None:
        (docs / "broken.md").write_text(extra_page)
        index = docs / "index.md"
        index.write_text(
            index.read_text().replace("getting-started\n", "getting-started\nbroken\n")
        )
    env = {
        **os.environ,
        "CROSSCHECK_DOCS_ROOT": str(ROOT),
        "CROSSCHECK_EXAMPLES_QUICK": "1",
        "MPLBACKEND": "Agg",
    }
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html"]
    cmd += ["-D", "plot_gallery=0"]
    return subprocess.run(
        [*cmd, str(docs), str(out)], capture_output=True, text=True, env=env, timeout=900
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("docs")
    done = _build(tmp, tmp / "html")
    assert done.returncode == 0, done.stderr[-3000:]
    return tmp / "html"


def test_the_site_builds_with_warnings_as_errors(site):
    for page in ("index", "getting-started", "model", "api", "cli"):
        assert (site / f"{page}.html").exists(), page
    for page in ("own-scenario", "calibrate", "sensitivity", "montecarlo", "footprint"):
        assert (site / "howto" / f"{page}.html").exists(), page
    assert (site / "howto" / "regression.html").exists()
    assert (site / "howto" / "add-backend.html").exists()
    # the examples' gallery, a page per example
    for example in (ROOT / "examples").glob("plot_*.py"):
        assert (site / "auto_examples" / f"{example.stem}.html").exists(), example.name
    # the model page is docs/model.md, every section of it
    model = (site / "model.html").read_text()
    for section in ("§1 The system", "§10 Beyond the paper", "§12 Beyond the plane"):
        assert section in model, section


def test_the_api_reference_lists_every_public_name(site):
    api = (site / "api.html").read_text()
    for name in crosscheck.__all__:
        assert f'id="crosscheck.{name}"' in api, name
    for name in crosscheck.testing.__all__:
        assert f'id="crosscheck.testing.{name}"' in api, name
    # every error class, each scenario table
    for name in crosscheck.errors.__all__:
        if name[0].isupper() and name.endswith("Error"):
            assert re.search(rf'id="crosscheck\.(errors\.)?{name}"', api), name
    for table in ("Meta", "Flight", "Deployment", "Projectile", "Parachute", "Riser", "Wind"):
        assert f'id="crosscheck.scenario.{table}"' in api, table
    # numpydoc's sections, from the docstrings
    assert "Parameters" in api and "Returns" in api and "Raises" in api


def test_the_cli_reference_is_generated_from_every_parser(site):
    cli = (site / "cli.html").read_text()
    for command in ("run", "backends", "errata", *EXTENSIONS):
        assert f'<section id="crosscheck-{command}"' in cli, command
    # an option of an extension command, which only the full parser holds
    assert "--until" in cli and "--reference-curve" in cli


def test_the_backend_contract_page_is_the_modules_docstring(site):
    page = (site / "howto" / "add-backend.html").read_text()
    assert "_solve" in page and "Capability" in page and "REGISTRY" in page


def test_a_reference_to_a_name_that_does_not_exist_fails_the_build(tmp_path):
    page = "# Broken\n\nSee {py:func}`crosscheck.no_such_function`.\n"
    done = _build(tmp_path, tmp_path / "html", extra_page=page)
    assert done.returncode != 0
    assert "crosscheck.no_such_function" in done.stderr
