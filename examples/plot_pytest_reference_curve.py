"""
A reference curve in your own pytest suite
==========================================

crosscheck's pytest plugin (installed with it) gives every test the fixture
``crosscheck_regression``: ``crosscheck_regression.check(trajectory, "name")`` compares a
run with its reference curve, stored beside the test module in a folder named after it
(``test_descent/<name>/<backend>.csv`` and ``.json``, the format of ``crosscheck regress``),
per channel and metric, on the overlap of the two curves in time.  The first run writes the
reference and fails, saying so (as pytest-regressions does: a run that wrote its reference
has checked nothing); ``pytest --crosscheck-update`` rewrites the references a run does not
match.  See :mod:`crosscheck.pytest_plugin`.

Here a user's test module is written into a temporary directory and pytest is run on it
as a user would run it: the first time (the reference is written), the second (it passes),
after a change of the parachute's drag area by 1 % (it fails, with the table of what moved),
and with ``--crosscheck-update`` (the reference is rewritten).

With ``CROSSCHECK_EXAMPLES_QUICK=1`` the descent stops at 1400 m (0.5 s after deployment);
without it, at the ground.
"""

import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

QUICK = os.environ.get("CROSSCHECK_EXAMPLES_QUICK") == "1"
# the checkout's models/ (sphinx-gallery runs an example in its folder, without __file__)
HERE = Path(__file__).parent if "__file__" in globals() else Path.cwd()
MODELS = HERE.resolve().parent / "models"
suite = Path(tempfile.mkdtemp(prefix="crosscheck-pytest-"))

# %%
# The user's test module
# ----------------------
# One test: the paper's case with ``lagrange``, checked against the reference ``paper_case``
# with tolerances of its own (a bare number is a ``max_abs`` tolerance in the channel's SI
# unit; ``position`` is the distance ``|r_b − r_b,ref|`` in m).  The drag area comes from the
# environment so that this example can change it.

test_module = textwrap.dedent(
    f"""
    import os

    import crosscheck

    AREA = float(os.environ.get("PARACHUTE_AREA", "0.062"))
    STOP = {1400.0 if QUICK else 0.0}


    def test_paper_case(crosscheck_regression):
        scenario = crosscheck.load_scenario({str(MODELS / "zhu_liu_2009.toml")!r})
        scenario = scenario.replace(**{{
            "parachute.reference_area": AREA,
            "simulation.stop_altitude": STOP,
        }})
        trajectory = crosscheck.run(scenario, "lagrange")
        crosscheck_regression.check(
            trajectory,
            "paper_case",
            tolerances={{
                "position": 0.01,
                "v_b": 1e-3,
                "tension": {{"max_abs": 0.1, "nrms": 1e-4}},
            }},
        )
    """
)
(suite / "test_descent.py").write_text(test_module)
print(test_module.replace(f"{MODELS.parent}/", ""))  # the path shown from the checkout


def pytest(*args, area=None):
    """Run pytest on the suite in a process of its own, as on the command line."""
    env = dict(os.environ)
    env.pop("PYTEST_ADDOPTS", None)
    if area is not None:
        env["PARACHUTE_AREA"] = str(area)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
        cwd=suite,
        env=env,
        capture_output=True,
        text=True,
    )
    print(f"$ pytest -q {' '.join(args)}  (exit status {done.returncode})")
    print(done.stdout.replace(f"{suite}/", ""))
    return done.returncode


# %%
# The first run writes the reference
# ----------------------------------

first = pytest()

# %%
# The second run compares with it and passes
# ------------------------------------------

second = pytest()

# %%
# A changed curve fails
# ---------------------
# The drag area 1 % larger: the table names each channel and metric, its value against the
# tolerance, and when the difference was largest; the notes say that the scenario is not the
# one the reference was written from.

changed = pytest(area=0.062 * 1.01)

# %%
# The change is meant: rewrite the reference
# ------------------------------------------
# ``--crosscheck-update`` rewrites the references that the run does not match, and fails the
# test once more, listing what changed; from the next run on the new curve is the reference.

updated = pytest("--crosscheck-update", area=0.062 * 1.01)

# %%
# The stored reference
# --------------------
# ``test_descent/paper_case/lagrange.csv``: ``t`` and the channels the tolerances name.

reference = pd.read_csv(suite / "test_descent" / "paper_case" / "lagrange.csv")
print(reference.head().to_string(index=False))
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
ax1.plot(reference["t"], reference["v_b"])
ax1.set(xlabel="t [s]", ylabel="v_b [m/s]", title="reference: speed of B")
ax2.plot(reference["t"], reference["tension"])
ax2.set(xlabel="t [s]", ylabel="T [N]", title="reference: riser tension")
plt.show()
