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
    "GUST_AX", "GUST_AY", "WIND_TABLE", "WIND_TABLE_N", "GUST_AZ", "WIND_DIRECTION",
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


# ----------------------------------------------------------------------------- one home per formula
PACKAGE = PHYSICS.parent
OUTSIDE_PHYSICS = sorted(p for p in PACKAGE.rglob("*.py") if PHYSICS not in p.parents)
#: the scenario's names of the coefficients that PHYSICS_ONLY packs: a product with one of them
#: outside crosscheck/physics/ is a load or an area written again
COEFFICIENT_FIELDS = {
    "tangential_coefficient", "normal_force_slope_per_deg", "drag_coefficient",
    "lift_slope_per_rad", "moment_slope_per_rad", "k11", "k22", "k66",
}  # fmt: skip
#: what stands for a density in a formula
DENSITY_NAMES = {"rho", "density", "isa_density", "constant_density"}


def _name(node: ast.AST) -> str | None:
    """The name a node ends with: ``x`` for ``x``, ``b`` for ``a.b``, ``f`` for ``f(...)``."""
    if isinstance(node, ast.Call):
        return _name(node.func)
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _factors(node: ast.AST) -> list[ast.AST]:
    """The factors of a product a·b·c… (the node itself when it is no product)."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        return _factors(node.left) + _factors(node.right)
    return [node]


def formula_copies(source: str) -> list[str]:
    """The physics formulas ``source`` writes itself instead of calling crosscheck.physics:
    a read of a PHYSICS_ONLY coefficient of the packed parameters (``P.CTP``: loads, apparent
    mass, atmosphere, inflation, wind), a product with a scenario coefficient, the reduced
    mass a·b/(a + b), the canopy diameter √(4S/π), and ½ρ·… (a dynamic pressure, a drag, a
    terminal speed).  One line per finding, ``line N: what``."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        line = getattr(node, "lineno", 0)
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in ("P", "params")
            and node.attr in PHYSICS_ONLY
        ):
            found.add((line, f"reads P.{node.attr}"))
        if not isinstance(node, ast.BinOp):
            continue
        if isinstance(node.op, ast.Div) and all(
            isinstance(side, ast.BinOp) for side in (node.left, node.right)
        ):
            num, den = node.left, node.right
            if isinstance(num.op, ast.Mult) and isinstance(den.op, ast.Add):
                pair = lambda b: sorted(ast.dump(x) for x in (b.left, b.right))  # noqa: E731
                if pair(num) == pair(den):
                    found.add((line, "the reduced mass a·b/(a + b)"))
        if isinstance(node.op, ast.Mult):
            factors = _factors(node)
            names = {_name(f) for f in factors}
            if any(isinstance(f, ast.Constant) and f.value == 0.5 for f in factors) and (
                names & DENSITY_NAMES
            ):
                found.add((line, "½ρ·… (a dynamic pressure or a drag)"))
            if names & COEFFICIENT_FIELDS:
                found.add((line, f"a product with {sorted(names & COEFFICIENT_FIELDS)}"))
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and _name(node.func) == "sqrt" and node.args:
            inside = list(ast.walk(node.args[0]))
            if any(_name(n) == "pi" for n in inside) and any(
                isinstance(n, ast.Constant) and n.value == 4 for n in inside
            ):
                found.add((node.lineno, "the canopy diameter √(4S/π)"))
    return [f"line {line}: {what}" for line, what in sorted(found)]


@pytest.mark.parametrize(
    "path", OUTSIDE_PHYSICS, ids=lambda p: str(p.relative_to(PACKAGE)).replace("/", ".")
)
def test_no_module_outside_the_physics_writes_a_physics_formula(path):
    """Every module but crosscheck/physics/ (the backends, the report, events, verification,
    the summary, the sweep) calls the physics for its loads, areas, reduced mass, diameter
    and terminal speed: a formula has one home, so no copy lags behind a change of it."""
    assert formula_copies(path.read_text()) == [], path.name


@pytest.mark.parametrize(
    ("copy", "what"),
    [
        ("mu = p[P.MP] * p[P.MB] / (p[P.MP] + p[P.MB])", "reduced mass"),
        ("mu = mb * mp / (mp + mb)", "reduced mass"),
        ("dp = math.sqrt(4.0 * area / math.pi)", "canopy diameter"),
        ("dp = np.sqrt(4 * s.parachute.reference_area / np.pi)", "canopy diameter"),
        ("q = 0.5 * rho * v**2 * S * C", "½ρ"),
        ("v = math.sqrt(w / (0.5 * density(h, p) * area))", "½ρ"),
        ("area = p[P.CTP] * p[P.SP] + p[P.CDB] * p[P.SB]", "reads P.CTP"),
        ("a11 = p[P.K11] * rho * volume", "reads P.K11"),
        ("cd_area = pr.drag_coefficient * pr.reference_area", "drag_coefficient"),
    ],
)
def test_the_formula_checker_flags_a_planted_copy(copy, what):
    """The checker of the test above finds each kind of copy planted in a module's source
    (so that the real tree passing it means something)."""
    source = f"import math\n\n\ndef f(p, s, rho, v, w, h, area):\n    {copy}\n    return 0\n"
    found = formula_copies(source)
    assert any(what in f and f.startswith("line 5:") for f in found), found


def test_the_formula_checker_leaves_numerics_alone():
    """Midpoints, norms, differences and interpolation are no physics formula."""
    source = (
        "c = 0.5 * (a + b)\nh = a * b / (a - b)\nr = math.sqrt(x * x + y * y)\n"
        "w = (y0 - level) / (y0 - y1)\nk = 0.5 * h * (p0 + p1)\nm = P.MP + P.MB\n"
    )
    assert formula_copies(source) == []


def test_each_formula_has_one_definition_in_the_physics():
    """Inside crosscheck/physics/ itself: the canopy diameter and the reduced mass are written
    once, and ½ρ·… twice, as the dynamic pressure ½ρ|u|² and the drag constant ½ρ·CdA of
    loads.py, which every load, drag and terminal speed calls."""
    where: dict[str, list[str]] = {}
    for path in sorted(PHYSICS.glob("*.py")):
        for finding in formula_copies(path.read_text()):
            what = finding.split(": ", 1)[1]
            if not what.startswith(("reads", "a product")):
                where.setdefault(what, []).append(path.name)
    assert where == {
        "the canopy diameter √(4S/π)": ["inflation.py"],
        "the reduced mass a·b/(a + b)": ["riser.py"],
        "½ρ·… (a dynamic pressure or a drag)": ["loads.py", "loads.py"],
    }


def test_every_exception_class_of_the_package_is_a_crosscheck_error():
    """Each error the package defines subclasses CrosscheckError (the command line's one
    catch, exit status by class): found by ast over every module, checked on the imported
    class."""
    import importlib
    import inspect

    from crosscheck.errors import CrosscheckError

    root = Path(__file__).resolve().parents[1]
    found = []
    for path in sorted((root / "crosscheck").rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        names = [
            n.name for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ClassDef)
        ]
        if not names:
            continue
        parts = list(path.relative_to(root).with_suffix("").parts)
        module = importlib.import_module(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
        for name in names:
            cls = getattr(module, name, None)
            # an interruption (report's Terminated, a KeyboardInterrupt) is no error
            if inspect.isclass(cls) and issubclass(cls, Exception):
                found.append(cls)
                assert issubclass(cls, CrosscheckError), f"{module.__name__}.{name}"
    assert len(found) >= 15  # the reader saw them: errors.py's own, and those of the modules
