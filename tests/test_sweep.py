"""Parameter sweeps: specs, designs, executors (processes and a real Dask LocalCluster),
append-only storage and resume, failure isolation, and indices with known answers.

Every sweep here runs the paper's case stopped at 1300 m (≈ 2.5 s of descent) or the
vertical verification case, so one lagrange run takes a few hundredths of a second; the
process pool is shared by the module, so its two workers compile once.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from crosscheck.cli import main
from crosscheck.scenario import ScenarioError, load_scenario
from crosscheck.sweep import make_design, open_executor, run_study
from crosscheck.sweep.design import build_design
from crosscheck.sweep.outputs import DEFAULT_METRICS, STEADY_FRACTION, time_to_steady
from crosscheck.sweep.plots import spread
from crosscheck.sweep.spec import parse_spec, parse_specs, resolve
from crosscheck.sweep.store import SweepStore

from .conftest import PAPER, VERIFICATION

SHORT = ["simulation.stop_altitude=1300"]
GRID = ["parachute.reference_area=±10%", "riser.length=0.8,1.2"]
GRID_KEYS = ["parachute.reference_area", "riser.length"]


@pytest.fixture(scope="module")
def pool():
    # one worker: these sweeps are tiny
    with open_executor("processes", workers=1) as p:
        yield p


@pytest.fixture(scope="module")
def short():
    return load_scenario(PAPER, SHORT)


@pytest.fixture(scope="module")
def grid_study(pool, short, tmp_path_factory):
    design = make_design(short, GRID, "grid")
    return run_study(short, design, tmp_path_factory.mktemp("grid"), pool, progress=False)


# ----------------------------------------------------------------------------- specs
@pytest.mark.parametrize(
    "text, kind, values",
    [
        ("parachute.reference_area=0.05,0.06,0.07", "list", (0.05, 0.06, 0.07)),
        (
            "parachute.reference_area=0.05:0.08:7",
            "range",
            (0.05, 0.055, 0.06, 0.065, 0.07, 0.075, 0.08),
        ),
        ("riser.length = 2:1:3", "range", (2.0, 1.5, 1.0)),
        ("environment.atmosphere=isa,constant", "list", ("isa", "constant")),
    ],
)
def test_list_and_range_specs(text, kind, values):
    spec = parse_spec(text)
    assert spec.kind == kind and spec.values == values


@pytest.mark.parametrize(
    "text",
    [
        "parachute.reference_area=±10%",
        "parachute.reference_area=+-10%",
        "parachute.reference_area=± 10 %",
    ],
)
def test_band_spec_is_relative_to_the_scenario_value(text, short):
    p = resolve(parse_spec(text), short)
    assert p.nominal == 0.062
    assert p.levels == (0.0558, 0.062, 0.0682)
    assert p.bounds == (0.0558, 0.0682)


def test_band_levels_and_bounds_of_lists(short):
    p = resolve(parse_spec("riser.length=±50%:5"), short)
    assert p.levels == (0.5, 0.75, 1.0, 1.25, 1.5)
    assert resolve(parse_spec("riser.length=1.5,0.5,1"), short).bounds == (0.5, 1.5)
    assert resolve(parse_spec("riser.length=2"), short).bounds is None
    # a solver key without a scenario value takes the backend's documented default
    assert resolve(parse_spec("solver.lagrange.rtol=±50%"), short).nominal == 1e-11


@pytest.mark.parametrize(
    "text, words",
    [
        ("parachute.reference_area", "KEY=SPEC"),
        ("reference_area=1,2", "section.key"),
        ("parachute.reference_area=", "empty"),
        ("parachute.reference_area=0.05:0.08", "start:stop:count"),
        ("parachute.reference_area=0.05:0.08:1", "≥ 2"),
        ("parachute.reference_area=0.05:0.08:2.5", "integer"),
        ("parachute.reference_area=a:0.08:3", "not a finite number"),
        ("parachute.reference_area=0.05:0.05:3", "differ"),
        ("parachute.reference_area=±ten%", "relative band"),
        ("parachute.reference_area=±10", "relative band"),
        ("parachute.reference_area=±0%", "positive"),
        ("parachute.reference_area=±10%:1", "≥ 2"),
        ("parachute.reference_area=0.05,,0.07", "empty item"),
        ("parachute.reference_area=0.05,0.05", "repeated"),
    ],
)
def test_bad_specs_are_one_line_errors_naming_the_key(text, words):
    with pytest.raises(ScenarioError) as err:
        parse_spec(text)
    message = str(err.value)
    assert words in message and "\n" not in message and message.startswith("--vary:")


@pytest.mark.parametrize(
    "text, words",
    [
        ("parachute.no_such_key=1,2", "no such key"),
        ("flight.deploy_time=±10%", "no such key"),  # the verification case has [deployment]
        ("environment.atmosphere=±10%", "numeric"),
        ("projectile.lift_slope_per_rad=±10%", "nonzero"),
        ("solver.nope.rtol=1,2", "unknown backend"),
        ("solver.lagrange.nope=1,2", "unknown setting"),
    ],
)
def test_specs_that_do_not_fit_the_scenario(text, words):
    scenario = load_scenario(VERIFICATION / "no_apparent_mass.toml")
    with pytest.raises(ScenarioError, match=words):
        resolve(parse_spec(text), scenario)


def test_a_key_varied_twice_is_an_error():
    with pytest.raises(ScenarioError, match="twice"):
        parse_specs(["riser.length=1,2", "riser.length=±5%"])


# ----------------------------------------------------------------------------- designs
def test_grid_is_the_full_product_after_the_nominal_case(short):
    design = make_design(short, GRID + ["parachute.mass=0.1,0.2"], "grid")
    cases = design.cases
    assert len(cases) == 1 + 3 * 2 * 2
    assert cases.loc[0, "role"] == "nominal"
    assert design.overrides(0) == {
        "parachute.reference_area": 0.062,
        "riser.length": 1.0,
        "parachute.mass": 0.15,
    }
    combos = {tuple(r) for r in cases.iloc[1:][design.keys].itertuples(index=False)}
    assert len(combos) == 12 and (0.0682, 0.8, 0.2) in combos


def test_oat_moves_one_parameter_at_a_time(short):
    design = make_design(
        short, ["parachute.reference_area=±10%", "riser.length=0.5,1.0,2.0"], "oat"
    )
    cases = design.cases
    assert len(cases) == 1 + 2 + 2  # the nominal levels are not repeated
    for _, row in cases.iloc[1:].iterrows():
        others = [k for k in design.keys if k != row["varied"]]
        for k in others:
            assert row[k] == cases.loc[0, k]


def test_morris_and_sobol_sample_sizes_and_bounds(short):
    vary = GRID + ["parachute.apparent_mass.k11=1.0:1.2:3"]
    morris = make_design(short, vary, "morris", samples=6, seed=3)
    assert len(morris.cases) == 1 + 6 * (3 + 1)
    sobol = make_design(short, vary, "sobol", samples=16, seed=3)
    assert len(sobol.cases) == 1 + 16 * (3 + 2)
    x = sobol.cases.iloc[1:]
    assert x["riser.length"].between(0.8, 1.2).all()
    assert x["parachute.reference_area"].between(0.0558, 0.0682).all()
    assert sobol.digest() == make_design(short, vary, "sobol", samples=16, seed=3).digest()
    assert sobol.digest() != make_design(short, vary, "sobol", samples=16, seed=4).digest()


@pytest.mark.parametrize(
    "method, vary, samples, words",
    [
        ("sobol", ["riser.length=1.0"], 16, "numeric bounds"),
        ("sobol", ["riser.length=±10%"], 24, "power of 2"),
        ("grid", ["riser.length=±10%"], 16, "only morris and sobol"),
        ("morris", ["riser.length=±10%"], 1, "at least 2"),
        ("grid", ["riser.length=abc"], None, "not a number"),
        ("oat", ["environment.atmosphere=isa,1"], None, "not a string"),
    ],
)
def test_bad_designs(short, method, vary, samples, words):
    with pytest.raises(ScenarioError, match=words):
        make_design(short, vary, method, samples)


# ----------------------------------------------------------------------------- outputs
def test_time_to_steady_matches_an_exponential_approach():
    # v = vt + (v0 − vt) e^(−t/τ): |dv/dt| falls through a at t* = τ ln((v0 − vt)/(τ a))
    g, tau, vt, v0, t0 = 9.80665, 1.5, 60.0, 300.0, 61.0
    t = t0 + np.arange(0.0, 20.0, 0.01)
    v = vt + (v0 - vt) * np.exp(-(t - t0) / tau)
    threshold = STEADY_FRACTION * g
    expected = tau * math.log((v0 - vt) / (tau * threshold))
    assert time_to_steady(t, v, t0, threshold) == pytest.approx(expected, abs=2e-3)
    # still decelerating at the stop: no value
    assert math.isnan(time_to_steady(t[:300], v[:300], t0, threshold))


# ----------------------------------------------------------------------------- executors
def test_nominal_case_equals_a_single_crosscheck_run(grid_study, pool, tmp_path):
    # `crosscheck run`, executed in the (already compiled) pool worker
    argv = ["run", str(PAPER), "--set", SHORT[0], "--out", str(tmp_path)]
    assert pool.executor.submit(main, argv).result() == 0
    ev = json.loads((tmp_path / "lagrange.json").read_text())["events"]
    samples = pd.read_csv(tmp_path / "lagrange.csv")
    nominal = grid_study.results.set_index("case").loc[0]
    assert nominal["status"] == "ok"
    assert nominal["peak_tension"] == ev["peak_tension"]["tension"]
    assert nominal["descent_range"] == ev["stop"]["x_b"] - ev["deployment"]["x_b"]
    assert nominal["landing_x"] == ev["stop"]["x_b"]
    assert nominal["landing_x"] > 10_000 > nominal["descent_range"] > 0  # not the same thing
    assert nominal["peak_alpha_deg"] == math.degrees(samples["alpha_b"].abs().max())
    # the short descent stops above 1000 m, still decelerating: no design-point values
    assert "design_altitude" not in ev
    assert math.isnan(nominal["v_design"]) and math.isnan(nominal["t_steady"])


def test_grid_sweep_results_table(grid_study):
    res = grid_study.results
    assert len(res) == 7 and sorted(res["case"]) == list(range(7))
    assert set(res["status"]) == {"ok"} and (res["wall_time"] > 0).all()
    assert list(res.columns[:4]) == ["case", "backend", *GRID_KEYS]
    assert set(DEFAULT_METRICS) <= set(res.columns)
    # physics: a larger canopy pulls harder at deployment (tension rises with drag area)
    grid = res[res["case"] > 0]
    for _, group in grid.groupby("riser.length"):
        ordered = group.sort_values("parachute.reference_area")["peak_tension"].to_numpy()
        assert np.all(np.diff(ordered) > 0)
    out = grid_study.summary.parent
    assert (out / "plots" / "response_lagrange.png").stat().st_size > 0
    assert (out / "plots" / "heatmap_lagrange.png").stat().st_size > 0
    assert "response_lagrange.png" in grid_study.summary.read_text()


def test_dask_local_cluster_gives_the_process_results(grid_study, tmp_path, capsys):
    out = tmp_path / "dask"
    code = main(
        [
            "sweep",
            str(PAPER),
            "--set",
            SHORT[0],
            *sum([["--vary", v] for v in GRID], []),
            "--executor",
            "dask",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-plots",
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert "Dask LocalCluster" in capsys.readouterr().out
    dask = pd.read_parquet(out / "results.parquet")
    columns = ["case", "backend", *GRID_KEYS, *DEFAULT_METRICS, "status"]
    pd.testing.assert_frame_equal(dask[columns], grid_study.results[columns], check_exact=True)
    assert dask["worker"].nunique() == 1
    assert not set(dask["worker"]) & set(grid_study.results["worker"])


# ----------------------------------------------------------------------------- storage
def test_interrupted_sweep_resumes_with_every_case_once(grid_study, pool, short, tmp_path):
    design = make_design(short, GRID, "grid")  # no figures: they are tested on grid_study
    parts = []

    def interrupt(path):
        parts.append(path)
        if len(parts) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(
            short, design, tmp_path, pool, chunk=1, progress=False, plots=False, on_part=interrupt
        )
    store = SweepStore(tmp_path)
    finished = pd.read_parquet(tmp_path / "results.parquet")
    assert len(finished) == 3 and len(store.done()) == 3  # kept, and consolidated
    with pytest.raises(Exception, match="--resume"):
        run_study(short, design, tmp_path, pool, chunk=1, progress=False, plots=False)
    study = run_study(
        short, design, tmp_path, pool, chunk=2, progress=False, plots=False, resume=True
    )
    assert study.run.runs_before == 3 and study.run.runs_computed == 4
    res = study.results
    assert sorted(res["case"]) == list(range(7))
    assert not res.duplicated(["case", "backend"]).any()
    pd.testing.assert_frame_equal(
        res[["case", *DEFAULT_METRICS]], grid_study.results[["case", *DEFAULT_METRICS]]
    )
    # resuming a finished sweep runs nothing
    again = run_study(short, design, tmp_path, pool, progress=False, plots=False, resume=True)
    assert again.run.runs_computed == 0 and len(again.results) == 7
    # a different design is refused
    other = make_design(short, ["riser.length=0.8,1.2"], "grid")
    with pytest.raises(Exception, match="different sweep"):
        run_study(short, other, tmp_path, pool, progress=False, plots=False, resume=True)


def test_a_failing_case_is_recorded_and_the_others_finish(pool, short, tmp_path):
    from crosscheck.sweep.worker import case_rows

    design = make_design(
        short, ["riser.length=0.8,1.5", "solver.lagrange.max_step=1e-16,0.25"], "oat"
    )
    study = run_study(short, design, tmp_path, pool, progress=False)
    res = study.results.set_index("case")
    assert len(res) == 5
    bad_step = res.index[res["solver.lagrange.max_step"] == 1e-16][0]
    assert res.loc[bad_step, "status"] == "failed" and "lagrange" in res.loc[bad_step, "error"]
    assert "\n" not in res.loc[bad_step, "error"]
    good = res.drop([bad_step])
    assert (good["status"] == "ok").all() and good["peak_tension"].notna().all()
    assert study.run.failed == 1
    page = study.summary.read_text()
    assert "Failures: 1" in page and (tmp_path / "plots" / "tornado_lagrange.png").exists()
    # a level outside the key's domain is refused before anything runs (test_sweep_review);
    # a case the scenario refuses all the same (two keys together) is a failed row
    with pytest.raises(ScenarioError, match="gives the level -1 .case 1."):
        make_design(short, ["riser.length=-1,1.5"], "oat")
    (row,) = case_rows(short, {"lagrange": None}, 7, {"riser.length": -1}, ("peak_tension",))
    assert row["status"] == "failed" and "riser.length" in row["error"]
    assert "positive" in row["error"]


# ----------------------------------------------------------------------------- indices
@pytest.fixture(scope="module")
def vertical():
    # deployed at 1200 m so that the descent settles (t_steady ≈ 8 s) before the ground
    return load_scenario(VERIFICATION / "no_apparent_mass.toml", ["deployment.y=1200"])


# In the vertical case α = 0 throughout, so the projectile's lift slope cannot act, while
# the canopy's drag area sets the whole deceleration.
INDICES_VARY = ["parachute.reference_area=±20%", "projectile.lift_slope_per_rad=0:2:3"]
INDICES_METRICS = ["peak_tension", "t_steady", "v_stop"]


def test_sobol_indices_known_answers(pool, vertical, tmp_path):
    design = make_design(vertical, INDICES_VARY, "sobol", samples=32)
    study = run_study(vertical, design, tmp_path, pool, metrics=INDICES_METRICS, progress=False)
    assert (study.results["status"] == "ok").all()
    idx = pd.read_csv(tmp_path / "indices.csv").set_index(["metric", "parameter"])
    for metric in INDICES_METRICS:
        area = idx.loc[(metric, "parachute.reference_area")]
        lift = idx.loc[(metric, "projectile.lift_slope_per_rad")]
        # only the area acts: S1 = ST = 1 up to the estimators' sampling error
        assert area["ST"] > 0.7 and area["S1"] > 0.7, metric
        assert abs(area["S1"] - 1) < 2 * area["S1_conf"], metric
        assert abs(lift["ST"]) < 1e-6 and abs(lift["S1"]) < 1e-6, metric
        assert lift["ST_conf"] < 1e-6 and area["ST_conf"] > 0
    assert (tmp_path / "plots" / "sobol_lagrange.png").exists()


def test_morris_indices_known_answers(pool, vertical, tmp_path):
    design = make_design(vertical, INDICES_VARY, "morris", samples=6)
    study = run_study(
        vertical, design, tmp_path, pool, metrics=INDICES_METRICS, progress=False, plots=False
    )
    idx = pd.read_csv(tmp_path / "indices.csv").set_index(["metric", "parameter"])
    for metric in INDICES_METRICS:
        area = idx.loc[(metric, "parachute.reference_area")]
        lift = idx.loc[(metric, "projectile.lift_slope_per_rad")]
        assert area["trajectories"] == 6
        assert lift["mu_star"] < 1e-9 * area["mu_star"], metric
        assert 0 <= area["mu_star_conf"] < 0.2 * area["mu_star"]
    # drag area up: higher deployment tension, lower landing speed
    mu = idx["mu"]
    assert mu[("peak_tension", "parachute.reference_area")] > 0
    assert mu[("v_stop", "parachute.reference_area")] < 0
    assert "Morris" in study.summary.read_text()


# ----------------------------------------------------------------------------- plots, CLI
def test_spread_plot_shows_every_backend(short, tmp_path):
    design = build_design("grid", [resolve(parse_spec("riser.length=1,2"), short)])
    rows = [
        {
            "case": c,
            "backend": b,
            "riser.length": design.cases.loc[c, "riser.length"],
            "v_design": 80.0 + c + (0.5 if b == "newton" else 0.0),
            "status": "ok",
        }
        for c in design.cases.index
        for b in ("lagrange", "newton")
    ]
    paths = spread(design, pd.DataFrame(rows), ["lagrange", "newton"], ["v_design"], tmp_path)
    assert [p.name for p in paths] == ["spread.png"] and paths[0].stat().st_size > 0


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--vary", "riser.length=1:2"], "start:stop:count"),
        (["--vary", "riser.nope=1,2"], "no such key"),
        (["--vary", "riser.length=1,2", "--backends", "nope"], "unknown backend"),
        (["--vary", "riser.length=1,2", "--metrics", "nope"], "unknown metric"),
        (["--vary", "riser.length=±5%", "--method", "sobol", "--samples", "10"], "power of 2"),
        (["--vary", "riser.length=1," + "9" * 400], "is not a finite number"),
        (["--vary", "riser.length=1:2:²"], "range count must be an integer"),
        (["--vary", "riser.length=1,2", "--seed", "-1"], "--seed"),
        (["--vary", "riser.length=1,2", "--workers", "9" * 400], "CROSSCHECK_MAX_WORKERS"),
        (
            ["--vary", "riser.length=1,2", "--scheduler", "tcp://x:1", "--executor", "processes"],
            "--scheduler needs",
        ),
    ],
)
def test_cli_mistakes_are_one_line_and_exit_2(argv, words, tmp_path, capsys):
    code = main(["sweep", str(PAPER), "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1


def test_the_worker_warm_up_has_a_name_of_its_own():
    # issue 10: backends.lagrange has an integrator helper called warm_up
    import crosscheck.sweep.worker as worker

    assert "warm_up_worker" in worker.__all__ and not hasattr(worker, "warm_up")


# ----------------------------------------------------------------------------- sizes, bad input
BIG = "1" + "0" * 400  # a 400-digit integer


@pytest.mark.parametrize(
    "text, words",
    [
        ("parachute.reference_area=0.05:0.08:²", "range count must be an integer ≥ 2"),
        ("parachute.reference_area=±10%:²", "band levels must be an integer ≥ 2"),
        (f"parachute.reference_area=0.05:{BIG}:3", "is not a finite number"),
        (f"parachute.reference_area=0.05,{BIG}", "is not a finite number"),
        (f"parachute.reference_area=0.05:0.08:{BIG}", "the range count must be an integer"),
        ("parachute.reference_area=0.05:0.08:2000000", "limit of 1000000"),
        ("parachute.reference_area=[[[[[[[[[[[[1]]]]]]]]]]]]", "is not a number"),
    ],
)
def test_bad_counts_and_huge_numbers_are_one_line_errors(text, words, short):
    with pytest.raises(ScenarioError) as err:
        resolve(parse_spec(text), short)
    message = str(err.value)
    assert words in message and "\n" not in message and len(message) < 300


def test_levels_that_coincide_would_duplicate_cases_and_are_refused(short):
    with pytest.raises(ScenarioError, match="gives the level 1.0 twice"):
        resolve(parse_spec("riser.length=1,1.0"), short)
    with pytest.raises(ScenarioError, match="twice"):
        resolve(parse_spec("riser.length=±1e-14%"), short)  # levels round to one value


def test_the_grid_cap_is_exact_where_np_prod_overflowed(short):
    # 4 × 65,536 levels: 2**64 cases, which np.prod gave as 0
    vary = [
        f"{k}=0.5:1.5:65536"
        for k in ("riser.length", "parachute.mass", "projectile.inertia", "parachute.inertia")
    ]
    with pytest.raises(ScenarioError) as err:
        make_design(short, vary, "grid")
    message = str(err.value)
    assert "about 10^19 cases" in message and "limit of 1000000" in message
    assert "CROSSCHECK_MAX_CASES" in message and "\n" not in message


@pytest.mark.parametrize(
    "method, vary, samples",
    [
        ("oat", ["riser.length=0.5:1.5:12"], None),
        ("morris", ["riser.length=±10%", "parachute.mass=±10%"], 4),
        ("sobol", ["riser.length=±10%", "parachute.mass=±10%"], 16),
    ],
)
def test_every_method_is_capped_and_the_cap_can_be_raised(
    method, vary, samples, short, monkeypatch
):
    monkeypatch.setenv("CROSSCHECK_MAX_CASES", "10")
    with pytest.raises(ScenarioError, match="more than the limit of 10; raise it on purpose"):
        make_design(short, vary, method, samples)
    monkeypatch.setenv("CROSSCHECK_MAX_CASES", "100")
    assert len(make_design(short, vary, method, samples).cases) > 10
    monkeypatch.setenv("CROSSCHECK_MAX_CASES", "lots")
    from crosscheck.errors import UsageError

    with pytest.raises(UsageError, match="CROSSCHECK_MAX_CASES = 'lots'"):
        make_design(short, vary, method, samples)


def test_sample_count_and_seed_are_checked_before_sampling(short):
    vary = ["riser.length=±10%"]
    with pytest.raises(ScenarioError, match=r"sobol over 1 parameter gives about 10\^400"):
        make_design(short, vary, "sobol", samples=2**1330)
    with pytest.raises(ScenarioError, match="--seed"):
        make_design(short, vary, "sobol", samples=16, seed=2**40)


def test_workers_start_with_crosscheck_imported_and_nothing_of_the_parent(pool):
    # forked from a server that imported crosscheck's core (crosscheck.processes), not from
    # this process: pytest, imported here, is not in the worker
    from crosscheck.processes import CORE

    from .report_tasks import worker_modules

    modules = set(pool.executor.submit(worker_modules).result())
    assert set(CORE) <= modules
    assert "_pytest" not in modules and "tests.conftest" not in modules
    # numba's CPU target was set up in the server (crosscheck._jit_ready), not left to the
    # worker's first compiled call: its implementations of arrays and linalg are loaded
    assert {"numba.np.arraymath", "numba.np.linalg", "numba.cpython.unicode"} <= modules


def test_too_many_workers_is_refused_before_any_process_starts():
    from crosscheck.sweep.executor import ExecutorError

    with pytest.raises(ExecutorError, match="limit of 256.*CROSSCHECK_MAX_WORKERS"):
        with open_executor("processes", workers=int(BIG)):
            pass


# ----------------------------------------------------------------------------- the design point
def test_v_design_is_the_speed_at_the_scenarios_design_altitude(pool, tmp_path):
    # the short descent (to 1300 m) crosses a design altitude of 1400 m
    scenario = load_scenario(PAPER, [*SHORT, "design.altitude=1400"])
    design = make_design(scenario, ["riser.length=1.0,1.2"], "grid")
    study = run_study(scenario, design, tmp_path / "sweep", pool, progress=False, plots=False)
    res = study.results.set_index("case")
    argv = ["run", str(PAPER), "--set", SHORT[0], "--out", str(tmp_path / "run")]
    assert pool.executor.submit(main, argv).result() == 0
    run = pd.read_csv(tmp_path / "run" / "lagrange.csv")
    y, v = run["y_b"].to_numpy(), run["v_b"].to_numpy()
    i = int(np.nonzero((y[:-1] > 1400) & (y[1:] <= 1400))[0][0])
    expected = v[i] + (y[i] - 1400) / (y[i] - y[i + 1]) * (v[i + 1] - v[i])
    assert res.loc[0, "v_design"] == pytest.approx(expected, abs=1e-3)
    assert res["v_design"].notna().all() and res.loc[2, "v_design"] != res.loc[0, "v_design"]


def test_without_a_design_table_there_is_no_v_design(tmp_path, capsys):
    from crosscheck.sweep.outputs import default_metrics

    scenario = load_scenario(VERIFICATION / "no_apparent_mass.toml")
    assert scenario.design is None and "v_design" not in default_metrics(scenario)
    assert "v_design" in default_metrics(load_scenario(PAPER))
    argv = ["sweep", str(VERIFICATION / "no_apparent_mass.toml"), "--out", str(tmp_path)]
    code = main([*argv, "--vary", "riser.length=1,2", "--metrics", "v_design,peak_tension"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--metrics: metric = 'v_design'" in err and "no [design] table" in err


# ----------------------------------------------------------------------------- the user's files
TINY = ["riser.length=1.0,1.2"]


def _sweep_cli(out, *extra, vary=TINY):
    """The command on a tiny sweep, in one worker process (these tests are about its files
    and its errors; the parallel runs are tested with a pool above)."""
    argv = ["sweep", str(PAPER), "--set", SHORT[0], "--out", str(out), "--no-plots"]
    argv += ["--workers", "1"]
    return main([*argv, *sum([["--vary", v] for v in vary], []), *extra])


def _one_line_error(capsys, *words):
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, err


def test_out_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "f").write_text("mine")
    assert _sweep_cli(tmp_path / "f") == 2
    _one_line_error(capsys, "is a file, not a directory")
    assert (tmp_path / "f").read_text() == "mine"


def test_the_default_output_is_out_sweep_and_the_scenario_name(tmp_path, monkeypatch, capsys):
    """Without --out a sweep writes under out/ (ignored by git), never into a folder of
    the user's; a Monte Carlo study goes beside it."""
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", str(PAPER), "--set", SHORT[0], "--no-plots", "--workers", "1"]
    assert main([*argv, "--vary", TINY[0]]) == 0
    assert (tmp_path / "out" / "sweep" / "zhu_liu_2009" / "sweep.json").is_file()
    mc = ["--method", "montecarlo", "--samples", "2", "--vary", "riser.length=uniform(0.9,1.1)"]
    assert main([*argv, *mc]) == 0
    assert (tmp_path / "out" / "montecarlo" / "zhu_liu_2009" / "sweep.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_task_that_fails_as_a_whole_is_one_line_and_exit_1(tmp_path, capsys, monkeypatch):
    """A worker that died (SweepError) stops the sweep: one error line, exit 1."""
    from crosscheck.sweep import study
    from crosscheck.sweep.runner import SweepError

    def died(*a, **k):
        raise SweepError("a task failed as a whole (BrokenProcessPool: a worker died)")

    monkeypatch.setattr(study, "run_study", died)
    assert _sweep_cli(tmp_path) == 1
    _error_line(capsys, "a task failed as a whole", "a worker died")


def _full_disk(only=None):
    """A write that fails as on a full disk (only for file names starting with ``only``)."""
    import errno

    import pyarrow.parquet as pq

    write = pq.write_table

    def full(table, where, *a, **k):
        if only is None or Path(where).name.lstrip(".").startswith(only):
            raise OSError(errno.ENOSPC, "No space left on device")
        return write(table, where, *a, **k)

    return full


def _error_line(capsys, *words):
    """After the sweep's header line: exactly one error line, no traceback."""
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in errors[0], err


def test_an_out_that_cannot_be_written_is_one_line_before_any_case(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("pyarrow.parquet.write_table", _full_disk())
    assert _sweep_cli(tmp_path / "o") == 2
    _error_line(capsys, "--out", "cannot be written", "No space left on device")
    assert not list((tmp_path / "o").glob("parts/*.parquet"))


def test_a_full_disk_mid_sweep_is_one_line_and_keeps_what_was_written(
    tmp_path, capsys, monkeypatch
):
    """The parts cannot be written (the design could): exit 1, one line that says how to go
    on, and sweep.json and the design stay for --resume."""
    monkeypatch.setattr("pyarrow.parquet.write_table", _full_disk(only="part-"))
    assert _sweep_cli(tmp_path) == 1
    _error_line(capsys, "cannot write", "No space left on device", "--resume")
    assert (tmp_path / "sweep.json").is_file() and (tmp_path / "design.parquet").is_file()
    monkeypatch.undo()
    assert _sweep_cli(tmp_path, "--resume") == 0  # space freed: the study completes
    assert len(pd.read_parquet(tmp_path / "results.parquet")) == 3


def test_a_summary_that_cannot_be_written_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr("crosscheck.sweep.page.atomic_write_text", full)
    assert _sweep_cli(tmp_path) == 1
    _error_line(capsys, "cannot write", "No space left on device", "--resume")
    assert len(pd.read_parquet(tmp_path / "results.parquet")) == 3  # nothing computed is lost


@pytest.mark.parametrize("name", ["summary.html", "indices.csv", "results.parquet", "plots/a.png"])
def test_a_users_file_under_a_sweep_output_name_is_never_overwritten(name, tmp_path, capsys):
    mine = tmp_path / name
    mine.parent.mkdir(parents=True, exist_ok=True)
    mine.write_text("the user's own")
    assert _sweep_cli(tmp_path) == 2
    _one_line_error(capsys, name, "not written by a sweep", "move it away")
    assert mine.read_text() == "the user's own"
    assert not (tmp_path / "sweep.json").exists()  # refused before anything was written


def test_a_sweep_keeps_other_files_and_refuses_its_own_once_changed(pool, short, tmp_path):
    from crosscheck.sweep.store import StoreError

    (tmp_path / "thesis.tex").write_text("mine")
    design = make_design(short, TINY, "oat")
    study = run_study(short, design, tmp_path, pool, progress=False)
    assert (tmp_path / "thesis.tex").read_text() == "mine"
    recorded = json.loads((tmp_path / "sweep.json").read_text())["files"]
    assert {"summary.html", "indices.csv", "results.parquet", "design.parquet"} <= set(recorded)
    assert "plots/tornado_lagrange.png" in recorded
    # resuming the same sweep rewrites its own files...
    again = run_study(short, design, tmp_path, pool, progress=False, resume=True)
    assert again.run.runs_computed == 0 and study.summary.exists()
    # ... but not one the user has edited since
    study.summary.write_text("my notes on the sweep")
    with pytest.raises(StoreError, match="summary.html not written by a sweep there"):
        run_study(short, design, tmp_path, pool, progress=False, resume=True)
    assert study.summary.read_text() == "my notes on the sweep"


def test_parts_without_sweep_json_carry_their_sweeps_digest(pool, short, tmp_path, capsys):
    design = make_design(short, TINY, "grid")
    run_study(short, design, tmp_path, pool, progress=False, plots=False)
    (tmp_path / "sweep.json").unlink()
    for name in ("results.parquet", "results.csv", "design.parquet", "summary.html"):
        (tmp_path / name).unlink()
    # another sweep does not take these parts as its own
    assert _sweep_cli(tmp_path, "--resume", vary=["riser.length=1.0,1.4"]) == 2
    _one_line_error(capsys, "a part of another sweep", "choose another --out")
    # the same sweep continues from them
    again = run_study(short, design, tmp_path, pool, progress=False, plots=False, resume=True)
    assert again.run.runs_computed == 0 and len(again.results) == 3


@pytest.mark.parametrize("damage", ["truncate", "empty", "manifest"])
def test_corrupt_parts_and_sweep_json_are_one_line_errors(damage, pool, short, tmp_path, capsys):
    design = make_design(short, TINY, "grid")
    run_study(short, design, tmp_path, pool, progress=False, plots=False)
    part = sorted((tmp_path / "parts").glob("part-*.parquet"))[0]
    if damage == "truncate":
        part.write_bytes(part.read_bytes()[:100])
    elif damage == "empty":
        part.write_bytes(b"")
    else:
        (tmp_path / "sweep.json").write_text('{"identity": {"meth')
    assert _sweep_cli(tmp_path, "--resume") == 2
    if damage == "manifest":
        _one_line_error(capsys, "sweep.json: corrupt sweep manifest")
    else:
        _one_line_error(capsys, part.name, "corrupt or truncated sweep part", "move it out")


# ----------------------------------------------------------------------------- limits in time
class _Looping:
    """A backend that never finishes, checking the deadline as the integrator's loop does."""

    name = "looping"

    def run(self, scenario):
        from crosscheck import deadline

        while True:
            deadline.check()


class _Quick:
    """A backend that returns at once a trajectory with one event."""

    name = "quick"

    def run(self, scenario):
        from crosscheck.trajectory import COLUMNS, Trajectory

        data = pd.DataFrame({c: [0.0, 1.0] for c in COLUMNS})
        return Trajectory(data, {"events": {"peak_tension": {"tension": 42.0}}, "warnings": []})


def test_a_run_past_its_time_limit_fails_in_one_line_and_the_sweep_goes_on(short, monkeypatch):
    import crosscheck.sweep.worker as worker

    fakes = {"looping": _Looping(), "quick": _Quick()}
    monkeypatch.setattr(worker, "get_backend", fakes.__getitem__)
    monkeypatch.setattr(worker, "_CONTEXTS", {})
    chunk = worker.Chunk(
        short.to_dict(),
        short.source,
        ("peak_tension",),
        ((1, {"riser.length": 1.2}, ("looping", "quick")), (2, {}, ("looping", "quick"))),
        timeout=0.05,
    )
    rows = worker.run_chunk(chunk)  # the warm-up of "looping" is bounded too
    by = {(r["case"], r["backend"]): r for r in rows}
    assert len(rows) == 4
    for case in (1, 2):
        late, ok = by[(case, "looping")], by[(case, "quick")]
        assert late["status"] == "failed" and math.isnan(late["peak_tension"])
        assert late["error"] == "looping: did not finish within the time limit of 0.05 s"
        assert ok["status"] == "ok" and ok["peak_tension"] == 42.0


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_timeout_must_be_a_positive_number(value, tmp_path, capsys):
    assert _sweep_cli(tmp_path, "--timeout", value) == 2
    _one_line_error(capsys, "--timeout", "positive number of seconds")


PARENT = """
import sys, time
from crosscheck.sweep.executor import open_executor
with open_executor("processes", workers=1) as pool:
    pid = pool.executor.submit(__import__("os").getpid).result()
    print(pid, flush=True)
    pool.executor.submit(time.sleep, 600).result()
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not __import__("os").path.isdir("/proc"), reason="needs /proc")
def test_workers_exit_when_the_sweep_process_is_killed(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    env = {**os.environ, "PYTHONPATH": str(PAPER.parents[1])}
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        worker = int(parent.stdout.readline())
        assert _alive(worker)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        # the watchdog polls every 0.5 s; the generous bound only guards against a hang
        for _ in range(1200):
            if not _alive(worker):
                break
            time.sleep(0.05)
        assert not _alive(worker), "the worker outlived the sweep's process"
    finally:
        parent.kill()
        if _alive(worker if "worker" in locals() else -1):
            os.kill(worker, signal.SIGKILL)


# ----------------------------------------------------------------------------- summary, units
def _indices(method, rows):
    from crosscheck.sweep.design import Design

    design = Design(method, (), pd.DataFrame(), 8, 1)
    frame = pd.DataFrame([{"backend": "lagrange", "metric": "v_stop", **r} for r in rows])
    return design, frame


@pytest.mark.parametrize(
    "s1, conf, words",
    [
        (1.48, 0.1, "S1(a) = 1.48 ± 0.1 outside [0, 1] by more than the 95% interval"),
        (-0.05, 0.02, "S1(a) = -0.05 ± 0.02 outside [0, 1]"),
        (0.5, 0.3, "intervals wider than ±0.2: S1(a) = 0.5 ± 0.3"),
        (1.48, 0.67, "intervals wider than ±0.2: S1(a) = 1.48 ± 0.67"),
        (1.02, 0.05, None),  # above 1, but within its interval: sampling error
    ],
)
def test_sobol_warnings(s1, conf, words):
    from crosscheck.sweep.indices import index_warnings

    design, frame = _indices(
        "sobol", [{"parameter": "a", "S1": s1, "S1_conf": conf, "ST": 0.5, "ST_conf": 0.01}]
    )
    lines = index_warnings(design, frame)
    if words is None:
        assert lines == []
    else:
        assert len(lines) == 1 and words in lines[0] and "too few samples (--samples 8)" in lines[0]


def test_morris_warns_of_wide_intervals():
    from crosscheck.sweep.indices import index_warnings

    row = {"parameter": "a", "mu": 1.0, "mu_star": 1.0, "sigma": 0.1}
    design, wide = _indices("morris", [{**row, "mu_star_conf": 0.8}])
    assert "wider than 50% of μ*" in index_warnings(design, wide)[0]
    design, narrow = _indices("morris", [{**row, "mu_star_conf": 0.1}])
    assert index_warnings(design, narrow) == []


def test_a_sobol_sweep_of_8_samples_warns_in_the_summary(pool, vertical, tmp_path):
    # issue 16: --samples 8 gave S1 = 1.48 for the canopy area with no warning
    design = make_design(vertical, INDICES_VARY, "sobol", samples=8)
    study = run_study(
        vertical, design, tmp_path, pool, metrics=["v_stop"], progress=False, plots=False
    )
    s1 = study.indices.set_index("parameter").loc["parachute.reference_area", "S1"]
    assert s1 > 1.2  # the estimator's artefact this warning is for
    assert len(study.warnings) == 1 and "too few samples (--samples 8)" in study.warnings[0]
    page = study.summary.read_text()
    assert "cannot be trusted" in page and "dimensionless fractions" in page
    assert list(study.indices.columns[:3]) == ["backend", "metric", "index_unit"]
    assert set(study.indices["index_unit"]) == {"1"}


def test_text_columns_are_left_aligned_and_parameters_have_units(grid_study):
    page = grid_study.summary.read_text()
    assert '<td class="text">parachute.reference_area</td><td class="text">m²</td>' in page
    assert '<td class="num">' in page and ".text { text-align: left; }" in page


def test_every_numeric_scenario_key_has_a_unit():
    from crosscheck.scenario import _SCHEMA
    from crosscheck.sweep.units import PARAMETER_UNITS, parameter_label

    numeric = {
        f"{section}.{key}"
        for section, table in _SCHEMA.items()
        for key, (kind, _) in table.items()
        if kind in ("float", "floats")
    }
    assert numeric == set(PARAMETER_UNITS)
    assert parameter_label("riser.length") == "riser.length (m)"
    assert parameter_label("parachute.apparent_mass.k11") == "parachute.apparent_mass.k11 (–)"
    assert parameter_label("solver.lagrange.rtol") == "solver.lagrange.rtol"


def test_sweep_help_shows_single_percent_signs(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    out = capsys.readouterr().out
    assert "±10%" in out and "%%" not in out and "--timeout" in out
