"""Studies of a spatial scenario: the landing outputs (``landing_z``, ``cross_range``,
``max_alpha_p``, ``max_alpha_b``, ``spin_at_stop``), the landing dispersion of a Monte Carlo
study (``dispersion.csv``, the footprint, its agreement across backends) on known answers and
with its intervals' coverage, ``--until cep50``, failures, bad input, and planar studies left
as they were.

The physics runs are the crosswind scenario stopped at 1300 m (point-mass where it can, newton
for the attitude), a dozen cases, on one module-wide process pool of one worker; the
statistics' known answers and coverage are synthetic (no physics run).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, optimize, stats

from crosscheck.backends import get_backend
from crosscheck.cli import main
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.spatial_metrics import cross_range, downrange, line_of_fire
from crosscheck.sweep import make_design, open_executor
from crosscheck.sweep.montecarlo.dispersion import (
    CEP_FRACTIONS,
    STATISTICS,
    chi2_2dof,
    describe_dispersion,
    dispersion_estimates,
    dispersion_rng,
    dispersion_table,
    landing_points,
)
from crosscheck.sweep.montecarlo.statistics import parse_until, stopping_point
from crosscheck.sweep.montecarlo.study import run_montecarlo
from crosscheck.sweep.outputs import (
    SPATIAL_METRICS,
    default_metrics,
    design_outputs,
    montecarlo_metrics,
)

from .conftest import MODELS, VERIFICATION

CROSSWIND = MODELS / "zhu_liu_2009_crosswind.toml"
SHORT = ["simulation.stop_altitude=1300", "simulation.output_step=0.1"]
WIND = ["wind.speed=normal(8,2)", "wind.direction_deg=normal(90,20)"]
VERTICAL = VERIFICATION / "no_apparent_mass.toml"


@pytest.fixture(scope="module")
def pool():
    with open_executor("processes", workers=1) as p:
        yield p


@pytest.fixture(scope="module")
def crosswind():
    return load_scenario(CROSSWIND, SHORT)


def _design(scenario, vary=WIND, samples=12, seed=1, **options):
    return make_design(scenario, vary, "montecarlo", samples, seed, **options)


# ----------------------------------------------------------------------------- outputs
def test_cross_range_is_positive_along_d_cross_y_to_the_right_of_the_line_of_fire():
    scenario = load_scenario(CROSSWIND, ["flight.azimuth_deg=30"])
    x0, z0, psi = line_of_fire(scenario)
    assert (x0, z0) == (0.0, 0.0) and psi == pytest.approx(math.radians(30))
    d = np.array([math.cos(psi), 0.0, math.sin(psi)])  # h(ψ), MODEL.md §11.1
    right = np.cross(d, [0.0, 1.0, 0.0])  # d̂ × ŷ: the right-hand side looking downrange
    point = 5.0 * d + 10.0 * right
    assert cross_range(point[0], point[2], scenario) == pytest.approx(10.0, abs=1e-12)
    assert downrange(point[0], point[2], scenario) == pytest.approx(5.0, abs=1e-12)
    # along +x, the right looking downrange is +z: cross_range = z
    plain = load_scenario(CROSSWIND)
    assert cross_range(3.0, -7.0, plain) == -7.0 and downrange(3.0, -7.0, plain) == 3.0
    # without [flight]: the line of fire through the given deployment point, along its azimuth
    spatial = ["simulation.model=spatial", "projectile.axial_inertia=0.03"]
    spatial += ["parachute.axial_inertia=0.002", "deployment.azimuth_deg=-90"]
    given = load_scenario(VERTICAL, [*spatial, "deployment.x=40", "deployment.z=5"])
    assert line_of_fire(given) == (40.0, 5.0, pytest.approx(math.radians(-90)))
    # d̂ = h(−90°) = −z, its right d̂ × ŷ = +x: 12 m beyond x = 40 is 12 m to the right
    assert cross_range(52.0, 9.0, given) == pytest.approx(12.0)
    assert cross_range(28.0, 9.0, given) == pytest.approx(-12.0)
    assert downrange(52.0, 9.0, given) == pytest.approx(-4.0)


def test_the_spatial_outputs_are_each_runs_own(crosswind):
    """From a newton and a point-mass run: the landing point is the run's stop, the crosswind
    (toward +z, across a line of fire along +x) drifts it to positive cross-range, the
    largest α_t are the columns' largest, and the spin at the stop is the spin at deployment
    (no load has a moment about the axis, MODEL.md §11.3)."""
    names = montecarlo_metrics(crosswind)
    assert set(SPATIAL_METRICS) <= set(names) and "peak_alpha_deg" not in names
    for backend in ("newton", "point-mass"):
        tr = get_backend(backend).run(crosswind)
        out = design_outputs(tr, crosswind, [*names, "peak_alpha_deg"])
        assert out["landing_x"] == tr["x_b"][-1] and out["landing_z"] == tr["z_b"][-1]
        assert out["cross_range"] == out["landing_z"] > 100.0  # m of drift by 1300 m
        if backend == "point-mass":  # no attitude
            assert all(math.isnan(out[k]) for k in ("max_alpha_p", "max_alpha_b", "spin_at_stop"))
            continue
        for body in ("p", "b"):
            assert out[f"max_alpha_{body}"] == math.degrees(np.max(tr[f"alpha_{body}"])) > 0
        assert out["max_alpha_b"] == out["peak_alpha_deg"]  # α_t ≥ 0: the same number
        spin = crosswind.projectile.spin_rate
        assert out["spin_at_stop"] == pytest.approx(spin, rel=1e-9)


def test_a_spatial_sweep_records_the_spatial_outputs(pool, crosswind, tmp_path):
    """An OAT sweep of the crosswind case (point-mass): its default outputs are the planar
    ones with the spatial ones after landing_x, each case's the run's own; a stronger
    crosswind drifts the landing further to the right of the line of fire."""
    from crosscheck.sweep import run_study

    names = default_metrics(crosswind)
    assert names == (
        "v_design", "peak_tension", "t_steady", "descent_range", "landing_x", *SPATIAL_METRICS,
    )  # fmt: skip
    design = make_design(crosswind, ["wind.speed=6,10"], "oat")
    study = run_study(
        crosswind, design, tmp_path, pool, backends=["point-mass"], progress=False, plots=False
    )
    res = pd.read_csv(tmp_path / "results.csv").set_index("case")
    assert set(SPATIAL_METRICS) <= set(res.columns) and (res["status"] == "ok").all()
    weak, strong = (res.index[res["wind.speed"] == v][0] for v in (6.0, 10.0))
    assert 0 < res.loc[weak, "cross_range"] < res.loc[strong, "cross_range"]
    varied = crosswind.replace(**design.overrides(strong))
    own = design_outputs(get_backend("point-mass").run(varied), varied, names)
    assert res.loc[strong, "landing_z"] == own["landing_z"]
    assert res.loc[strong, "cross_range"] == own["cross_range"]
    assert study.results["spin_at_stop"].isna().all()  # point-mass: no attitude


def test_a_planar_study_keeps_its_outputs_and_values(pool, tmp_path):
    """A planar scenario's default outputs are those of before, in order; a study of it
    writes no dispersion and no footprint, and its values are the runs' own."""
    paper, opening = (
        load_scenario(MODELS / f) for f in ("zhu_liu_2009.toml", "zhu_liu_2009_opening.toml")
    )
    before = (
        "v_design",
        "peak_tension",
        "t_steady",
        "descent_range",
        "landing_x",
        "peak_alpha_deg",
    )
    assert default_metrics(paper) == default_metrics(opening) == before
    assert montecarlo_metrics(paper) == ("peak_tension", "landing_x", "v_design", "peak_alpha_deg")
    assert montecarlo_metrics(opening) == (
        "opening_load", "snatch_load", "landing_x", "v_design", "peak_alpha_deg",
    )  # fmt: skip
    vertical = load_scenario(VERTICAL, ["deployment.y=1200", "simulation.output_step=0.1"])
    design = _design(vertical, vary=["parachute.reference_area=normal(0.062,0.002)"], samples=4)
    study = run_montecarlo(vertical, design, tmp_path, pool, progress=False)
    res = pd.read_csv(tmp_path / "results.csv")
    assert list(res.columns) == [
        "case", "role", "backend", "parachute.reference_area", "peak_tension", "landing_x",
        "peak_alpha_deg", "status", "error", "warnings", "wall_time", "worker",
    ]  # fmt: skip
    assert study.dispersion.empty and not (tmp_path / "dispersion.csv").exists()
    assert not (tmp_path / "plots" / "footprint.png").exists()
    assert "Landing dispersion" not in study.summary.read_text()
    lagrange = get_backend("lagrange")
    for case in (0, 3):
        varied = vertical.replace(**design.overrides(case))
        own = design_outputs(lagrange.run(varied), varied, montecarlo_metrics(vertical))
        row = study.results.set_index("case").loc[case]
        assert all(row[k] == v or (math.isnan(v) and math.isnan(row[k])) for k, v in own.items())


# ----------------------------------------------------------------------------- statistics
def test_the_dispersion_of_four_points_on_the_axes():
    """(±a, 0), (0, ±b): mean point 0, covariance diag(2a²/3, 2b²/3), the ellipses' semi-axes
    √(2a²/3·χ²₂(p)) and √(2b²/3·χ²₂(p)) along x, CEP50 (a + b)/2 (numpy's linear quantile of
    the distances b, b, a, a) and CEP90 a."""
    a, b = 30.0, 10.0
    x, z = np.array([a, -a, 0.0, 0.0]) + 1000.0, np.array([0.0, 0.0, b, -b]) - 50.0
    est = {k: float(v) for k, v in dispersion_estimates(x, z).items()}
    assert (est["mean_x"], est["mean_z"]) == (1000.0, -50.0)
    assert chi2_2dof(0.5) == pytest.approx(stats.chi2.ppf(0.5, 2), rel=1e-14)
    assert chi2_2dof(0.997) == pytest.approx(stats.chi2.ppf(0.997, 2), rel=1e-14)
    for name, p in (("ellipse50", 0.5), ("ellipse997", 0.997)):
        assert est[f"{name}_major"] == pytest.approx(math.sqrt(2 * a * a / 3 * chi2_2dof(p)))
        assert est[f"{name}_minor"] == pytest.approx(math.sqrt(2 * b * b / 3 * chi2_2dof(p)))
    assert est["ellipse_azimuth_deg"] == 0.0
    assert est["cep50"] == pytest.approx((a + b) / 2) and est["cep90"] == pytest.approx(a)
    # turned by 90°: the major axis along z, azimuth 90° (h(90°) = +z)
    assert float(dispersion_estimates(z, x)["ellipse_azimuth_deg"]) == pytest.approx(90.0)
    # too few landings: NaN, not an error
    rows = describe_dispersion(np.array([[0.0, 1.0], [2.0, 3.0]]), np.random.default_rng(0))
    assert all(math.isnan(r["estimate"]) and math.isnan(r["lower"]) for r in rows)


L1, L2, TILT = 40.0**2, 15.0**2, 30.0  # the footprint's principal variances (m²), ψ (deg)
MEAN = np.array([18600.0, 480.0])


def _known_normal():
    """The 2-D normal's covariance and the true value of every statistic: the ellipses from
    its eigenvalues, the CEPs by solving P(|X − μ| ≤ R) = q, with
    P = ∫ φ(u)·(2Φ(√((R² − λ₁u²)/λ₂)) − 1) du over |u| ≤ R/√λ₁."""
    c, s = math.cos(math.radians(TILT)), math.sin(math.radians(TILT))
    rot = np.array([[c, -s], [s, c]])
    cov = rot @ np.diag([L1, L2]) @ rot.T

    def inside(r):
        def f(u):
            return stats.norm.pdf(u) * (
                2 * stats.norm.cdf(math.sqrt(max(r * r - L1 * u * u, 0) / L2)) - 1
            )

        return integrate.quad(f, -r / math.sqrt(L1), r / math.sqrt(L1))[0]

    truth = {"mean_x": MEAN[0], "mean_z": MEAN[1], "ellipse_azimuth_deg": TILT}
    for name, q in CEP_FRACTIONS.items():
        truth[name] = optimize.brentq(lambda r, q=q: inside(r) - q, 1e-6, 1e3)
    for name, p in (("ellipse50", 0.5), ("ellipse997", 0.997)):
        truth[f"{name}_major"] = math.sqrt(L1 * chi2_2dof(p))
        truth[f"{name}_minor"] = math.sqrt(L2 * chi2_2dof(p))
    return cov, truth


def test_the_estimates_converge_to_the_known_normals_values():
    cov, truth = _known_normal()
    pts = np.random.default_rng(7).multivariate_normal(MEAN, cov, size=200_000)
    est = dispersion_estimates(pts[:, 0], pts[:, 1])
    for k, v in truth.items():
        assert float(est[k]) == pytest.approx(v, abs=0.01 * math.sqrt(L1)), k


def test_the_intervals_cover_the_known_normals_values_at_their_nominal_rate():
    """Landings drawn from a known 2-D normal (no physics run), R seeded repetitions of n
    landings: each statistic's 95 % bootstrap interval holds its true value at about 95 %.
    The bootstrap is approximate at this n (the minor axis's BCa interval covered 92 % at
    n = 100 and 95 % at n = 300, the percentile interval of the minor axis 88 % at n = 100,
    which is why the moments use BCa), hence the allowance beside the binomial spread."""
    cov, truth = _known_normal()
    seeds, n = 200, 150
    hits = dict.fromkeys(STATISTICS, 0)
    for seed in range(seeds):
        pts = np.random.default_rng(seed).multivariate_normal(MEAN, cov, size=n)
        for r in describe_dispersion(pts, dispersion_rng(seed, "synthetic", n), resamples=500):
            hits[r["statistic"]] += r["lower"] <= truth[r["statistic"]] <= r["upper"]
    slack = 3.5 * math.sqrt(0.95 * 0.05 / seeds) + 0.03
    rates = {k: v / seeds for k, v in hits.items()}
    assert all(abs(rate - 0.95) <= slack for rate in rates.values()), rates


def test_failed_not_applicable_and_nan_landings_are_counted_not_used():
    rng = np.random.default_rng(3)
    rows = []
    for case in range(0, 41):
        x, z = rng.normal(100.0, 5.0), rng.normal(0.0, 3.0)
        status = "failed" if case % 7 == 3 else "ok"
        if case == 5:
            z = math.nan  # a landing the run could not give
        rows.append(
            {"case": case, "backend": "a", "landing_x": x, "landing_z": z, "status": status}
        )
        rows.append(
            {
                "case": case,
                "backend": "b",
                "landing_x": math.nan,
                "landing_z": math.nan,
                "status": "not applicable",
            }
        )
    results = pd.DataFrame(rows)
    points, failed, na, nan = landing_points(results, "a")
    kept = results[
        (results["backend"] == "a") & (results["case"] >= 1) & (results["status"] == "ok")
    ]
    assert failed == 6 and na == 0 and nan == 1 and len(points) == 40 - 6 - 1
    assert np.array_equal(points, kept[["landing_x", "landing_z"]].dropna().to_numpy())
    table = dispersion_table(results, ["a", "b"]).set_index(["backend", "statistic"])
    assert table.loc[("a", "mean_x"), "estimate"] == pytest.approx(points[:, 0].mean())
    assert table.loc[("a", "cep50"), "failed"] == 6 and table.loc[("a", "cep50"), "nan"] == 1
    assert table.loc[("b", "cep50"), "not_applicable"] == 40 and table.loc[("b", "cep50"), "n"] == 0
    assert math.isnan(table.loc[("b", "cep50"), "estimate"])


# ----------------------------------------------------------------------------- studies
def test_a_spatial_study_writes_the_dispersion_its_agreement_and_the_footprint(
    pool, crosswind, tmp_path
):
    """point-mass and newton on the same draws: dispersion.csv holds the statistics of the
    landing points in results.csv, the backends' CEPs agree (the same physics of the CM to
    millimetres), and the footprint and the page's section exist."""
    design = _design(crosswind, samples=12)
    study = run_montecarlo(
        crosswind, design, tmp_path, pool, backends=["point-mass", "newton"], progress=False
    )
    res = pd.read_csv(tmp_path / "results.csv")
    assert set(SPATIAL_METRICS) <= set(res.columns) and (res["status"] == "ok").all()
    table = pd.read_csv(tmp_path / "dispersion.csv")
    assert list(table["statistic"]) == list(STATISTICS) * 2
    assert set(table["method"]) == {"bootstrap BCa", "bootstrap percentile"}
    for backend, mine in table.groupby("backend"):
        got = mine.set_index("statistic")
        rows = res[(res["backend"] == backend) & (res["case"] >= 1)]
        x, z = rows["landing_x"].to_numpy(), rows["landing_z"].to_numpy()
        assert (got["n"] == 12).all() and (got["lower"] <= got["estimate"]).all()
        assert (got["estimate"] <= got["upper"]).all()
        assert got.loc["mean_x", "estimate"] == pytest.approx(x.mean(), rel=1e-12)
        assert got.loc["mean_z", "estimate"] == pytest.approx(z.mean(), rel=1e-12)
        r = np.hypot(x - x.mean(), z - z.mean())
        assert got.loc["cep50", "estimate"] == pytest.approx(np.median(r), rel=1e-12)
        assert got.loc["cep90", "estimate"] == pytest.approx(np.quantile(r, 0.9), rel=1e-12)
        sd = math.sqrt(max(np.linalg.eigvalsh(np.cov(x, z))))
        assert got.loc["ellipse997_major", "estimate"] == pytest.approx(
            sd * math.sqrt(chi2_2dof(0.997))
        )
    agreement = pd.read_csv(tmp_path / "agreement.csv")
    landing = agreement[agreement["output"] == "landing"].set_index("statistic")
    assert list(landing.index) == list(STATISTICS)
    assert (landing["backends"] == "point-mass,newton").all()
    assert (landing.loc[["cep50", "cep90"], "verdict"] == "agree").all()
    # the CEPs' convergence: at the study's n, the dispersion.csv interval (the same resamples)
    conv = pd.read_csv(tmp_path / "convergence.csv")
    ceps = conv[(conv["output"] == "landing") & (conv["cases"] == 12)].set_index(
        ["backend", "statistic"]
    )
    assert sorted(set(conv.loc[conv["output"] == "landing", "statistic"])) == ["cep50", "cep90"]
    both = table.set_index(["backend", "statistic"]).loc[ceps.index]
    assert np.array_equal(
        ceps[["estimate", "lower", "upper"]], both[["estimate", "lower", "upper"]]
    )
    footprint = tmp_path / "plots" / "footprint.png"
    from PIL import Image

    width, height = Image.open(footprint).size
    assert width > 1.8 * height  # two panels: the footprint and the CEPs' convergence
    page = study.summary.read_text()
    assert "Landing dispersion" in page and "plots/footprint.png" in page
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    assert "dispersion.csv" in json.dumps(manifest) and "footprint.png" in json.dumps(manifest)


def test_until_cep50_stops_where_its_interval_first_meets_the_rule(pool, crosswind, tmp_path):
    until = parse_until("cep50::25%", crosswind)
    assert until.dispersion and until.outputs == ("landing_x", "landing_z")
    design = _design(crosswind, samples=80)
    study = run_montecarlo(
        crosswind,
        design,
        tmp_path,
        pool,
        backends=["point-mass"],
        metrics=["landing_x"],
        until=until,
        batch=20,
        progress=False,
        plots=False,
    )
    assert study.stop.met and study.stop.cases % 10 == 0 and study.stop.cases < 80
    n = study.stop.cases
    found = study.stop.backends["point-mass"]
    assert found["achieved"] <= 0.25 and found["upper"] - found["lower"] > 0
    assert "landing_z" in study.results.columns  # added for the criterion
    # the first multiple of 10 at which the rule holds, on the stored parts
    assert stopping_point(study.results, ["point-mass"], until, "order", 1, 0, n)[0] == n
    if n > 10:
        assert stopping_point(study.results, ["point-mass"], until, "order", 1, 0, n - 10) is None
    dispersion = pd.read_csv(tmp_path / "dispersion.csv").set_index("statistic")
    assert dispersion.loc["cep50", "n"] == n
    recorded = json.loads((tmp_path / "sweep.json").read_text())["montecarlo"]["stop"]
    assert recorded["met"] and recorded["cases"] == n and recorded["check_every"] == 10


def test_the_command_line_stops_on_cep90_and_prints_the_footprint(tmp_path, capsys):
    argv = ["sweep", str(CROSSWIND), *sum([["--set", s] for s in SHORT], [])]
    argv += ["--method", "montecarlo", "--backends", "point-mass", "--samples", "60"]
    argv += [*sum([["--vary", v] for v in WIND], []), "--until", "cep90::30%", "--batch", "20"]
    argv += ["--metrics", "landing_x", "--workers", "1", "--no-plots", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "--until cep90::30%: met at" in out
    assert "landing footprint (m), point-mass" in out and "CEP90" in out
    stop = json.loads((tmp_path / "sweep.json").read_text())["montecarlo"]["stop"]
    table = pd.read_csv(tmp_path / "dispersion.csv").set_index("statistic")
    assert stop["met"] and table.loc["cep90", "n"] == stop["cases"] < 60
    # the same resamples: dispersion.csv's interval is the one the rule was met on
    found = stop["backends"]["point-mass"]
    assert table.loc["cep90", ["lower", "upper"]].tolist() == [found["lower"], found["upper"]]
    assert table.loc["cep90", "half_width"] <= 0.30 * table.loc["cep90", "estimate"]


def test_nothing_computed_is_lost_when_cases_fail(pool, crosswind, tmp_path):
    """Draws of the energy-balance limit about the runs' residual (≈ 7e-13): the runs past
    it fail in one line; the others' landings make the dispersion, which counts the failed."""
    vary = [*WIND, "solver.point-mass.max_energy_residual=uniform(1e-14,1.4e-12)"]
    design = _design(crosswind, vary=vary, samples=12)
    study = run_montecarlo(
        crosswind, design, tmp_path, pool, backends=["point-mass"], progress=False, plots=False
    )
    res = pd.read_csv(tmp_path / "results.csv")
    drawn = res[res["case"] >= 1]
    failed = drawn[drawn["status"] == "failed"]
    assert 0 < len(failed) < 12 and failed["error"].str.contains("energy balance").all()
    assert len(res) == 13  # every case kept, failed ones too
    table = pd.read_csv(tmp_path / "dispersion.csv").set_index("statistic")
    assert table.loc["cep50", "failed"] == len(failed)
    assert table.loc["cep50", "n"] == 12 - len(failed)
    ok = drawn[drawn["status"] == "ok"]
    assert table.loc["mean_x", "estimate"] == pytest.approx(ok["landing_x"].mean(), rel=1e-12)
    assert len(study.results) == 13


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "scenario, until, words",
    [
        (CROSSWIND, "cep50:50:5%", "give no percentile, cep50::HALFWIDTH"),
        (CROSSWIND, "cep90::-1", "must be a positive number"),
        (CROSSWIND, "cep50::abc", "HALFWIDTH must be a number"),
        (CROSSWIND, "cep75::5%", "unknown output 'cep75'"),
        (CROSSWIND, "cep50", "or cep50::HALFWIDTH"),
        (VERTICAL, "cep50::5%", "is planar: cep50 needs the landing points"),
    ],
)
def test_bad_until_is_one_line_naming_the_key_and_value(scenario, until, words, tmp_path, capsys):
    argv = ["sweep", str(scenario), "--method", "montecarlo", "--vary", "wind.speed=normal(8,2)"]
    if scenario == VERTICAL:
        argv[-1] = "parachute.reference_area=normal(0.062,0.002)"
    code = main([*argv, "--until", until, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert f"until = {until!r}" in err
    assert not (tmp_path / "sweep.json").exists()


def test_a_spatial_output_of_a_planar_study_is_one_line(tmp_path, capsys):
    argv = ["sweep", str(VERTICAL), "--vary", "riser.length=1,2", "--metrics", "cross_range"]
    code = main([*argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "metric = 'cross_range'" in err and 'needs simulation.model = "spatial"' in err
    with pytest.raises(ScenarioError, match="is planar"):
        parse_until("cep90::5", load_scenario(VERTICAL))
