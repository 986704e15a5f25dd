"""What a new user meets: the compiled cache across installs, the first report's index of
design loads, and the messages of issue 30's smaller items."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "crosscheck"

# ----------------------------------------------------------------------------- the cache

#: one small cached kernel, called in a fresh process: where the cache is, and whether the
#: kernel was compiled (a miss) or loaded (a hit)
_PROBE = """
import json
import crosscheck
from crosscheck import _numba_cache
from crosscheck.physics.atmosphere import isa_density

isa_density(1000.0)
stats = isa_density.stats
print(json.dumps({
    "package": crosscheck.__file__,
    "cache": str(_numba_cache.cache_directory()),
    "hits": sum(stats.cache_hits.values()),
    "misses": sum(stats.cache_misses.values()),
}))
"""


def _probe(copy: Path, cache_home: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(cache_home), PYTHONPATH=str(copy))
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], cwd=copy, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _cache_files(cache_home: Path) -> dict[str, int]:
    return {
        str(p.relative_to(cache_home)): p.stat().st_mtime_ns
        for p in cache_home.rglob("*")
        if p.suffix in (".nbi", ".nbc")
    }


def test_two_installs_of_the_same_source_share_the_compiled_kernels(tmp_path):
    """A reinstall (or the checkout beside the installed package) is another copy of the
    same source in another directory: both find the one cache in the user's cache directory,
    and the second process loads what the first compiled, writing nothing new."""
    copies = [tmp_path / name for name in ("site-packages", "checkout")]
    for copy in copies:
        shutil.copytree(PACKAGE, copy / "crosscheck", ignore=shutil.ignore_patterns("__pycache__"))
    home = tmp_path / "cache"
    first = _probe(copies[0], home)
    after_first = _cache_files(home)
    second = _probe(copies[1], home)
    assert Path(first["package"]).is_relative_to(copies[0])
    assert Path(second["package"]).is_relative_to(copies[1])
    assert first["cache"] == second["cache"]
    assert Path(first["cache"]).is_relative_to(home / "crosscheck")
    assert first["misses"] >= 1  # compiled into the fresh cache
    assert second["misses"] == 0 and second["hits"] >= 1
    assert after_first and _cache_files(home) == after_first  # nothing written again


def test_numba_cache_dir_still_wins(tmp_path, monkeypatch):
    from crosscheck import _numba_cache

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home"))
    digest = _numba_cache.source_digest()
    assert _numba_cache.cache_directory() == tmp_path / "numba" / f"crosscheck-{digest}"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert _numba_cache.cache_directory() == tmp_path / "home" / "crosscheck" / f"numba-{digest}"


def test_kernels_are_filed_by_their_place_in_the_package(tmp_path):
    from crosscheck import _numba_cache

    root = tmp_path / "cache"
    module = _numba_cache.PACKAGE / "physics" / "atmosphere.py"
    assert _numba_cache.kernel_directory(module, root) == root / "crosscheck" / "physics"
    generated = root / "symbolic-rigid-still.py"
    assert _numba_cache.kernel_directory(generated, root) == root / "generated"
    assert _numba_cache.kernel_directory(tmp_path / "elsewhere.py", root) is None


def test_symbolic_writes_its_module_into_the_same_cache():
    from crosscheck import _numba_cache
    from crosscheck.backends import symbolic_model

    path = symbolic_model._cache_file(False, False, "1.0")
    assert path.parent == _numba_cache.cache_directory()
    assert _numba_cache.kernel_directory(path.with_suffix(".py"), path.parent) is not None
