"""Monte Carlo studies (``crosscheck sweep --method montecarlo``): distributions, draws,
intervals with known answers and coverage, stopping by accuracy, reproducibility across
executors and resumes, several backends, and bad input.

The real runs use the vertical no-apparent-mass verification case (≈ 0.03 s a run) or the
opening scenario stopped at 1300 m, on one module-wide process pool of one worker.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

from crosscheck.cli import main
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.sweep import make_design, open_executor
from crosscheck.sweep.montecarlo.distributions import parse_distribution
from crosscheck.sweep.montecarlo.draws import RANDOM_BLOCK, uniforms
from crosscheck.sweep.montecarlo.statistics import (
    CHECK_EVERY,
    describe,
    order_ranks,
    parse_until,
    sample_values,
    statistics_table,
)
from crosscheck.sweep.montecarlo.study import run_montecarlo
from crosscheck.sweep.montecarlo.summary import needed_cases
from crosscheck.sweep.outputs import design_outputs, montecarlo_metrics
from crosscheck.verification import vertical_descent

from .conftest import MODELS, VERIFICATION

VERTICAL = VERIFICATION / "no_apparent_mass.toml"
# deployed 3000 m up: the descent lasts ≈ 8 τ, so the speed at the stop is the terminal
# speed to 2·exp(−2 t/τ) ≈ 1e-7 relative (the analytic s = vs·coth(t/τ + acoth(s0/vs)))
STEADY = ["deployment.y=3000", "simulation.output_step=0.1"]
AREA = "parachute.reference_area"
MEAN, SD = 0.062, 0.002
VARY = [f"{AREA}=normal({MEAN},{SD})"]
KNOWN_CASES = 60
OPENING = MODELS / "zhu_liu_2009_opening.toml"
SHORT = ["simulation.stop_altitude=1300", "design.altitude=1400"]
# what must be identical between two studies of the same draws (not timing or worker)
SAME = ["case", "role", "backend", AREA, "v_stop", "peak_tension", "status", "error"]


@pytest.fixture(scope="module")
def pool():
    with open_executor("processes", workers=1) as p:
        yield p


@pytest.fixture(scope="module")
def vertical():
    return load_scenario(VERTICAL, STEADY)


def _design(scenario, vary=VARY, samples=KNOWN_CASES, seed=1, **options):
    return make_design(scenario, vary, "montecarlo", samples, seed, **options)


@pytest.fixture(scope="module")
def known(pool, vertical, tmp_path_factory):
    out = tmp_path_factory.mktemp("known")
    return run_montecarlo(
        vertical, _design(vertical), out, pool, metrics=["v_stop", "peak_tension"], progress=False
    )


# ----------------------------------------------------------------------------- the analytic map
def _terminal_speed(scenario):
    """v(A) = √(M g / k(A)), k = ½ρ(CTp·A + CDb·Sb): the terminal speed for a canopy area."""
    p, b, e = scenario.parachute, scenario.projectile, scenario.environment
    mass = p.mass + b.mass

    def speed(area):
        k = (
            0.5
            * e.density
            * (p.tangential_coefficient * area + b.drag_coefficient * b.reference_area)
        )
        return np.sqrt(mass * e.g / k)

    return speed


def _truth(scenario):
    """The analytic distribution of the terminal speed for A ~ normal(MEAN, SD): v falls as
    A grows, so its q-quantile is v at A's (1 − q)-quantile; the mean by quadrature."""
    v = _terminal_speed(scenario)
    mean = integrate.quad(
        lambda a: v(a) * stats.norm.pdf(a, MEAN, SD), MEAN - 12 * SD, MEAN + 12 * SD
    )[0]
    out = {"mean": mean}
    for p in (50.0, 90.0, 99.0, 99.865):
        out[f"p{p:g}"] = float(v(stats.norm.ppf(1 - p / 100, MEAN, SD)))
    return out


def test_the_analytic_map_is_the_verification_terminal_speed(vertical):
    v = _terminal_speed(vertical)
    for area in (0.055, 0.062, 0.07):
        exact = vertical_descent(vertical.replace(**{AREA: area})).terminal_speed
        assert v(area) == pytest.approx(exact, rel=1e-14)


def test_known_answers_from_real_runs(known, vertical):
    """60 lagrange runs: the speed at the stop is each draw's terminal speed, and the mean's
    and percentiles' intervals hold the analytic distribution's values."""
    res = known.results
    draws = res[res["role"] == "sample"]
    assert len(draws) == KNOWN_CASES and (draws["status"] == "ok").all()
    exact = _terminal_speed(vertical)(draws[AREA].to_numpy())
    assert np.max(np.abs(draws["v_stop"].to_numpy() / exact - 1)) < 1e-6
    truth = _truth(vertical)
    s = known.statistics.set_index(["output", "statistic"])
    for statistic in ("mean", "p50", "p90"):
        row = s.loc[("v_stop", statistic)]
        assert row["lower"] <= truth[statistic] <= row["upper"], statistic
    # 60 values bound the 99th percentile from below only (the upper end needs n ≥ 368)
    p99 = s.loc[("v_stop", "p99")]
    assert p99["lower"] <= truth["p99"] and p99["upper"] == math.inf
    assert needed_cases(99.0)[1] == 368 and needed_cases(99.865)[1] == 2731
    # the tables on disk are the study's
    out = known.summary.parent
    csv = pd.read_csv(out / "statistics.csv")
    assert list(csv["statistic"].unique()) == ["mean", "sd", "p50", "p90", "p99", "p99.865"]
    assert csv["n"].eq(KNOWN_CASES).all()
    parquet = pd.read_parquet(out / "results.parquet")
    assert list(parquet.columns[:4]) == ["case", "role", "backend", AREA]
    corr = known.correlations.set_index("output")
    # the drag area up: a slower descent, a harder pull at deployment
    assert corr.loc["v_stop", "spearman"] == -1.0 and corr.loc["peak_tension", "spearman"] == 1.0
    for name in ("convergence.png", "distributions.png", "scatter_lagrange.png"):
        assert (out / "plots" / name).stat().st_size > 0
    page = known.summary.read_text()
    assert "Monte Carlo study of no_apparent_mass" in page and "p99.865" in page
    assert "no upper bound" in page and "needs n ≥ 2731" in page


@pytest.mark.parametrize(
    "interval, seeds, n", [("order", 1000, 100), ("bootstrap", 300, 100), ("order", 2000, 10)]
)
def test_intervals_cover_the_true_values_at_their_nominal_rate(vertical, interval, seeds, n):
    """An ensemble of studies of n draws each (seeds 0 … R − 1) through the analytic map:
    each interval holds the true value at about its nominal rate.  The order-statistic
    intervals' exact coverage (≥ 95 %: the ranks are discrete) is known; the mean's t and the
    standard deviation's chi-square intervals are exact for normal values, which these nearly
    are (at n = 10 too: the asymptotic interval of s² covered 79 % there, 86 % at n = 20);
    the bootstrap intervals are approximate at n = 100 (its standard deviation's covers about
    92 %)."""
    v, truth = _terminal_speed(vertical), _truth(vertical)
    truth["sd"] = _true_sd(vertical)
    parameter = _design(vertical, samples=2).parameters[0]
    hits = dict.fromkeys(("mean", "sd", "p50", "p90"), 0)
    for seed in range(seeds):
        area = parameter.distribution.ppf(uniforms(seed, AREA, n))
        rng = np.random.default_rng(seed)
        rows = {r["statistic"]: r for r in describe(v(area), (50.0, 90.0), interval, rng=rng)}
        for k in hits:
            hits[k] += rows[k]["lower"] <= truth[k] <= rows[k]["upper"]
    for k, count in hits.items():
        exact = interval == "order" and k.startswith("p")
        p = order_ranks(n, float(k[1:]) / 100)[2] if exact else 0.95
        approximate = 0.0 if exact else 0.01 if interval == "order" else 0.035
        slack = 3.5 * math.sqrt(p * (1 - p) / seeds) + approximate
        assert abs(count / seeds - p) <= slack, (k, count / seeds, p)


def _true_sd(scenario):
    v = _terminal_speed(scenario)
    m2 = integrate.quad(
        lambda a: v(a) ** 2 * stats.norm.pdf(a, MEAN, SD), MEAN - 12 * SD, MEAN + 12 * SD
    )[0]
    return math.sqrt(m2 - _truth(scenario)["mean"] ** 2)


@pytest.mark.parametrize("n, q", [(10, 0.5), (60, 0.9), (100, 0.99), (3000, 0.99865)])
def test_order_statistic_ranks_bound_the_quantile_at_95_percent(n, q):
    lo, hi, coverage = order_ranks(n, q)
    b = stats.binom(n, q)
    # P(X_(l) ≤ ξ ≤ X_(u)) = P(l ≤ B ≤ u − 1), B ~ Bin(n, q) values below ξ
    exact = (b.cdf(hi - 1) if hi <= n else 1.0) - (b.cdf(lo - 1) if lo >= 1 else 0.0)
    assert coverage == pytest.approx(exact) and coverage >= 0.95
    assert (b.cdf(lo - 1) if lo >= 1 else 0.0) <= 0.025 and 1 - exact <= 0.05
    # the narrowest such interval: moving either end inwards loses the bound
    if lo >= 1:
        assert b.cdf(lo) > 0.025
    if hi <= n:
        assert b.cdf(hi - 2) < 0.975


# ----------------------------------------------------------------------------- distributions
@pytest.mark.parametrize(
    "text, mean, sd, support",
    [
        ("normal(0.062, 0.002)", 0.062, 0.002, (-math.inf, math.inf)),
        ("uniform(1, 3)", 2.0, 2 / math.sqrt(12), (1.0, 3.0)),
        ("triangular(0, 1, 4)", 5 / 3, math.sqrt((1 + 16 - 4) / 18), (0.0, 4.0)),
        (
            "lognormal(0.062, 0.1)",
            0.062 * math.exp(0.005),
            0.062 * math.exp(0.005) * math.sqrt(math.exp(0.01) - 1),
            (0.0, math.inf),
        ),
        ("truncnormal(0, 1, 0)", math.sqrt(2 / math.pi), math.sqrt(1 - 2 / math.pi), (0, math.inf)),
    ],
)
def test_distributions_are_scipys_with_the_documented_parameters(text, mean, sd, support):
    d = parse_distribution("k.k", text)
    assert d.mean() == pytest.approx(mean, rel=1e-12)
    assert d.std() == pytest.approx(sd, rel=1e-9)
    assert d.support() == pytest.approx(support)
    if d.name == "lognormal":
        assert float(d.ppf(np.array([0.5]))[0]) == pytest.approx(0.062)  # the median


def test_a_band_is_a_uniform_distribution_and_a_list_is_refused(vertical):
    design = _design(vertical, vary=[f"{AREA}=±10%"], samples=200)
    x = design.draws()[AREA]
    assert design.parameters[0].distribution.text == "uniform(0.0558, 0.0682)"
    assert x.between(0.0558, 0.0682).all()
    with pytest.raises(ScenarioError, match="montecarlo needs a distribution"):
        _design(vertical, vary=[f"{AREA}=0.05,0.06"])
    with pytest.raises(ScenarioError, match="a distribution is for --method montecarlo"):
        make_design(vertical, VARY, "grid")


def test_draws_the_scenario_cannot_take_are_refused_before_any_run(vertical):
    # a normal this wide gives negative areas: bound it
    with pytest.raises(ScenarioError) as err:
        _design(vertical, vary=[f"{AREA}=normal(0.062,0.05)"], samples=500)
    message = str(err.value)
    assert "must be positive" in message and "truncnormal" in message and "\n" not in message
    x = _design(vertical, vary=[f"{AREA}=truncnormal(0.062,0.05,0.001)"], samples=500).draws()
    assert (x[AREA] >= 0.001).all()


# ----------------------------------------------------------------------------- draws
def test_the_same_seed_gives_bitwise_identical_draws(vertical):
    vary = VARY + ["riser.length=uniform(0.8,1.2)"]
    for sampling in ("random", "lhs"):
        a = _design(vertical, vary, 300, 7, sampling=sampling).draws()
        b = _design(vertical, vary, 300, 7, sampling=sampling).draws()
        assert a.to_numpy().tobytes() == b.to_numpy().tobytes()
        assert not np.array_equal(a, _design(vertical, vary, 300, 8, sampling=sampling).draws())


@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_adding_a_parameter_leaves_the_others_draws_unchanged(vertical, sampling):
    one = _design(vertical, VARY, 250, 3, sampling=sampling).draws()
    more = ["riser.length=uniform(0.8,1.2)", *VARY, "parachute.mass=triangular(0.1,0.15,0.2)"]
    three = _design(vertical, more, 250, 3, sampling=sampling).draws()
    assert np.array_equal(one[AREA].to_numpy(), three[AREA].to_numpy())
    # streams keyed by name: the parameters' draws are not the same numbers
    u = [uniforms(3, k, 50) for k in (AREA, "riser.length")]
    assert not np.allclose(u[0], u[1])


def test_random_draws_do_not_depend_on_the_number_of_cases(vertical):
    n = RANDOM_BLOCK + 37  # across a block boundary
    short = _design(vertical, samples=100).draws()
    long = _design(vertical, samples=n).draws()
    assert np.array_equal(short.to_numpy(), long.to_numpy()[:100])
    # with a fixed block, so do Latin hypercube draws
    lhs = [_design(vertical, samples=k, sampling="lhs", block=50).draws() for k in (120, 200)]
    assert np.array_equal(lhs[0].to_numpy(), lhs[1].to_numpy()[:120])


def test_latin_hypercube_blocks_fill_every_stratum_once(vertical):
    block = 40
    for key in (AREA, "riser.length"):
        u = uniforms(5, key, 3 * block, "lhs", block)
        for b in range(3):
            strata = np.floor(u[b * block : (b + 1) * block] * block).astype(int)
            assert sorted(strata) == list(range(block))


# ----------------------------------------------------------------------------- reproducibility
def _interrupt_after(count):
    """An ``on_part`` hook that interrupts a study once ``count`` parts are written."""
    parts = []

    def hook(path):
        parts.append(path)
        if len(parts) == count:
            raise KeyboardInterrupt

    return hook


def test_dask_gives_the_process_pools_results(known, vertical, tmp_path):
    """The same seed through a Dask LocalCluster: the first 12 draws and their results are
    bitwise those of the process pool's study (random draws do not depend on the count)."""
    with open_executor("dask", workers=1) as dask:
        study = run_montecarlo(
            vertical,
            _design(vertical, samples=12),
            tmp_path,
            dask,
            metrics=["v_stop", "peak_tension"],
            progress=False,
            plots=False,
        )
    head = known.results[known.results["case"] <= 12].reset_index(drop=True)
    pd.testing.assert_frame_equal(study.results[SAME], head[SAME], check_exact=True)
    assert not set(study.results["worker"]) & set(known.results["worker"])


def test_a_resumed_study_equals_an_uninterrupted_one(known, pool, vertical, tmp_path):
    metrics = ["v_stop", "peak_tension"]
    with pytest.raises(KeyboardInterrupt):
        run_montecarlo(
            vertical,
            _design(vertical),
            tmp_path,
            pool,
            metrics=metrics,
            chunk=1,
            progress=False,
            plots=False,
            on_part=_interrupt_after(3),
        )
    # the draws were stored at the start; the resumed study reads them back
    stored = pd.read_parquet(tmp_path / "design.parquet")
    assert np.array_equal(stored[AREA].to_numpy(), known.design.cases[AREA].to_numpy())
    again = run_montecarlo(
        vertical,
        _design(vertical),
        tmp_path,
        pool,
        metrics=metrics,
        resume=True,
        progress=False,
        plots=False,
    )
    assert again.run.runs_before == 3
    pd.testing.assert_frame_equal(again.results[SAME], known.results[SAME], check_exact=True)
    text = (tmp_path / "statistics.csv").read_text()
    assert text == (known.summary.parent / "statistics.csv").read_text()
    # another seed is another study
    with pytest.raises(Exception, match="different sweep"):
        run_montecarlo(
            vertical,
            _design(vertical, seed=2),
            tmp_path,
            pool,
            metrics=metrics,
            resume=True,
            progress=False,
            plots=False,
        )


def test_a_resumed_study_uses_the_stored_draws_and_extends_them(pool, vertical, tmp_path):
    """The draws in design.parquet are the study's: a resumed study runs them as stored
    (here one changed on purpose, as another numpy might draw it), and a larger --samples
    appends the sequence's next draws."""
    from crosscheck.sweep.store import SweepStore

    metrics = ["v_stop"]
    with pytest.raises(KeyboardInterrupt):
        run_montecarlo(
            vertical,
            _design(vertical, samples=5),
            tmp_path,
            pool,
            metrics=metrics,
            chunk=1,
            progress=False,
            plots=False,
            on_part=_interrupt_after(1),
        )
    stored = pd.read_parquet(tmp_path / "design.parquet")
    stored.loc[stored["case"] == 5, AREA] = 0.0615
    stored.to_parquet(tmp_path / "design.parquet", index=False)
    SweepStore(tmp_path).record_files([tmp_path / "design.parquet"])
    study = run_montecarlo(
        vertical,
        _design(vertical, samples=8),
        tmp_path,
        pool,
        metrics=metrics,
        resume=True,
        progress=False,
        plots=False,
    )
    res = study.results.set_index("case")
    assert res.loc[5, AREA] == 0.0615
    assert res.loc[5, "v_stop"] == pytest.approx(_terminal_speed(vertical)(0.0615), rel=1e-6)
    fresh = _design(vertical, samples=8).cases[AREA]
    assert np.array_equal(res.loc[[1, 2, 3, 4, 6, 7, 8], AREA], fresh.loc[[1, 2, 3, 4, 6, 7, 8]])


def test_stopping_by_accuracy_does_not_depend_on_the_batch_size(known, pool, vertical, tmp_path):
    """--until v_stop:50:0.55%: batches of 25, and batches of 7 interrupted and resumed in
    batches of 13, stop at the same number of cases with the same results, which are the
    fixed-size study's first cases."""
    until = parse_until("v_stop:50:0.55%", vertical)
    metrics = ["v_stop", "peak_tension"]
    design = _design(vertical, samples=KNOWN_CASES)

    def study(out, batch, **kw):
        return run_montecarlo(
            vertical,
            design,
            out,
            pool,
            metrics=metrics,
            until=until,
            batch=batch,
            progress=False,
            plots=False,
            **kw,
        )

    a = study(tmp_path / "a", 25)
    with pytest.raises(KeyboardInterrupt):
        study(tmp_path / "b", 7, on_part=_interrupt_after(2))
    b = study(tmp_path / "b", 13, resume=True)
    assert a.stop.met and b.stop.met and a.cases == b.cases
    n = a.cases
    assert n % CHECK_EVERY["order"] == 0 and n < KNOWN_CASES
    pd.testing.assert_frame_equal(a.results[SAME], b.results[SAME], check_exact=True)
    pd.testing.assert_frame_equal(a.statistics, b.statistics, check_exact=True)
    # the same numbers as the fixed-size study's first n cases
    head = known.results[known.results["case"] <= n].reset_index(drop=True)
    pd.testing.assert_frame_equal(a.results[SAME], head[SAME], check_exact=True)
    # the first n that meets it: n − 10 did not
    for cases, met in ((n, True), (n - CHECK_EVERY["order"], False)):
        part = head[head["case"] <= cases]
        row = statistics_table(part, ["lagrange"], ["v_stop"], (50.0,)).iloc[-1]
        assert until.met(row["estimate"], row["lower"], row["upper"]) is met
    recorded = json.loads((tmp_path / "a" / "sweep.json").read_text())["montecarlo"]["stop"]
    assert recorded["met"] and recorded["cases"] == n and recorded["check_every"] == 10


# ----------------------------------------------------------------------------- backends, outputs
def test_the_same_draws_through_several_backends(pool, tmp_path):
    """The opening scenario (elastic riser and inflation): lagrange and newton give the
    design loads and agree within the estimate's uncertainty; point-mass cannot represent
    the elastic riser and is "not applicable", not failed."""
    scenario = load_scenario(OPENING, SHORT)
    metrics = [*montecarlo_metrics(scenario), "opening_load_factor", "t_peak_tension"]
    assert metrics[:2] == ["opening_load", "snatch_load"] and "peak_tension" not in metrics
    design = _design(scenario, vary=[f"{AREA}=truncnormal(0.062,0.002,0)"], samples=8)
    study = run_montecarlo(
        scenario,
        design,
        tmp_path,
        pool,
        backends=["lagrange", "newton", "point-mass"],
        metrics=metrics,
        progress=False,
        plots=False,  # the figures are tested on the known answers
    )
    res = study.results.set_index(["backend", "case"])
    assert (res.loc["point-mass", "status"] == "not applicable").all()
    assert "not applicable" in res.loc[("point-mass", 1), "error"]
    for b in ("lagrange", "newton"):
        ok = res.loc[b]
        assert (ok["status"] == "ok").all() and ok[metrics].notna().all().all(), b
        assert (ok["snatch_load"] > ok["opening_load"]).all()  # the snatch is the larger
        assert ok["t_peak_tension"].between(61.0, 61.05).all()
    stats_ = study.statistics.set_index(["backend", "output", "statistic"])
    assert stats_.loc[("point-mass", "opening_load", "mean"), "not_applicable"] == 8
    agreement = study.agreement.set_index(["output", "statistic"])
    assert agreement.loc[("opening_load", "mean"), "backends"] == "lagrange,newton"
    assert agreement.loc[("opening_load", "mean"), "verdict"] == "agree"
    page = study.summary.read_text()
    assert "Agreement of the backends" in page and "Not applicable" in page
    assert "Failures: 0" in page


def test_the_design_loads_of_a_case_are_its_runs_events(pool, tmp_path):
    scenario = load_scenario(OPENING, SHORT)
    metrics = ["opening_load", "opening_load_factor", "snatch_load", "t_peak_tension"]
    design = _design(scenario, samples=2)
    study = run_montecarlo(
        scenario, design, tmp_path / "mc", pool, metrics=metrics, progress=False, plots=False
    )
    argv = [
        "run",
        str(OPENING),
        *sum([["--set", s] for s in SHORT], []),
        "--out",
        str(tmp_path / "run"),
    ]
    assert pool.executor.submit(main, argv).result() == 0
    ev = json.loads((tmp_path / "run" / "lagrange.json").read_text())["events"]
    nominal = study.results.set_index("case").loc[0]
    assert nominal["opening_load"] == ev["opening_load"]["tension"]
    assert nominal["opening_load_factor"] == ev["opening_load"]["factor"]
    assert nominal["snatch_load"] == ev["snatch_load"]["tension"]
    assert nominal["t_peak_tension"] == ev["peak_tension"]["t"]


def test_absent_events_give_nan_not_an_error():
    from crosscheck.trajectory import COLUMNS, Trajectory

    scenario = load_scenario(VERTICAL)
    data = pd.DataFrame({c: [0.0, 1.0] for c in COLUMNS})
    tr = Trajectory(data, {"events": {"peak_tension": {"t": 0.5, "tension": 3.0}}})
    out = design_outputs(
        tr, scenario, ["opening_load", "opening_load_factor", "snatch_load", "t_peak_tension"]
    )
    assert out["t_peak_tension"] == 0.5
    assert all(math.isnan(out[k]) for k in ("opening_load", "opening_load_factor", "snatch_load"))


def test_wind_and_gust_keys_vary_like_any_key(pool, tmp_path):
    scenario = load_scenario(
        MODELS / "zhu_liu_2009_wind.toml",
        ["simulation.stop_altitude=1300", "wind.gust.start_time=61.5"],
    )
    vary = ["wind.speed=normal(8,2)", "wind.gust.amplitude_x=uniform(-12,-8)"]
    design = _design(scenario, vary=vary, samples=4)
    assert design.overrides(0) == {"wind.speed": 8.0, "wind.gust.amplitude_x": -10.0}
    study = run_montecarlo(
        scenario,
        design,
        tmp_path,
        pool,
        metrics=["landing_x", "snatch_load"],
        progress=False,
        plots=False,
    )
    res = study.results
    assert (res["status"] == "ok").all() and res["landing_x"].nunique() == 5
    assert res["snatch_load"].isna().all()  # a rigid riser: no snatch, NaN, no error
    assert sample_values(res, "lagrange", "landing_x").notna().all()


def test_the_command_line_study_with_lhs_and_bootstrap(pool, tmp_path, capsys):
    argv = [
        "sweep",
        str(VERTICAL),
        *sum([["--set", s] for s in STEADY], []),
        "--method",
        "montecarlo",
        "--vary",
        VARY[0],
        "--samples",
        "20",
        "--sampling",
        "lhs",
        "--interval",
        "bootstrap",
        "--metrics",
        "v_stop",
        "--workers",
        "1",
        "--no-plots",  # the figures are tested on the known answers
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert (
        "21 runs in the statistics (20 draws and the nominal case" in out
        and "v_stop (m/s), lagrange" in out
    )
    stats_ = pd.read_csv(tmp_path / "statistics.csv")
    assert set(stats_["method"]) == {"bootstrap"}
    identity = json.loads((tmp_path / "sweep.json").read_text())["identity"]
    assert identity["sampling"] == "lhs" and identity["block"] == 20
    # one LHS of 20: every draw in its own 5 % stratum of the normal
    u = stats.norm.cdf(
        pd.read_parquet(tmp_path / "results.parquet").query("case > 0")[AREA], MEAN, SD
    )
    assert sorted(np.floor(u * 20).astype(int)) == list(range(20))


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "argv, words",
    [
        (["--vary", f"{AREA}=normal(0.062,0.002"], "expected a distribution NAME(a,b,...)"),
        (["--vary", f"{AREA}=normal(0.062)"], "normal takes 2 numbers, normal(mean, sd); got 1"),
        (["--vary", f"{AREA}=normal(0.062,abc)"], "sd 'abc' is not a number"),
        (["--vary", f"{AREA}=normal(0.062,,)"], "empty parameter"),
        (["--vary", f"{AREA}=normal(0.062,-0.002)"], "standard deviation sd = -0.002 must be"),
        (["--vary", f"{AREA}=lognormal(0.062,0)"], "sigma = 0 must be positive"),
        (["--vary", f"{AREA}=uniform(0.07,0.05)"], "lo = 0.07 must be below hi = 0.05"),
        (["--vary", f"{AREA}=uniform(0.05,0.05)"], "must be below"),
        (["--vary", f"{AREA}=truncnormal(0.062,0.002,0.1,0)"], "lo = 0.1 must be below hi = 0"),
        (["--vary", f"{AREA}=triangular(0.05,0.08,0.07)"], "the mode 0.08 must lie in"),
        (["--vary", f"{AREA}=gamma(1,2)"], "unknown distribution 'gamma' (known: normal("),
        (["--vary", VARY[0], "--until", "nope:99.865:2%"], "unknown output 'nope'"),
        (["--vary", VARY[0], "--until", "snatch_load:99:2%"], "needs elastic riser"),
        (["--vary", VARY[0], "--until", "v_stop:100:2%"], "strictly between 0 and 100"),
        (["--vary", VARY[0], "--until", "v_stop:99:-1"], "must be a positive number"),
        (["--vary", VARY[0], "--until", "v_stop:99"], "OUTPUT:PERCENTILE:HALFWIDTH"),
        (["--vary", VARY[0], "--sampling", "lhs", "--lhs-block", "1"], "must be an integer ≥ 2"),
        (["--vary", VARY[0], "--batch", "5"], "--batch: only with --until"),
        (["--vary", VARY[0], "--samples", "1"], "must be an integer ≥ 2"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, words, tmp_path, capsys):
    code = main(["sweep", str(VERTICAL), "--method", "montecarlo", "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "sweep.json").exists()


@pytest.mark.parametrize("option", [["--sampling", "lhs"], ["--until", "v_stop:50:1%"]])
def test_montecarlo_options_need_the_montecarlo_method(option, tmp_path, capsys):
    code = main(
        ["sweep", str(VERTICAL), "--vary", "riser.length=1,2", "--out", str(tmp_path), *option]
    )
    err = capsys.readouterr().err
    assert code == 2 and "only for --method montecarlo" in err
