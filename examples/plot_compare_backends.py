"""
The paper's case on two backends
================================

The seed paper's case (``models/zhu_liu_2009.toml``: a 155 mm projectile slowed by a drogue
parachute, deployed at 61 s) run through the Python API with two independent formulations:
``lagrange`` (the paper's 5-DOF Lagrange equations, derived again) and ``newton``
(Newton–Euler with the riser tension as an explicit unknown).  :func:`crosscheck.compare`
gives their differences channel by channel on the common output grid; the declared agreement
of ``newton`` with ``lagrange`` is :data:`crosscheck.tolerances.AGREEMENT` (1e-4 m in
position, 1e-4 of the peak tension).

With ``CROSSCHECK_EXAMPLES_QUICK=1`` the descent stops at 1300 m (about 2.5 s after
deployment, through the opening transient) instead of the ground.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import crosscheck
from crosscheck.tolerances import AGREEMENT

QUICK = os.environ.get("CROSSCHECK_EXAMPLES_QUICK") == "1"
# the checkout's models/ (sphinx-gallery runs an example in its folder, without __file__)
HERE = Path(__file__).parent if "__file__" in globals() else Path.cwd()
MODELS = HERE.resolve().parent / "models"

scenario = crosscheck.load_scenario(MODELS / "zhu_liu_2009.toml")
if QUICK:
    scenario = scenario.replace(**{"simulation.stop_altitude": 1300.0})

reference = crosscheck.run(scenario, "lagrange")
other = crosscheck.run(scenario, "newton")
print(reference, other)

# %%
# The two trajectories
# --------------------
# The projectile's path in the vertical plane of fire and the riser tension.  The curves lie
# on each other: the differences are shown on the right, on a log scale.

fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained")
for tr, style in ((reference, "-"), (other, "--")):
    axes[0].plot(tr["x_b"] / 1e3, tr["y_b"], style, label=tr.backend)
    axes[1].plot(tr["t"], tr["tension"], style, label=tr.backend)
axes[0].set(xlabel="downrange x_b [km]", ylabel="altitude y_b [m]", title="path of B")
axes[0].locator_params(axis="x", nbins=4)
axes[1].set(xlabel="t [s]", ylabel="T [N]", title="riser tension")
axes[1].set_xlim(reference["t"][0], reference["t"][0] + min(3.0, np.ptp(reference["t"])))
t = reference["t"][:-1]  # the grid both share (each backend's exact stop row left out)
dr = np.hypot(
    np.interp(t, other["t"], other["x_b"]) - reference["x_b"][:-1],
    np.interp(t, other["t"], other["y_b"]) - reference["y_b"][:-1],
)
axes[2].semilogy(t, np.maximum(dr, 1e-16))
axes[2].set(xlabel="t [s]", ylabel="|Δr_b| [m]", title="newton − lagrange")
for ax in axes[:2]:
    ax.legend()
plt.show()

# %%
# The compare table
# -----------------
# One row per channel: the largest and the RMS difference, the RMS normalised by the
# reference's range, Theil's inequality coefficient, and the time of the worst difference.

comparison = crosscheck.compare(other, reference)
table = comparison.to_frame().set_index("channel")
print(table[["max_abs", "rms", "nrms", "theil", "t_worst"]].to_string(float_format="{:.3g}".format))

# %%
# Against the declared agreement: the position difference and the tension's, relative to its
# peak.

tier = AGREEMENT[other.backend]
position = comparison.metric("position", "max_abs")
tension = comparison.metric("tension", "max_abs") / np.max(np.abs(reference["tension"]))
print(f"position: max |Δr_b| = {position:.3g} m (declared {tier['position_m']:g} m)")
print(f"tension:  max |ΔT| / max T = {tension:.3g} (declared {tier['tension_rel_peak']:g})")
