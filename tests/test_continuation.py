"""Limit-cycle branches: held against their definitions and independent routes.

Every describing-function point is checked on :func:`eha_lti.loops.open_loop`'s loop (not
the closed form the corrector evaluates); the ends of branches against the linear stability
boundary of :func:`eha_lti.studies.stable_band`; the first cycle of the conventional loop
against a fine grid of :func:`eha_lti.limit_cycles.find_limit_cycles`; a fold against the
closed form of a backlash around ``K/(s(s+1)(s+2))``; the harmonic balance against
:func:`eha_lti.harmonic_balance.balance_residual` and, at one harmonic, against the
describing function; exact orbits against dt-refined simulations.
"""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from eha_lti import EHAParameters, UserInputError, open_loop
from eha_lti.cli import main
from eha_lti.continuation import (
    Branch,
    BranchPoint,
    continuation,
    loop_continuation,
    plot_branches,
)
from eha_lti.describing import backlash_df
from eha_lti.harmonic_balance import balance_residual
from eha_lti.limit_cycles import (
    backlash_df_callable,
    find_limit_cycles,
    limit_cycle_at,
    limit_cycles,
)
from eha_lti.model import Nonlinearities
from eha_lti.stability import closed_loop_eigenvalues, frequency_response
from eha_lti.studies import stable_band

P = EHAParameters()
K0 = P.KposConv


@pytest.fixture(scope="module")
def mil_df() -> Branch:
    return continuation(P, "mil", "KposMIL", 1e5, 3e5, points=25)


@pytest.fixture(scope="module")
def conv_df() -> Branch:
    """From six times Table 2's gain down: unstable cycle, fold, stable cycle, birth."""
    return continuation(P, "conventional", "KposConv", 6 * K0, 3.3 * K0, points=30)


def _residual_on_open_loop(br: Branch, pt: BranchPoint, cut: str = "backlash") -> float:
    q = dataclasses.replace(br.parameters, **{br.field: pt.value})
    L = open_loop(q, br.config, cut)
    N = complex(backlash_df(pt.extra["amplitude"], q.b))
    return abs(1 + N * complex(frequency_response(L, np.array([pt.omega]))[0]))


# ------------------------------------------------------------------ describing function
@pytest.mark.parametrize("which", ["mil_df", "conv_df"])
def test_df_points_solve_the_equation_on_open_loop(which, request):
    br = request.getfixturevalue(which)
    assert br.found and len(br.points) >= 25
    worst = max(_residual_on_open_loop(br, pt) for pt in br.points)
    # the corrector solves the closed form to 1e-12; the closed form and open_loop's state
    # space agree to about 1e-13 relative (|N·L| ~ 1 at a solution)
    assert worst < 1e-10
    for pt in br.points:
        assert pt.amplitude_half_ptp is None  # the DF does not define it
        assert pt.amplitude_first_harmonic == pt.extra["amplitude"]


@pytest.mark.parametrize("which", ["mil_df", "conv_df"])
def test_df_labels_are_those_of_open_loops_loop(which, request):
    """The labels come from a realisation of the closed form; open_loop's loop gives the
    same label at every point (the MIL loop's structural root at s = 0 included)."""
    br = request.getfixturevalue(which)
    for pt in br.points[::3]:
        q = dataclasses.replace(br.parameters, **{br.field: pt.value})
        lc = limit_cycle_at(open_loop(q, br.config, "backlash"), backlash_df_callable(q.b),
                            pt.extra["amplitude"], pt.omega)
        assert lc.stability == pt.stability


def test_mil_branch_meets_the_grid_search(mil_df):
    """At a few values the branch's cycle is the one limit_cycles finds on its grids."""
    br = mil_df
    assert br.reason == "reached the end of the range at KposMIL = 300000"
    assert br.points[-1].value == 3e5 and br.events == ()
    for pt in (br.points[0], br.points[len(br.points) // 2], br.points[-1]):
        q = dataclasses.replace(P, KposMIL=pt.value)
        grid = limit_cycles(q, "mil")
        match = min(grid, key=lambda c: abs(c.omega - pt.omega))
        assert match.amplitude == pytest.approx(pt.amplitude_first_harmonic, rel=1e-8)
        assert match.omega == pytest.approx(pt.omega, rel=1e-8)
    # the steps across the range: at most 1/(points - 1) of it
    assert np.max(np.abs(np.diff(br.values))) <= (3e5 - 1e5) / 24 * (1 + 1e-9)


def test_conventional_branch_folds_and_exchanges_stability(conv_df):
    br = conv_df
    kinds = [e.kind for e in br.events]
    assert kinds == ["fold", "birth"]
    fold, birth = br.events
    assert (fold.before, fold.after) == ("unstable", "stable")
    # the points before the fold are unstable, after it stable (turning around the fold)
    i = int(np.argmin(br.values))
    assert all(pt.stable is False for pt in br.points[:i])
    assert all(pt.stable is True for pt in br.points[i + 1:])
    # the field's value went down to the fold, then back up
    assert np.all(np.diff(br.values[:i + 1]) < 0) and np.all(np.diff(br.values[i:]) > 0)
    assert br.value_range()[0] == pytest.approx(fold.value, rel=1e-9)


def test_conventional_birth_is_the_linear_stability_boundary(conv_df):
    """The stable cycle grows without bound where the loop with Gb = 1 loses stability:
    the gain margin, from stable_band's scan of the closed-loop poles."""
    br = conv_df
    birth = br.events_of("birth")[0]
    band = stable_band(P, "conventional", "KposConv", span=(1e5, 1e6), points=30, rtol=1e-9)
    [(lo, hi)] = band.intervals
    assert lo is None and hi is not None
    # both ends are Brent's method on the poles to 1e-9 relative or better
    assert birth.value == pytest.approx(hi.value, rel=1e-8)
    assert birth.omega == pytest.approx(hi.omega, rel=1e-8)
    assert birth.side == "below" and birth.amplitude_first_harmonic == math.inf
    last = br.points[-1]
    assert last.extra["amplitude_over_b"] > 1e5  # θm → ∞
    assert last.value == pytest.approx(birth.value, rel=1e-4)  # N - 1 = O(b/θm) there
    assert last.omega == pytest.approx(birth.omega, rel=1e-4)
    assert br.reason.startswith("the amplitude grew without bound")


def _has_cycle(K: float) -> bool:
    """find_limit_cycles on fine grids around the first cycle (θm ~ 17 b, ω ~ 194 rad/s):
    spacings of 0.05 % in θm and 0.04 % in ω resolve the two cycles 1e-5 above the fold."""
    q = dataclasses.replace(P, KposConv=K)
    L = open_loop(q, "conventional", "backlash")
    A = q.b * np.geomspace(8.0, 40.0, 3000)
    w = np.geomspace(185.0, 200.0, 1500)
    return bool(find_limit_cycles(L, backlash_df_callable(q.b), A, w))


def test_first_conventional_cycle_against_a_fine_grid(conv_df):
    """The smallest gain with a cycle (the fold, where the stable and the unstable cycle
    are born together) agrees with bisection on a fine-grid search to 1e-4."""
    lo, hi = 4.0 * K0, 4.02 * K0
    assert not _has_cycle(lo) and _has_cycle(hi)
    while hi / lo - 1 > 1e-5:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if _has_cycle(mid) else (mid, hi)
    fold = conv_df.events_of("fold")[0].value
    assert fold == pytest.approx(hi, rel=1e-4)
    assert fold / K0 == pytest.approx(4.0127, abs=1e-4)  # README: 4.01 × KposConv


# ------------------------------------------------------------------ a closed-form fold
def _closed_form_gain(A: float, b: float) -> tuple[float, float]:
    """``K(A)`` and ``ω(A)`` solving ``1 + N(A)·K/(jω(1+jω)(2+jω)) = 0``: the phase gives
    ``atan ω + atan(ω/2) = π/2 + arg N``, a quadratic in ω, and the gain ``1/|N·G|``."""
    N = complex(backlash_df(A, b))
    theta = math.pi / 2 + math.atan2(N.imag, N.real)
    k = math.tan(theta)
    w = (-1.5 + math.sqrt(2.25 + 2 * k * k)) / k
    G = abs(1.0 / (1j * w * (1 + 1j * w) * (2 + 1j * w)))
    return 1.0 / (abs(N) * G), w


def test_fold_of_a_backlash_loop_against_its_closed_form():
    b = 0.1
    L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    N = backlash_df_callable(b)
    small = find_limit_cycles(4 * L, N, b * (1 + np.logspace(-6, 3, 400)),
                              np.logspace(-2, 1, 400))[0]
    br = loop_continuation(L, N, 4.0, 3.0, small.amplitude, small.omega, points=20)
    # every point is on the closed-form curve K(A), ω(A)
    for pt in br.points:
        K, w = _closed_form_gain(pt.amplitude_first_harmonic, b)
        assert pt.value == pytest.approx(K, rel=1e-9) and pt.omega == pytest.approx(w, rel=1e-9)
    # the fold is the minimum of K(A), found by a bounded scalar search on the closed form
    res = minimize_scalar(lambda u: _closed_form_gain(b * (1 + math.exp(u)), b)[0],
                          bounds=(-2.0, 3.0), method="bounded", options={"xatol": 1e-10})
    [fold] = br.events
    assert fold.kind == "fold" and fold.value == pytest.approx(res.fun, rel=1e-9)
    assert fold.amplitude_first_harmonic == pytest.approx(b * (1 + math.exp(res.x)), rel=1e-4)
    # turning around the fold: unstable before, stable after, back to the start of the range
    assert (fold.before, fold.after) == ("unstable", "stable")
    assert br.reason == "turned back and left the range at its start, K = 4"
    assert br.points[-1].value == 4.0
    assert br.points[-1].amplitude_first_harmonic == pytest.approx(
        find_limit_cycles(4 * L, N, b * (1 + np.logspace(-6, 3, 400)),
                          np.logspace(-2, 1, 400))[1].amplitude, rel=1e-8)


def test_stability_change_without_a_fold_is_located():
    """A lightly damped mode at 5 rad/s whose damping the describing function's gain eats:
    with ``L = 1/(s(s+1)(s+2)) - 0.015 s/(s² + 0.05 s + 25)`` the mode's closed-loop pair
    crosses the axis where ``N(A)·K·0.015`` passes 0.05, on the stable cycle near 1 rad/s."""
    s = control.tf("s")
    L = 1 / (s * (s + 1) * (s + 2)) - 0.015 * s / (s**2 + 0.05 * s + 25)
    N = backlash_df_callable(0.1)
    cycles = find_limit_cycles(4 * L, N, 0.1 * (1 + np.logspace(-6, 3, 400)),
                               np.geomspace(0.1, 20, 800))
    stable = [c for c in cycles if c.stable][0]
    br = loop_continuation(L, N, 4.0, 5.5, stable.amplitude, stable.omega, points=20)
    [e] = br.events
    assert e.kind == "stability" and e.before == "stable"
    assert e.after.startswith("unstable: another closed-loop root in the right half-plane")
    # at the located gain the other pair is on the imaginary axis: the roots of
    # 1 + N(A)·K·L(s) = 0 from the state space, the cycle's own pair at ±jω left out
    roots = closed_loop_eigenvalues(e.value * L, complex(N(np.array(
        [e.amplitude_first_harmonic]))[0]))
    others = roots[np.abs(np.abs(roots.imag) - e.omega) > 1e-3]
    assert abs(float(others.real.max())) < 1e-6  # the bisection's 1e-9 of a step in K


# ------------------------------------------------------------------ harmonic balance
@pytest.fixture(scope="module")
def conv_hb() -> Branch:
    return continuation(P, "conventional", "KposConv", 6 * K0, 3.3 * K0, "hb", points=20)


def test_hb_points_balance_on_open_loop(conv_hb):
    br = conv_hb
    assert br.found and br.n_harmonics == 3
    for pt in br.points[::4]:
        q = dataclasses.replace(P, KposConv=pt.value)
        r = balance_residual(open_loop(q, "conventional", "backlash"), q.b, pt.omega,
                             pt.extra["coefficients"], pt.extra["harmonics"])
        assert np.max(np.abs(r)) / pt.amplitude_first_harmonic < 1e-9
        assert pt.amplitude_half_ptp is not None and pt.stable is None
    assert [e.kind for e in br.events] == ["fold", "birth"]
    checks = [pt.extra["count_check"] for pt in br.points if "count_check" in pt.extra]
    assert len(checks) >= 3 and all(c["omega_change"] < 1e-3 for c in checks)


def test_hb_at_one_harmonic_is_the_describing_function(conv_df):
    """The one-harmonic balance is the complex DF's equation: same fold, same birth."""
    br = continuation(P, "conventional", "KposConv", 6 * K0, 3.3 * K0, "hb", points=20,
                      n_harmonics=1)
    for e_hb, e_df in zip(br.events, conv_df.events, strict=True):
        assert e_hb.kind == e_df.kind
        assert e_hb.value == pytest.approx(e_df.value, rel=1e-8)


def test_hb_without_a_converged_start_is_an_answer():
    br = continuation(P, "mil", "KposMIL", 2.2e5, 2.4e5, "hb", max_harmonics=4)
    assert not br.found and br.points == ()
    assert br.reason.startswith("no branch at the start: no converged harmonic balance")


# ------------------------------------------------------------------ results
def test_record_csv_and_plot(mil_df, tmp_path):
    rec = json.loads(json.dumps(mil_df.as_record()))
    assert rec["n_points"] == len(mil_df.points) and rec["method"] == "df"
    assert rec["points"][0]["amplitude_half_ptp"] is None
    path = tmp_path / "branch.csv"
    mil_df.to_csv(path)
    lines = path.read_text().splitlines()
    assert len(lines) == len(mil_df.points) + 1 and lines[1].split(",")[4] == "-"
    fig = plot_branches([mil_df, mil_df])
    assert len(fig.axes) == 2
    with pytest.raises(UserInputError, match="same field"):
        plot_branches([mil_df, continuation(P, "mil", "Kinner", 0.9, 1.0, points=3)])


# ------------------------------------------------------------------ bad input and answers
@pytest.mark.parametrize("kwargs,match", [
    ({"field": "KposMIL", "start": 2e5, "stop": 2e5}, "range of zero length"),
    ({"field": "ginner", "start": 0, "stop": 1}, "reading variant, not a number"),
    ({"field": "KposMil", "start": 1, "stop": 2}, "did you mean KposMIL"),
    ({"field": "B", "start": -1.0, "stop": 2000.0}, "parameter B"),
    ({"field": "B", "start": 1000.0, "stop": math.nan}, "stop"),
    ({"field": "B", "start": 1e3, "stop": 2e3, "method": "newton"}, "method must be one of"),
    ({"field": "B", "start": 1e3, "stop": 2e3, "nonlinearities": "x"}, "method='exact'"),
    ({"field": "B", "start": 1e3, "stop": 2e3, "points": 1}, "points"),
    ({"field": "B", "start": 1e3, "stop": 2e3, "method": "hb", "cut": "friction"},
     "cut must be 'backlash'"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(UserInputError, match=match):
        continuation(P, "mil", **kwargs)


def test_no_cycle_at_the_start_is_an_answer():
    br = continuation(P, "conventional", "KposConv", 1e5, 2e5)
    assert not br.found and br.points == () and br.events == ()
    assert br.reason == ("no branch at the start: no describing-function limit cycle at "
                         "KposConv = 100000")
    br = continuation(P, "mil", "KposMIL", 2e5, 3e5, which=3)
    assert not br.found and "none numbered 3" in br.reason


def test_a_branch_stops_where_it_stops_with_the_reason():
    br = continuation(P, "mil", "KposMIL", 1e5, 3e5, points=50, max_points=5)
    assert len(br.points) == 5 and br.reason.startswith("the maximum of 5 points")


# ------------------------------------------------------------------ CLI
def test_cli_json(capsys):
    assert main(["continue", "--vary", "KposMIL=2e5:2.2e5", "--points", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"version", "readings", "parameters", "results"}
    rec = out["results"]
    assert rec["field"] == "KposMIL" and rec["n_points"] >= 3 and rec["found"]
    assert rec["n_points"] == len(rec["points"]) and rec["points"][0]["value"] == 2e5


def test_cli_text_files(capsys, tmp_path):
    csv, png = tmp_path / "b.csv", tmp_path / "b.png"
    assert main(["continue", "--config", "conventional", "--vary", "KposConv=4.5e5:2.5e5",
                 "--points", "10", "--csv", str(csv), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "fold: fold at KposConv = 300953" in out and "birth: born at" in out
    assert csv.is_file() and png.stat().st_size > 1000


@pytest.mark.parametrize("argv,message", [
    (["continue"], "continue needs --vary FIELD=START:STOP"),
    (["continue", "--vary", "KposMIL=1e5:1e5"], "range of zero length"),
    (["continue", "--vary", "KposMIL=1e5"], "expected START:STOP"),
    (["continue", "--vary", "KposMIL=a:b"], "START and STOP must be numbers"),
    (["continue", "--vary", "ginner=0:1"], "reading variant"),
    (["continue", "--vary", "Kpos=1:2"], "unknown parameter 'Kpos'"),
    (["continue", "--vary", "KposMIL=1e5:2e5", "--method", "nope"], "invalid choice"),
    (["continue", "--vary", "KposMIL=1e5:2e5", "--points", "0"], "must be an integer >= 1"),
    (["continue", "--vary", "KposMIL=1e5:2e5", "--nonlinearities", "backlash"],
     "applies to --method exact"),
    (["continue", "--vary", "KposMIL=1e5:2e5", "--csv", "/no/such/dir/b.csv"], "--csv"),
    # the estimate from the first step (hundreds of points at a millisecond or more each)
    (["continue", "--vary", "KposMIL=1e5:2e5", "--points", "500", "--max-time", "0.05"],
     "more than --max-time 0.05 s"),
])
def test_cli_bad_input_one_line_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


# ------------------------------------------------------------------ exact orbits
BACKLASH_ONLY = Nonlinearities.only("backlash")


@pytest.fixture(scope="module")
def mil_exact() -> Branch:
    """The MIL loop with the backlash alone, two impacts a period (about a second an orbit;
    the whole range 1e5 ... 3e5 is benchmarks/continuation_bench.py's)."""
    return continuation(P, "mil", "KposMIL", 2.62e5, 3e5, "exact",
                        nonlinearities=BACKLASH_ONLY, points=6)


def _simulated_omega(pt: BranchPoint, dt: float, periods: int = 40) -> float:
    from eha_lti.model import STATE_NAMES
    from eha_lti.oscillation import measure_oscillation
    from eha_lti.simulate import simulate

    T = pt.period_s
    dt = T / round(T / dt)  # whole steps a period
    r = simulate(dataclasses.replace(P, KposMIL=pt.value), "mil", "step:0.0",
                 duration=periods * T, dt=dt, nonlinearities=BACKLASH_ONLY,
                 x_init={n: pt.extra["state"][n] for n in STATE_NAMES})
    return measure_oscillation(r, "theta_m", window=(10 * T, periods * T)).omega


def _one_period_defect(pt: BranchPoint, config: str, field: str, n_steps: int) -> float:
    """How far one simulated period from a point's section state lands from it (relative to
    θm's half peak-to-peak): an unstable orbit too returns, to the simulation's accuracy."""
    from eha_lti.model import STATE_NAMES
    from eha_lti.simulate import simulate

    T = pt.period_s
    r = simulate(dataclasses.replace(P, **{field: pt.value}), config, "step:0.0", duration=T,
                 dt=T / n_steps, nonlinearities=BACKLASH_ONLY,
                 x_init={n: pt.extra["state"][n] for n in STATE_NAMES})
    return abs(float(r.theta_m[-1]) - pt.extra["state"]["theta_m"]) / pt.amplitude_half_ptp


def test_exact_points_are_orbits_of_the_simulation(mil_exact):
    br = mil_exact
    assert br.found and len(br.points) >= 6 and br.reason.startswith("reached the end")
    assert all(pt.residual <= 1e-9 for pt in br.points)
    stable = [pt for pt in br.points if pt.stable]
    unstable = [pt for pt in br.points if pt.stable is False]
    assert stable and unstable  # the branch is followed through its unstable parts
    for pt in (stable[0], stable[-1]):
        errors = [abs(_simulated_omega(pt, dt) / pt.omega - 1) for dt in (1e-5, 5e-6)]
        # simulate resolves each switching to one step (first order in dt): within 0.1 %,
        # and no farther at the finer step than a rounding of the crossing count allows
        assert max(errors) < 1e-3 and errors[1] <= errors[0] + 1e-6
    # an unstable orbit is one too: one simulated period returns to its state, the closer
    # the finer the step
    worst = max(unstable, key=lambda pt: pt.extra["largest_multiplier"])
    defects = [_one_period_defect(worst, "mil", "KposMIL", n) for n in (4000, 16000)]
    assert defects[1] < 1e-3 and defects[1] < defects[0]
    # the exact orbits have a second harmonic the DF ignores: ½ptp differs from |c1|
    assert all(pt.amplitude_half_ptp != pt.amplitude_first_harmonic for pt in br.points)


def test_exact_branch_turns_at_folds_and_meets_a_branch_point(mil_exact):
    """Two folds (an S: three orbits coexist between them, the middle one unstable), then a
    real multiplier through +1 with no fold: a branch point.  Past it the followed orbit is
    unstable, and periodic_orbit from the describing function's start finds a different,
    stable orbit at the same gain (one of those that branch off)."""
    from eha_lti.periodic import periodic_orbit

    br = mil_exact
    folds = br.events_of("fold")
    assert len(folds) == 2
    assert {(f.before.split()[0], f.after.split()[0]) for f in folds} == {
        ("stable", "unstable"), ("unstable", "stable")}
    values = br.values
    i_fold = [int(np.argmin(np.abs(values - f.value))) for f in folds]
    assert np.all(np.diff(values[:i_fold[0]]) > 0) and values[i_fold[0] + 1] < values[i_fold[0]]
    # independently: at a gain between the folds the two stable sheets are two attracting
    # orbits, each found again by periodic_orbit from its own sheet's state
    lo, hi = sorted(f.value for f in folds)
    mid = 0.5 * (lo + hi)
    q = dataclasses.replace(P, KposMIL=mid)
    sheets = [[pt for pt in br.points[:i_fold[0]] if pt.stable],
              [pt for pt in br.points[i_fold[1] + 1:] if pt.stable]]
    found = []
    for sheet in sheets:
        near = min(sheet, key=lambda pt: abs(pt.value - mid))
        o = periodic_orbit(q, "mil", BACKLASH_ONLY,
                           start=np.array(list(near.extra["state"].values())))
        assert o.found and o.stable
        found.append(o.omega)
    assert abs(found[1] / found[0] - 1) > 1e-2  # two orbits, not one found twice
    branch_points = [e for e in br.events_of("stability") if "through +1" in e.description]
    assert branch_points
    last = br.points[-1]
    assert last.stable is False
    other = periodic_orbit(dataclasses.replace(P, KposMIL=last.value), "mil", BACKLASH_ONLY)
    assert other.found and other.stable and abs(other.omega / last.omega - 1) > 1e-4


def test_exact_branch_stalls_at_an_orbit_of_infinite_period():
    """Approaching KposMIL ≈ 2.2967e5 the 4-impact orbit's period grows while the gain
    stalls (the gap's unstable equilibrium, +52.2 1/s); the branch says so and continues
    from an orbit solved afresh beyond, which a long simulation confirms."""
    br = continuation(P, "mil", "KposMIL", 2.26e5, 2.32e5, "exact",
                      nonlinearities=BACKLASH_ONLY, points=4)
    stalls = [e for e in br.events_of("mode") if "stalls" in e.description]
    assert len(stalls) >= 1 and stalls[0].before.startswith("4 impacts")
    four = [pt for pt in br.points if pt.extra["impacts"] == 4]
    assert 2.295e5 < four[-1].value < 2.298e5
    assert four[-1].period_s > 1.5 * four[0].period_s
    after = next(pt for pt in br.points if pt.value > four[-1].value + 1e3)
    assert after.extra["impacts"] > 4 and after.stable
    # the orbit lingers near the gap's unstable equilibrium: simulate converges slowly
    errors = [abs(_simulated_omega(after, dt) / after.omega - 1) for dt in (1e-5, 2.5e-6)]
    assert errors[1] < 1e-3 and errors[1] < errors[0]


def test_exact_conventional_branch_folds_where_the_describing_function_does(conv_df):
    """The conventional loop's stable exact orbit (from a start the describing function
    cannot give: rest coexists with it) folds into the unstable one at the describing
    function's fold within 1e-4; the unstable orbit returns after a simulated period."""
    K = P.KposConv
    br = continuation(P, "conventional", "KposConv", 4.05 * K, 3.9 * K, "exact",
                      nonlinearities=BACKLASH_ONLY, points=8, orbit_start={"x": 1e-3})
    assert br.found and all(pt.residual <= 1e-9 for pt in br.points)
    [fold] = br.events_of("fold")
    [df_fold] = conv_df.events_of("fold")
    assert fold.value == pytest.approx(df_fold.value, rel=1e-4)
    assert (fold.before.split()[0], fold.after.split()[0]) == ("stable", "unstable")
    assert br.reason.startswith("turned back")
    unstable = [pt for pt in br.points if pt.stable is False]
    assert unstable and all(pt.extra["largest_multiplier"] > 1 for pt in unstable)
    defects = [_one_period_defect(unstable[-1], "conventional", "KposConv", n)
               for n in (2000, 8000)]
    assert defects[1] < 1e-4 and defects[1] < defects[0]


def test_exact_branch_of_the_full_model():
    """Every nonlinearity on (the Chinniah friction's difference Jacobians, the chamber
    volumes' drift unknown): the stick-slip orbit followed, labelled as sustained, and its
    last point the orbit periodic_orbit finds afresh there."""
    from eha_lti.periodic import periodic_orbit

    br = continuation(P, "mil", "KposMIL", 2.3e5, 2.32e5, "exact", points=2)
    assert br.found and br.reason.startswith("reached the end")
    assert all(pt.residual <= 1e-9 for pt in br.points)
    assert all("only through a nearly neutral drift" in pt.stability for pt in br.points)
    assert all(pt.extra["mode_fractions"].get("contact+, load stuck", 0) > 0.1
               for pt in br.points)
    ref = periodic_orbit(dataclasses.replace(P, KposMIL=2.32e5), "mil")
    assert br.points[-1].omega == pytest.approx(ref.omega, rel=1e-7)


def test_exact_without_an_orbit_at_the_start_is_an_answer():
    br = continuation(P, "conventional", "KposConv", 7.5e4, 1e5, "exact",
                      nonlinearities=BACKLASH_ONLY)
    assert not br.found and br.reason.startswith("no branch at the start: no periodic orbit")
    assert "came to rest" in br.reason
    with pytest.raises(UserInputError, match="orbit_start applies to method='exact'"):
        continuation(P, "conventional", "KposConv", 7.5e4, 1e5, orbit_start={"x": 1e-3})


def test_exact_bad_input():
    with pytest.raises(UserInputError, match="config must be one of conventional, mil"):
        continuation(P, "speed", "KposMIL", 2e5, 3e5, "exact")
    with pytest.raises(UserInputError, match="nonlinearities must switch"):
        continuation(P, "mil", "KposMIL", 2e5, 3e5, "exact",
                     nonlinearities=Nonlinearities.none())
