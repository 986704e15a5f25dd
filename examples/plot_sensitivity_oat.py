"""
A one-at-a-time sensitivity study, read back with pandas
========================================================

Which of three parachute and riser parameters moves the paper case's peak riser tension and
its landing point?  ``crosscheck sweep --method oat`` runs the nominal case and each
parameter at the ends of its band (±10 % here) with the others at their nominal values, and
writes ``results.csv`` (one row per case: the parameters, the metrics, the status) and
``indices.csv`` (per parameter and metric: the values at the low and high ends and the
swing, high − low).  The command is run here as it is typed on the command line (in a process of its
own), into a temporary directory; the tables are read back with pandas.
``--method morris`` (elementary effects over the whole box) and ``--method sobol`` (variance
shares) write the same ``indices.csv`` with their own columns.

With ``CROSSCHECK_EXAMPLES_QUICK=1`` the descents stop at 1300 m, one worker process runs
them, and the metrics are the peak tension and the range over the descent (the design speed
at 1000 m and the landing point need the whole descent).
"""

import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

QUICK = os.environ.get("CROSSCHECK_EXAMPLES_QUICK") == "1"
# the checkout's models/ (sphinx-gallery runs an example in its folder, without __file__)
HERE = Path(__file__).parent if "__file__" in globals() else Path.cwd()
MODELS = HERE.resolve().parent / "models"
out = Path(tempfile.mkdtemp(prefix="crosscheck-oat-"))

command = [
    "sweep",
    str(MODELS / "zhu_liu_2009.toml"),
    "--method", "oat",
    "--vary", "parachute.reference_area=±10%",
    "--vary", "parachute.tangential_coefficient=±10%",
    "--vary", "riser.length=±10%",
    "--out", str(out),
    "--no-plots",
]  # fmt: skip
if QUICK:
    command += ["--set", "simulation.stop_altitude=1300", "--workers", "1"]
    command += ["--metrics", "peak_tension,descent_range"]
else:
    command += ["--metrics", "peak_tension,v_design,landing_x"]
# the command line a user types, run in a process of its own (its workers are processes too)
print("$ crosscheck", shlex.join(c.replace(f"{MODELS.parent}/", "") for c in command))
done = subprocess.run(
    [sys.executable, "-m", "crosscheck.cli", *command], capture_output=True, text=True
)
print(done.stdout)
assert done.returncode == 0, done.stderr

# %%
# The cases
# ---------
# ``results.csv``: case 0 is the nominal one, then each parameter low and high.

results = pd.read_csv(out / "results.csv")
parameters = [c for c in results.columns if "." in c]
metrics = [c for c in ("peak_tension", "v_design", "landing_x", "descent_range") if c in results]
print(results[["case", *parameters, *metrics, "status"]].to_string(index=False))

# %%
# The indices
# -----------
# ``indices.csv``: each parameter's swing of each metric, the change from its low to its high
# end.  The drag area and the tangential coefficient enter the parachute's drag as a product
# and move the tension alike; the riser's length barely moves it.

indices = pd.read_csv(out / "indices.csv")
swing = indices.pivot_table(index="parameter", columns="metric", values="swing")
print(swing.to_string(float_format="{:.4g}".format))

fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.2), layout="constrained")
for ax, metric in zip(axes, metrics, strict=True):
    rows = indices[indices["metric"] == metric].set_index("parameter")
    unit = rows["index_unit"].iloc[0]
    ax.barh(rows.index, rows["swing"])
    ax.axvline(0, color="k", lw=0.8)
    ax.set(title=metric, xlabel=f"swing, high − low [{unit}]")
plt.show()
