"""pytest's start-up with and without the crosscheck plugin (a script, not a test).

``python -m pytest --co -q`` on an empty test directory, the plugin loaded from its entry
point or disabled with ``-p no:crosscheck``, alternated ``--repeat`` times so that the two
see the same load on a shared machine; prints the median and the fastest of each and their
ratio, and the time of importing the plugin module alone (pytest already imported).

    python benchmarks/plugin_startup.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time


def once(directory: str, *extra: str) -> float:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "pytest", "--co", "-q", "-p", "no:cacheprovider", *extra],
        cwd=directory,
        check=False,
        capture_output=True,
    )
    return time.perf_counter() - start


def import_time() -> float:
    code = (
        "import time, pytest; t = time.perf_counter(); import crosscheck.pytest_plugin; "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as empty:
        once(empty)  # warm the file cache
        runs: dict[str, list[float]] = {"with": [], "without": []}
        for _ in range(args.repeat):
            runs["with"].append(once(empty))
            runs["without"].append(once(empty, "-p", "no:crosscheck"))
    for key, times in runs.items():
        print(
            f"{key:>7} the plugin: median {statistics.median(times):.3f} s, "
            f"fastest {min(times):.3f} s"
        )
    med = statistics.median(runs["with"]) / statistics.median(runs["without"])
    fast = min(runs["with"]) / min(runs["without"])
    print(f"ratio with/without: {med:.3f} (medians), {fast:.3f} (fastest)")
    imports = sorted(import_time() for _ in range(5))
    print(f"import crosscheck.pytest_plugin (pytest loaded): {1e3 * imports[2]:.1f} ms (median)")


if __name__ == "__main__":
    main()
