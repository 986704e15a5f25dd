"""
A Monte Carlo design load with ``--until``
==========================================

The opening load of the paper's flight with a realistic opening
(``models/zhu_liu_2009_opening.toml``: an elastic riser that snatches taut, then the
canopy's inflation) when the drag area and the riser's stiffness scatter from one unit to
the next.  ``crosscheck sweep --method montecarlo`` draws the parameters from the given
distributions and runs a descent for each draw; ``--until OUTPUT:PERCENTILE:HALFWIDTH``
stops drawing once that percentile's 95 % interval (from order statistics, free of any
assumed distribution) is narrow enough.  ``statistics.csv`` holds each output's mean,
standard deviation and percentiles with their intervals, ``results.csv`` every draw.

With ``CROSSCHECK_EXAMPLES_QUICK=1`` the descents stop at 1400 m (the opening is over by
then), at most 60 draws are made, and the percentile is the 90th (a 99th needs some 370
draws before its interval has an upper bound).  Without it: the 99th percentile to ±2 %,
at most 4000 draws.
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
out = Path(tempfile.mkdtemp(prefix="crosscheck-montecarlo-"))
PERCENTILE = 90 if QUICK else 99

command = [
    "sweep",
    str(MODELS / "zhu_liu_2009_opening.toml"),
    "--method", "montecarlo",
    "--vary", "parachute.reference_area=truncnormal(0.062,0.002,0)",
    "--vary", "riser.stiffness=lognormal(5e4,0.2)",
    "--until", f"opening_load:{PERCENTILE}:2%",
    "--metrics", "opening_load,snatch_load",
    "--out", str(out),
    "--no-plots",
]  # fmt: skip
if QUICK:
    command += ["--set", "simulation.stop_altitude=1400", "--workers", "1"]
    command += ["--samples", "60", "--batch", "20"]
else:
    command += ["--samples", "4000"]
# the command line a user types, run in a process of its own (its workers are processes too)
print("$ crosscheck", shlex.join(c.replace(f"{MODELS.parent}/", "") for c in command))
done = subprocess.run(
    [sys.executable, "-m", "crosscheck.cli", *command], capture_output=True, text=True
)
print(done.stdout)
assert done.returncode == 0, done.stderr

# %%
# The design load
# ---------------
# The percentile of the opening load with its 95 % interval, read from ``statistics.csv``.

statistics = pd.read_csv(out / "statistics.csv")
load = statistics[statistics["output"] == "opening_load"].set_index("statistic")
row = load.loc[f"p{PERCENTILE:g}"]
print(
    f"opening load, {PERCENTILE}th percentile: {row['estimate']:.1f} N, 95 % interval "
    f"[{row['lower']:.1f}, {row['upper']:.1f}] N from {int(row['n'])} draws"
)
print(load[["estimate", "lower", "upper", "half_width", "method", "n"]].to_string())

# %%
# The draws
# ---------
# The opening load of every draw against the drag area, and its distribution with the
# percentile and its interval.

results = pd.read_csv(out / "results.csv")
draws = results[(results["role"] == "sample") & (results["status"] == "ok")]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
points = ax1.scatter(
    draws["parachute.reference_area"], draws["opening_load"], c=draws["riser.stiffness"], s=12
)
fig.colorbar(points, ax=ax1, label="riser stiffness [N/m]")
ax1.set(xlabel="parachute drag area S_p [m²]", ylabel="opening load [N]")
ax2.hist(draws["opening_load"], bins=20, color="0.7")
ax2.axvline(row["estimate"], color="C3", label=f"p{PERCENTILE:g}")
ax2.axvspan(row["lower"], row["upper"], color="C3", alpha=0.2, label="95 % interval")
ax2.set(xlabel="opening load [N]", ylabel="draws")
ax2.legend()
plt.show()
