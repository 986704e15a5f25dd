"""The files a user and a packager expect: LICENSE, CITATION.cff, the project's metadata in
pyproject.toml, and the wheel that ships ``py.typed`` and the pytest plugin's entry point."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml  # PyYAML, installed with dask

from .conftest import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
PROJECT = PYPROJECT["project"]

#: the MIT licence's operative sentences (https://opensource.org/license/mit)
MIT_SENTENCES = (
    "Permission is hereby granted, free of charge, to any person obtaining a copy of this "
    'software and associated documentation files (the "Software"), to deal in the Software '
    "without restriction, including without limitation the rights to use, copy, modify, "
    "merge, publish, distribute, sublicense, and/or sell copies of the Software, and to "
    "permit persons to whom the Software is furnished to do so, subject to the following "
    "conditions:",
    "The above copyright notice and this permission notice shall be included in all copies "
    "or substantial portions of the Software.",
    'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED,',
)


def _words(text: str) -> str:
    return " ".join(text.split())


def test_the_license_file_is_the_mit_text_that_pyproject_declares():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.splitlines()[0] == "MIT License"
    assert re.search(r"^Copyright \(c\) 2026 crosscheck contributors$", text, re.M)
    for sentence in MIT_SENTENCES:
        assert _words(sentence) in _words(text)
    assert PROJECT["license"] == "MIT"
    assert PROJECT["license-files"] == ["LICENSE"]


def test_citation_cff_parses_and_cites_the_toolkit_and_the_seed_paper():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    for key in ("message", "title", "authors"):  # CFF 1.2.0's required keys
        assert cff[key], key
    assert cff["type"] == "software" and cff["version"] == PROJECT["version"]
    assert cff["license"] == PROJECT["license"]
    assert cff["repository-code"] == PROJECT["urls"]["Repository"]
    (paper,) = [r for r in cff["references"] if r["type"] == "article"]
    assert paper["title"] == (
        "Dynamic model of parachute-projectile systems based on Lagrange mechanics"
    )
    assert [(a["family-names"], a["given-names"]) for a in paper["authors"]] == [
        ("Zhu", "Yong"),
        ("Liu", "Li"),
    ]
    assert paper["journal"] == "Acta Aeronautica et Astronautica Sinica"
    assert (paper["year"], paper["volume"], paper["issue"]) == (2009, 30, "7")
    assert (paper["start"], paper["end"]) == (1208, 1213)
    # the citation the project's model document gives
    model = _words((ROOT / "docs" / "model.md").read_text(encoding="utf-8"))
    assert f'"{paper["title"]}"' in model and "30(7), 2009, pp. 1208–1213" in model


def test_the_project_urls_and_the_plugin_entry_point():
    urls = PROJECT["urls"]
    assert set(urls) == {"Homepage", "Documentation", "Repository", "Issues"}
    assert all(u.startswith("https://") and "crosscheck" in u for u in urls.values())
    assert PROJECT["entry-points"]["pytest11"] == {"crosscheck": "crosscheck.pytest_plugin"}
    assert (ROOT / "crosscheck" / "py.typed").is_file()


def test_the_wheel_ships_py_typed_the_license_and_the_entry_points(tmp_path):
    uv = Path(sys.executable).with_name("uv")
    uv = str(uv) if uv.exists() else shutil.which("uv")
    if uv is None:
        pytest.skip("uv is not installed (README's set-up installs it)")
    built = subprocess.run(
        [uv, "build", "--wheel", "--offline", "--out-dir", str(tmp_path), str(ROOT)],
        capture_output=True,
        text=True,
    )
    if built.returncode and "offline" in built.stderr.lower():
        pytest.skip("uv_build is not in uv's cache and the network is off")
    assert built.returncode == 0, built.stderr
    (wheel,) = tmp_path.glob("crosscheck-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        entry_points = z.read(f"{info}/entry_points.txt").decode()
        metadata = z.read(f"{info}/METADATA").decode()
    assert {"crosscheck/py.typed", "crosscheck/pytest_plugin.py"} <= names
    assert f"{info}/licenses/LICENSE" in names
    assert "[pytest11]\ncrosscheck = crosscheck.pytest_plugin" in entry_points
    assert "License-Expression: MIT" in metadata
    assert "Project-URL: Repository, https://github.com/crosscheck-dev/crosscheck" in metadata
