"""Parameter studies: grid verdicts against direct calls, the stability boundary against the
gain margin, executors (serial, process pool, Dask) giving the same result, Monte Carlo
reproducibility and Wilson intervals, recorded failures, early errors, the CLI handlers."""

import concurrent.futures as cf
import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from eha_lti import cli, loops, stability, studies
from eha_lti.cli.studies import parse_tolerance, parse_vary
from eha_lti.montecarlo import DEFAULT_TOLERANCES, monte_carlo, wilson_interval
from eha_lti.parameters import EHAParameters
from eha_lti.plots import map_plot
from eha_lti.studies import grid_study

P = EHAParameters()
# A small conventional grid used by the executor tests (every column, limit cycles on).
SMALL_VARY = {"KposConv": [5e4, 2e5, 4e5], "Kp": [30.0, 41.87]}


@pytest.fixture(scope="module")
def small_serial():
    return grid_study(P, "conventional", SMALL_VARY, executor="serial")


class _NoWork(cf.Executor):
    """An executor that fails the test if any work reaches it."""

    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError("work was submitted although the input is invalid")


class _LostWorker(cf.Executor):
    """An executor whose every task fails as a whole (a worker lost)."""

    def submit(self, fn, /, *args, **kwargs):
        fut = cf.Future()
        fut.set_exception(RuntimeError("worker lost"))
        return fut


# ----------------------------------------------------------------------------- grid
def test_grid_verdicts_equal_direct_calls():
    kpos = np.linspace(1e5, 4e5, 4)
    kinner = [0.0, 0.9, 1.5]
    s = grid_study(P, "mil", {"KposMIL": kpos, "Kinner": kinner}, cuts=(),
                   limit_cycles=False, executor="serial")
    assert s.shape == (4, 3) and s.names == ("KposMIL", "Kinner")
    assert [r["index"] for r in s.rows] == list(range(12))
    verdicts, max_re = s.grid("verdict"), s.grid("max_real_pole")
    for i, kp in enumerate(kpos):
        for j, ki in enumerate(kinner):
            v = stability.verdict(loops.closed_loop_poles(EHAParameters(KposMIL=kp, Kinner=ki),
                                                      "mil"))
            assert verdicts[i, j] == v.verdict
            assert max_re[i, j] == v.max_real_pole  # the same computation: exactly equal
    # both outcomes occur on this grid, so the comparison is not vacuous
    assert {"marginal", "unstable"} <= set(verdicts.ravel())
    assert not s.errors


def test_boundary_along_kposconv_matches_gain_margin():
    # The conventional P loop: the closed loop goes unstable at KposConv·GM of the position
    # cut (the gain by which the loop may grow), to within the grid spacing.
    m = stability.margins(P, "conventional", "position")
    expected = P.KposConv * m.gm
    kpos = np.linspace(5e4, 6e5, 45)
    s = grid_study(P, "conventional", {"KposConv": kpos}, cuts=["position"],
                   limit_cycles=False, executor="serial")
    stable = s.column("verdict") == "stable"
    assert stable[0] and not stable[-1]
    k = int(np.argmin(stable))  # first unstable point
    assert np.all(stable[:k]) and not np.any(stable[k:])  # one boundary
    spacing = kpos[1] - kpos[0]
    located = 0.5 * (kpos[k - 1] + kpos[k])
    assert abs(located - expected) <= spacing
    # From the definition of the gain margin of a P loop: KposConv·GM is the same boundary
    # at every stable point (GM scales as 1/KposConv); 1e-6 for the Brent refinement.
    kg = kpos[stable] * s.column("gm_position")[stable]
    np.testing.assert_allclose(kg, expected, rtol=1e-6)


def test_columns_and_limit_cycles(small_serial):
    s = small_serial
    assert s.cuts == ("speed", "position", "backlash")
    for cut in s.cuts:
        assert {f"gm_{cut}", f"gm_db_{cut}", f"pm_deg_{cut}", f"sm_{cut}"} <= set(s.columns)
    r = s.rows[0]
    ref = stability.margins(EHAParameters(KposConv=5e4, Kp=30.0), "conventional", "backlash")
    assert r["gm_backlash"] == ref.gm and r["pm_deg_backlash"] == ref.pm_deg
    assert r["gm_db_backlash"] == pytest.approx(20 * math.log10(ref.gm))
    for row in s.rows:
        assert isinstance(row["lc_count"], int) and row["lc_count"] >= 0
        if row["lc_count"] == 0:
            assert math.isnan(row["lc_amplitude_over_b"]) and row["lc_stable"] is None
        else:
            assert row["lc_amplitude_over_b"] > 1 and row["lc_omega"] > 0
    # the point most beyond the boundary is predicted to oscillate
    assert any(row["lc_count"] for row in s.rows)


def test_reading_fields_vary(tmp_path):
    s = grid_study(P, "mil", {"ginner": ["printed", "pi", "gain"], "inner_sign": ["+1", -1]},
                   cuts=(), limit_cycles=False, executor="serial")
    assert s.axes == (("printed", "pi", "gain"), (1, -1))
    v = s.grid("verdict")
    for i, g in enumerate(s.axes[0]):
        for j, sign in enumerate(s.axes[1]):
            ref = stability.verdict(loops.closed_loop_poles(EHAParameters(ginner=g,
                                                                      inner_sign=sign), "mil"))
            assert v[i, j] == ref.verdict
    fig = map_plot(s)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["printed", "pi", "gain"]
    # words on both axes: cells only, no boundary and no contours
    assert [type(c).__name__ for c in ax.collections] == ["QuadMesh"]
    fig.savefig(tmp_path / "readings.png")
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_map_plot_accepts_ax_and_draws_contours(small_serial, tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert map_plot(small_serial, ax=ax) is fig
    mesh = ax.collections[0]
    assert mesh.get_array().shape == (2, 3)  # (len(Kp), len(KposConv))
    assert ax.get_xlabel() == "KposConv [(rad/s)/m]" and ax.get_ylabel() == "Kp [V·s/rad]"
    # the grid straddles the stability boundary: its contour (a solid black line) is drawn
    contour_sets = [c for c in ax.collections if type(c).__name__ == "QuadContourSet"]
    assert any(list(c.get_linestyles())[0][1] is None for c in contour_sets)
    fig2 = map_plot(small_serial, ax=Figure().add_subplot(), color="max_real_pole",
                    contours=None)
    dashed = [c for c in fig2.axes[0].collections if type(c).__name__ == "QuadContourSet"
              and list(c.get_linestyles())[0][1] is not None]
    assert dashed == []
    one_d = grid_study(P, "conventional", {"KposConv": [5e4, 4e5]}, cuts=(),
                       limit_cycles=False, executor="serial")
    strip = map_plot(one_d, ax=Figure().add_subplot())
    assert strip.axes[0].collections[0].get_array().shape == (1, 2)
    with pytest.raises(ValueError, match="color must be 'verdict' or one of"):
        map_plot(small_serial, ax=ax, color="nope")
    with pytest.raises(ValueError, match="'lc_stable' is not numeric"):
        map_plot(small_serial, ax=ax, color="lc_stable")


def test_simulation_column():
    # 1 s of the nonlinear model at the paper's gain and at twice the linear boundary
    s = grid_study(P, "conventional", {"KposConv": [7.5e4, 6e5]}, cuts=(),
                   limit_cycles=False, simulate={"duration": 1.0}, executor="serial")
    assert not s.errors
    settled, beyond = s.rows
    assert settled["sim_diverged"] is False and settled["sim_oscillating"] is False
    assert beyond["sim_sustained"] is True and beyond["sim_omega"] > 0
    assert beyond["sim_amplitude_over_b"] == pytest.approx(beyond["sim_amplitude"] / P.b)


def test_failing_point_is_recorded(monkeypatch):
    real = stability.cut_margins

    def flaky(params, config, cuts=None, Gb=1.0, compiled=False):
        if params.KposConv == 2e5:
            raise RuntimeError("injected failure")
        return real(params, config, cuts, Gb, compiled)

    monkeypatch.setattr(stability, "cut_margins", flaky)
    s = grid_study(P, "conventional", {"KposConv": [5e4, 2e5, 4e5]}, cuts=["position"],
                   limit_cycles=False, executor="serial")
    assert len(s.rows) == 3
    assert [r["error"] for r in s.rows] == [None, "RuntimeError: injected failure", None]
    assert math.isnan(s.rows[1]["gm_position"]) and not math.isnan(s.rows[0]["gm_position"])
    assert s.errors == [s.rows[1]]


def test_failing_task_records_every_point():
    s = grid_study(P, "conventional", {"KposConv": [5e4, 2e5, 4e5]}, cuts=(),
                   limit_cycles=False, executor=_LostWorker(), chunk_size=2)
    assert [r["error"] for r in s.rows] == ["RuntimeError: worker lost"] * 3
    assert s.verdict_counts() == {"stable": 0, "marginal": 0, "unstable": 0, "failed": 3}


# ----------------------------------------------------------------------------- executors
def test_process_pool_equals_serial(small_serial):
    # a local process pool of 2 workers, one point per task so that the tasks finish in any
    # order and are reassembled by index
    pooled = grid_study(P, "conventional", SMALL_VARY, executor=2, chunk_size=1)
    assert pooled == small_serial
    assert pooled.rows[0] is not small_serial.rows[0]


def test_default_executor_is_a_process_pool(monkeypatch):
    from eha_lti import _executors

    monkeypatch.setattr(_executors, "available_cpus", lambda: 4)
    assert _executors.resolve_executor(None, 10) == ("pool", True, 4)
    assert _executors.resolve_executor(None, 1) == (None, False, 1)  # one point: in-process
    assert _executors.resolve_executor("serial", 10) == (None, False, 1)
    assert _executors.resolve_executor(1, 10) == (None, False, 1)
    assert _executors.resolve_executor(1000, 10) == ("pool", True, 4)  # capped at the CPUs
    monkeypatch.setattr(_executors, "available_cpus", lambda: 1)
    assert _executors.resolve_executor(None, 10) == (None, False, 1)


def test_default_executor_is_serial_below_the_break_even(monkeypatch):
    # The pool pays when the serial time T satisfies T (1 - 1/w) > the pool's start-up.
    from eha_lti import _executors

    monkeypatch.setattr(_executors, "available_cpus", lambda: 2)
    startup = _executors.POOL_STARTUP_SECONDS
    cost = 0.05  # [s] a point
    break_even = 2 * startup / cost  # points: T/2 = startup
    below, above = int(break_even) - 1, int(break_even) + 2
    assert _executors.resolve_executor(None, below, cost) == (None, False, 1)
    assert _executors.resolve_executor(None, above, cost) == ("pool", True, 2)
    # an explicit worker count is obeyed whatever the estimate
    assert _executors.resolve_executor(2, below, cost) == ("pool", True, 2)


def test_pool_refused_when_main_program_is_not_a_file(monkeypatch):
    # python - <<EOF: spawned workers could not re-import "<stdin>"; refused before any work.
    import sys

    monkeypatch.setattr(sys.modules["__main__"], "__file__", "<stdin>", raising=False)
    with pytest.raises(ValueError, match=r"executor: the default process pool cannot start "
                                         r"here.*'<stdin>'.*executor='serial'"):
        studies.grid_study(P, "conventional", {"KposConv": [5e4, 6e4]}, cuts=(),
                           limit_cycles=False, executor=2)
    # serial, a user's executor and a single point are unaffected
    assert studies.grid_study(P, "conventional", {"KposConv": [5e4, 6e4]}, cuts=(),
                              limit_cycles=False, executor="serial").verdict_counts()[
        "stable"] == 2


def test_dask_local_cluster_equals_serial(small_serial):
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        result = grid_study(P, "conventional", SMALL_VARY, executor=client.get_executor(),
                            chunk_size=2)
    assert result == small_serial


def test_progress_bar(capsys):
    grid_study(P, "conventional", {"KposConv": [5e4, 1e5]}, cuts=(), limit_cycles=False,
               executor="serial", progress=True)
    assert "2/2" in capsys.readouterr().err
    grid_study(P, "conventional", {"KposConv": [5e4, 1e5]}, cuts=(), limit_cycles=False,
               executor="serial")  # progress=None: stderr is not a terminal under pytest
    assert capsys.readouterr().err == ""


def test_csv_and_records(small_serial, tmp_path):
    path = tmp_path / "grid.csv"
    small_serial.to_csv(path)
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and tuple(rows[0]) == small_serial.columns
    assert float(rows[2]["gm_position"]) == small_serial.rows[2]["gm_position"]  # exact
    assert rows[0]["error"] == ""
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind
    recs = small_serial.to_records()
    json.dumps(recs, allow_nan=False)  # non-finite numbers are null
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="to_pandas needs pandas"):
            small_serial.to_pandas()
    else:
        assert small_serial.to_pandas().shape == (6, len(small_serial.columns))


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("vary,message", [
    ({"KposMil": [1e5]}, r"vary: unknown parameter 'KposMil'; did you mean KposMIL"),
    ({"KposMIL": []}, r"vary\['KposMIL'\] \[\(rad/s\)/m\] must hold at least 1 value"),
    ({"KposMIL": [5e5, 1e5, 1e4]}, r"must be strictly increasing; got a reversed range"),
    ({"KposMIL": [1e4, 1e4]}, r"must be strictly increasing; got 10000 after 10000"),
    ({"KposMIL": [1e4, np.nan]}, r"must hold finite numbers; got nan at position 1"),
    ({"KposMIL": [1e4], "Kinner": [0.5], "KB": [1.0]}, r"vary must name 1 or 2 parameters"),
    ({}, r"vary must be a mapping of 1 or 2"),
    ({"M": [-1.0, 20.0]}, r"vary\['M'\]: parameter M \[kg\] must be a finite number > 0"),
    ({"ginner": ["printed", "foo"]}, r"vary\['ginner'\]: parameter ginner must be one of"),
    ({"ginner": ["pi", "pi"]}, r"must not repeat a value"),
])
def test_bad_vary(vary, message):
    with pytest.raises(ValueError, match=message):
        grid_study(P, "mil", vary, executor=_NoWork())


@pytest.mark.parametrize("kwargs,message", [
    ({"config": "pid"}, r"config must be one of speed, conventional, mil; got 'pid'"),
    ({"cuts": ["inner"], "config": "conventional"}, r"cuts must be among speed, position"),
    ({"executor": "threads"}, r"executor must be a concurrent.futures.Executor"),
    ({"executor": 0}, r"executor as a worker count must be >= 1"),
    ({"simulate": {"duraton": 1.0}}, r"unknown option 'duraton'.*did you mean duration"),
    ({"simulate": {"dt": 2.0}}, r"simulate: dt \[s\] must satisfy 0 < dt <= duration = 1"),
    ({"simulate": {"demand": "ramp:1"}}, r"simulate: .*ramp"),
    ({"simulate": {"window": (0.5, 2.0)}}, r"simulate: window \[s\] must satisfy"),
    ({"simulate": True, "config": "speed"}, r"simulate=True needs config conventional or mil"),
    ({"progress": "yes"}, r"progress must be True, False or None"),
    ({"chunk_size": 0}, r"chunk_size must be an integer >= 1"),
])
def test_bad_options(kwargs, message):
    args = {"config": "mil", "executor": _NoWork(), **kwargs}
    with pytest.raises(ValueError, match=message):
        grid_study(P, args.pop("config"), {"B": [2000.0]}, **args)


def test_unused_parameter_warns():
    with pytest.warns(UserWarning, match="Kinner is not used by the conventional loop"):
        grid_study(P, "conventional", {"Kinner": [0.5]}, cuts=(), limit_cycles=False,
                   executor="serial")


# ----------------------------------------------------------------------------- Monte Carlo
def test_monte_carlo_reproducible_from_seed():
    kw = {"n": 24, "limit_cycles": False, "executor": "serial"}
    a = monte_carlo(P, "mil", seed=3, **kw)
    b = monte_carlo(P, "mil", seed=3, tol=dict(reversed(DEFAULT_TOLERANCES.items())),
                    **kw)
    c = monte_carlo(P, "mil", seed=4, **kw)
    assert a == b
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)
    assert a.names == ("B", "L", "beta_e", "xi")
    rel = a.samples / np.array([a.nominal[n] for n in a.names]) - 1
    assert np.all(np.abs(rel) <= 0.10) and np.max(np.abs(rel)) > 0.05  # uniform ±10 %
    for i in (0, 7):  # each sample's verdict is the direct one
        q = EHAParameters(**dict(zip(a.names, a.samples[i], strict=True)))
        assert a.verdicts[i] == stability.verdict(loops.closed_loop_poles(q, "mil")).verdict
    for p in (a.p_unstable, a.p_not_stable):
        assert 0 <= p.low <= p.estimate <= p.high <= 1 and p.n == 24
    assert a.p_limit_cycle is None


def test_monte_carlo_with_limit_cycles_and_normal():
    r = monte_carlo(P, "conventional", n=6, seed=1, tol={"beta_e": 0.1},
                    distribution="normal", executor="serial")
    assert r.samples.shape == (6, 1)
    assert r.p_limit_cycle is not None and r.p_limit_cycle.n == 6
    assert 0 <= r.p_limit_cycle.low <= r.p_limit_cycle.estimate <= r.p_limit_cycle.high <= 1
    assert r.verdict_counts()["failed"] == 0
    json.dumps(r.summary(), allow_nan=False)


def _mil_damping_boundary():
    """B below which the MIL loop's poles off the origin cross into the right half-plane:
    Brent's method on the largest real part of the closed-loop eigenvalues."""
    from scipy.optimize import brentq

    def moving_max(B):
        poles = np.linalg.eigvals(loops.closed_loop(dataclasses.replace(P, B=B), "mil").A)
        moving = poles[np.abs(poles) > 1e-9 * np.abs(poles).max()]
        return float(moving.real.max())

    return brentq(moving_max, 0.9 * P.B, P.B, xtol=1e-9 * P.B)


def test_monte_carlo_probability_matches_exact_uniform_share():
    # B uniform on ±10 % around the default: the MIL loop is unstable exactly for
    # B < B_crit, with probability (B_crit/B0 - 0.9)/0.2; the estimate must cover it.
    b_crit = _mil_damping_boundary()
    exact = (b_crit / P.B - 0.9) / 0.2
    assert 0.3 < exact < 0.6  # the default design sits about 1 % above the boundary
    r = monte_carlo(P, "mil", n=400, seed=5, tol={"B": 0.10}, limit_cycles=False,
                    executor="serial")
    assert r.p_unstable.n == 400
    assert r.p_unstable.low <= exact <= r.p_unstable.high, (r.p_unstable, exact)
    # and sample by sample: unstable exactly when the drawn B is below the boundary
    B = r.samples[:, list(r.names).index("B")]
    np.testing.assert_array_equal(r.verdicts == "unstable", B < b_crit)
    assert set(r.verdicts[B > b_crit]) == {"marginal"}  # the structural pole at 0


@pytest.mark.parametrize("count,n", [(0, 10), (3, 10), (10, 10), (81, 263)])
def test_wilson_interval_from_definition(count, n):
    # The Wilson interval inverts the score test: its ends p solve |p̂ - p| = z·sqrt(p(1-p)/n)
    w = wilson_interval(count, n, 0.95)
    z = 1.959963984540054
    p_hat = count / n
    assert w.estimate == p_hat and w.low <= p_hat <= w.high
    for p in (w.low, w.high):
        assert abs(p_hat - p) == pytest.approx(z * math.sqrt(p * (1 - p) / n), abs=1e-12)
    if count == 0:
        assert w.low == 0 and w.high == pytest.approx(z * z / (n + z * z))


@pytest.mark.parametrize("kwargs,message", [
    ({"tol": {"B": 1.5}}, r"tol: sample \d+ of 200 .* parameter B \[N·s/m\] must be a finite "
                          r"number > 0; got -"),
    ({"tol": {"M": 0.5}, "distribution": "normal"}, r"parameter M \[kg\] must be a finite"),
    ({"tol": {"betae": 0.1}}, r"tol: unknown parameter 'betae'; did you mean beta_e"),
    ({"tol": {"ginner": 0.1}}, r"ginner is a reading variant"),
    ({"tol": {"B": -0.1}}, r"tol\['B'\] must be a finite relative tolerance >= 0"),
    ({"distribution": "cauchy"}, r"distribution must be one of uniform, normal"),
    ({"n": 0}, r"n must be an integer >= 1; got 0"),
    ({"seed": -1}, r"seed must be an integer >= 0"),
    ({"confidence": 1.5}, r"confidence must be a finite number > 0 and < 1"),
])
def test_monte_carlo_bad_input_before_work(kwargs, message):
    args = {"n": 200, "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=message):
        monte_carlo(P, "mil", executor=_NoWork(), **args)


# ----------------------------------------------------------------------------- CLI
def _run(argv):
    """The command through the CLI's entry point, as the shell runs it."""
    return cli.main(argv)


def test_cli_study_writes_csv_and_plot(capsys, tmp_path):
    csv_path, png_path = tmp_path / "map.csv", tmp_path / "map.png"
    argv = ["study", "--config", "conventional", "--vary", "KposConv=5e4:4e5:3",
            "--vary", "Kp=30:41.87:2", "--workers", "1", "--csv", str(csv_path),
            "--plot", str(png_path)]
    assert _run(argv) == 0
    out = capsys.readouterr().out
    assert "readings: ginner=printed" in out and "6 points in" in out
    assert "S stable, m marginal, U unstable" in out
    with csv_path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and {r["verdict"] for r in rows} == {"stable", "unstable"}
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    assert matplotlib.image.imread(png_path).ndim == 3  # a whole, readable PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.csv", "map.png"]


def test_cli_study_json_1d(capsys):
    assert _run(["study", "--config", "conventional", "--vary", "KposConv=7.5e4:7.5e4:1",
                 "--cut", "position", "--no-limit-cycles", "--json", "--workers", "1"]) == 0
    data = json.loads(capsys.readouterr().out)["results"]
    assert data["vary"] == {"KposConv": [75000.0]} and data["cuts"] == ["position"]
    m = stability.margins(P, "conventional", "position")
    assert data["rows"][0]["gm_position"] == pytest.approx(m.gm)
    assert data["rows"][0]["verdict"] == "stable"


def test_cli_study_simulate_matches_direct_simulation(capsys, tmp_path):
    # The sim columns of `study --simulate` against simulate() + measure_oscillation called
    # directly on the same parameters (0.5 s of the square demand, second half measured).
    from eha_lti.oscillation import measure_oscillation
    from eha_lti.simulate import simulate

    csv_path = tmp_path / "sim.csv"
    assert _run(["study", "--config", "conventional", "--vary", "KposConv=7.5e4,6e5",
                 "--cut", "position", "--no-limit-cycles", "--simulate", "square:1e-4:2",
                 "--duration", "0.5", "--workers", "1", "--csv", str(csv_path)]) == 0
    out = capsys.readouterr().out
    assert "simulation: yes" in out and "sim θm/b" in out
    with csv_path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["sim_oscillating"] for r in rows] == ["False", "True"]  # both branches below
    for row, K in zip(rows, (7.5e4, 6e5), strict=True):
        p = dataclasses.replace(P, KposConv=K)
        osc = measure_oscillation(simulate(p, "conventional", "square:1e-4:2", duration=0.5,
                                           output_dt=1e-4), "theta_m", (0.25, 0.5))
        assert row["sim_oscillating"] == str(osc.oscillating)
        if osc.oscillating:
            assert float(row["sim_amplitude"]) == pytest.approx(osc.amplitude, rel=1e-12)
            assert float(row["sim_omega"]) == pytest.approx(osc.omega, rel=1e-12)


def test_cli_study_readings_table(capsys):
    assert _run(["study", "--config", "mil", "--vary", "ginner=printed,pi,gain",
                 "--inner-sign", "-1", "--cut", "position", "--no-limit-cycles"]) == 0
    out = capsys.readouterr().out
    assert "inner_sign=-1" in out and "ginner in {printed, pi, gain}" in out
    assert "GM position [dB]" in out


def test_cli_montecarlo(capsys, tmp_path):
    argv = ["montecarlo", "--config", "conventional", "--n", "5", "--seed", "1", "--tol",
            "beta_e=10%", "--tol", "L=0.1", "--workers", "1", "--csv",
            str(tmp_path / "mc.csv")]
    assert _run(argv) == 0
    out = capsys.readouterr().out
    assert "5 samples, seed 1, uniform: L ±10 %, beta_e ±10 %" in out
    assert "P(unstable) = 0 [0, 0.4345] (95% Wilson, 0/5)" in out
    assert "P(limit cycle) =" in out
    assert (tmp_path / "mc.csv").read_text(encoding="utf-8").count("\n") == 6
    assert _run(argv[:-2] + ["--json", "--no-limit-cycles"]) == 0
    data = json.loads(capsys.readouterr().out)["results"]
    assert data["n"] == 5 and data["tol"] == {"L": 0.1, "beta_e": 0.1}
    assert data["p_limit_cycle"] is None and data["verdicts"]["stable"] == 5


@pytest.mark.parametrize("argv,message", [
    (["study", "--vary", "KposMIL=5e5:1e4:50"], "START must be < STOP when COUNT > 1"),
    (["study", "--vary", "KposMIL=1e4:5e5:0"], "COUNT must be an integer >= 1"),
    (["study", "--vary", "KposMIL=1e4:5e5"], "expected START:STOP:COUNT"),
    (["study", "--vary", "Kposmil=1:2:3"], "unknown parameter 'Kposmil'; did you mean KposMIL"),
    (["study", "--vary", "ginner=printed,foo"], "parameter ginner must be one of"),
    (["study", "--vary", "KposMIL"], "--vary expects NAME=START:STOP:COUNT"),
    (["study", "--vary", "KposMIL=1:2:2", "--vary", "KposMIL=3:4:2"], "given twice"),
    (["study", "--vary", "KposMIL=1:2:2", "--vary", "Kinner=0:1:2", "--vary", "KB=1:2:2"],
     "1 or 2 parameters"),
    (["study", "--vary", "KposMIL=1:2:2", "--plot", "/no/such/dir/m.png", "--workers", "1",
      "--cut", "position", "--no-limit-cycles"], "folder '/no/such/dir' does not exist"),
    (["study", "--vary", "KposMIL=1:2:2", "--csv", "/no/such/dir/m.csv"],
     "--csv: cannot write '/no/such/dir/m.csv': folder '/no/such/dir' does not exist"),
    (["montecarlo", "--csv", "/no/such/dir/mc.csv"], "--csv: cannot write"),
    (["montecarlo", "--tol", "B=5%", "--tol", "B=10%"], "--tol B given twice"),
    (["study", "--vary", "KposMIL=1:2:2", "--simulate", "sqaure:1"], "did you mean square?"),
    (["study", "--vary", "KposMIL=1:2:2", "--simulate", "--duration", "0"],
     "duration [s] must be a finite number > 0"),
    (["study", "--vary", "KposMIL=1:2:2", "--duration", "2"], "--duration needs --simulate"),
    (["study", "--config", "speed", "--vary", "Kp=30:40:2", "--simulate"],
     "needs config conventional or mil"),
    (["montecarlo", "--tol", "beta_e=ten%"], "expected a percentage"),
    (["montecarlo", "--tol", "B=150%", "--n", "50"], "parameter B [N·s/m] must be a finite"),
    (["montecarlo", "--n", "0"], "must be an integer >= 1"),
])
def test_cli_bad_input(argv, message, monkeypatch, capsys):
    from eha_lti import _points

    def no_work(*args, **kwargs):
        raise AssertionError("a point was computed before the bad input was refused")

    monkeypatch.setattr(_points, "evaluate_chunk", no_work)
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("eha-lti: error: ") and err.count("\n") == 1
    assert message in err


def test_parse_helpers():
    name, values = parse_vary("KposMIL=1e4:5e5:50")
    assert name == "KposMIL" and len(values) == 50 and values[-1] == 5e5
    assert parse_vary("b=0.005,0.01") == ("b", [0.005, 0.01])
    assert parse_vary("inner_sign=1,-1") == ("inner_sign", ["1", "-1"])
    assert parse_tolerance("beta_e=10%") == ("beta_e", pytest.approx(0.10))
    assert parse_tolerance("L=0.2") == ("L", 0.2)



def test_spawned_workers_see_one_blas_thread(monkeypatch):
    # The default pool's workers are spawned inside one_blas_thread: what a child process
    # started there sees, unless the user set the variable (then the user's value).
    import os
    import subprocess
    import sys

    from eha_lti import _executors

    for name in _executors.BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")
    code = "import os; print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MKL_NUM_THREADS'])"
    with _executors.one_blas_thread():
        seen = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout.split()
    assert seen == ["1", "3"]
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["MKL_NUM_THREADS"] == "3"
