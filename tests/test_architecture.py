"""Contracts on the code's shape: the physics core imports no outer layer and does no I/O,
and the registry's backends honour the interface."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from crosscheck.backends import REGISTRY, Backend, Capability

PHYSICS = Path(__file__).resolve().parents[1] / "crosscheck" / "physics"
FORBIDDEN_MODULES = {
    "matplotlib",
    "pandas",
    "pathlib",
    "os",
    "io",
    "json",
    "tomllib",
    "csv",
    "exudyn",
    "pymunk",
    "sympy",
}


@pytest.mark.parametrize("path", sorted(PHYSICS.glob("*.py")), ids=lambda p: p.name)
def test_physics_core_imports_no_outer_layer_and_does_no_io(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level >= 2:  # ..something: outside crosscheck.physics
                assert mod in ("scenario", "errors", "integrate"), f"{path.name}: crosscheck.{mod}"
            assert mod.split(".")[0] not in FORBIDDEN_MODULES, f"{path.name}: {mod}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                assert alias.name.split(".")[0] not in FORBIDDEN_MODULES, alias.name
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in {"open", "print"}, f"{path.name} calls {node.func.id}"


#: the coefficients of the loads, the apparent mass, the atmosphere, inflation and wind:
#: only crosscheck/physics/ turns them into forces, so no backend may read them
PHYSICS_ONLY = {
    "SP", "CTP", "CNP_PER_DEG", "CP_OFFSET", "K11", "K22", "K66", "AM_WEIGHT", "SB", "DB",
    "CDB", "CLB_PER_RAD", "CMB_PER_RAD", "ATMOSPHERE", "DENSITY", "S0", "AREA_EXPONENT",
    "WIND_SPEED", "WIND_REF_ALTITUDE", "WIND_EXPONENT", "GUST_START", "GUST_DURATION",
    "GUST_AX", "GUST_AY", "WIND_TABLE", "WIND_TABLE_N",
}  # fmt: skip


@pytest.mark.parametrize(
    "path",
    sorted((PHYSICS.parent / "backends").rglob("*.py")),
    ids=lambda p: str(p.relative_to(PHYSICS.parent / "backends")),
)
def test_no_backend_writes_a_formula_of_the_physics_itself(path):
    """A backend reads the masses and lengths it builds its bodies from, never a load,
    apparent-mass, atmosphere, inflation or wind coefficient: those formulas have one home."""
    tree = ast.parse(path.read_text())
    used = {
        node.attr
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id == "P"
    }
    assert not used & PHYSICS_ONLY, f"{path.name} reads {sorted(used & PHYSICS_ONLY)}"


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_backend_declares_the_interface(name):
    cls = REGISTRY[name]
    assert issubclass(cls, Backend) and cls.name == name
    assert isinstance(cls.capabilities, Capability)
    assert cls.description and cls.integrator
    assert dataclasses.is_dataclass(cls.Settings)
    settings = cls.Settings()  # every setting has a documented default
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(settings, dataclasses.fields(settings)[0].name, 0)
    # exact and approximate apparent mass exclude each other
    assert not (
        Capability.APPARENT_MASS_EXACT in cls.capabilities
        and Capability.APPARENT_MASS_APPROXIMATE in cls.capabilities
    )


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_backend_rejects_unknown_settings(name, paper):
    from crosscheck.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=f"solver.{name}.no_such_setting"):
        REGISTRY[name]().settings_for(paper, no_such_setting=1)


def test_importing_the_registry_loads_no_heavy_engine():
    import subprocess
    import sys

    code = (
        "import sys, crosscheck.backends, crosscheck.cli; "
        "print(','.join(m for m in ('exudyn', 'pymunk', 'sympy', 'matplotlib') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == ""


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_backend_settings_follow_the_contract(name):
    """Settings subclass BackendSettings; step_field names a field; drift backends declare
    max_drift; every limit is a default from crosscheck.tolerances."""
    from crosscheck.backends.base import BackendSettings

    cls = REGISTRY[name]
    assert issubclass(cls.Settings, BackendSettings)
    names = {f.name for f in dataclasses.fields(cls.Settings)}
    assert cls.Settings.step_field is None or cls.Settings.step_field in names
    assert "max_energy_residual" in names
    if Capability.CONSTRAINT_DRIFT in cls.capabilities:
        assert "max_drift" in names
    assert cls.Settings().validate() is None  # the documented defaults are valid


def test_the_tolerance_tables_cover_the_registry_exactly():
    from crosscheck import tolerances as T

    for table in (T.VERIFICATION, T.AGREEMENT, T.ENERGY_RESIDUAL_LIMIT, T.EXTENSION_VERIFICATION):
        assert set(table) == set(REGISTRY)


def test_no_subpackage_imports_the_command_line():
    root = PHYSICS.parent
    for path in root.rglob("*.py"):
        if path.name == "cli.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert not (node.module or "").endswith("cli"), f"{path} imports the CLI"


def test_the_readme_python_example_runs_and_its_names_exist(monkeypatch, capsys):
    """README's "Python API" block runs as printed, and every ``crosscheck.NAME`` the README
    mentions is there (an example that has drifted from the code is a defect)."""
    import re

    import crosscheck

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(root)
    exec(compile(code, "README.md", "exec"), {})
    printed = float(capsys.readouterr().out.strip())
    assert 0 < printed < 1e-6  # newton against lagrange on the paper's case, m
    for name, call in set(re.findall(r"`crosscheck\.([A-Za-z_]\w*)(\(?)", text)):
        assert hasattr(crosscheck, name), f"README names crosscheck.{name}, which is not there"
        if call:
            assert callable(getattr(crosscheck, name)), f"README calls crosscheck.{name}()"


def test_the_test_order_names_every_test_file_once():
    """conftest's longest-first order lists each test file exactly once, so that a renamed or
    new file is not silently run last (and a stale name is not kept)."""
    from .conftest import LONGEST_FIRST

    files = sorted(p.name for p in Path(__file__).parent.glob("test_*.py"))
    assert sorted(LONGEST_FIRST) == files
