"""Limit cycles and amplitude sweeps against closed forms, python-control and the roots."""

import dataclasses
import math

import control
import numpy as np
import pytest

from eha_lti import describing, loops, stability
from eha_lti import limit_cycles as lc
from eha_lti.parameters import EHAParameters

P = EHAParameters()
B = 0.01


def _third_order(K):
    return control.ss(control.tf([K], [1, 3, 2, 0]))  # K/(s(s+1)(s+2))


def test_closed_form_backlash_limit_cycle():
    # L = K/(s(s+1)(s+2)) crosses -180° at ω = √2 with |L| = K/6.  With the real Eq. (4)
    # DF, 1 + Gb(A)·L = 0 at A0 where Gb(A0) = 6/K: choose A0 = 3b, so K = 6/Gb(3b).
    K = 6 / float(describing.Gb(3 * B, B))
    cycles = lc.find_limit_cycles(_third_order(K), lambda A: describing.Gb(A, B),
                                  B * (1 + np.logspace(-6, 3, 500)), np.logspace(-2, 2, 800))
    assert len(cycles) == 1
    c = cycles[0]
    assert c.amplitude == pytest.approx(3 * B, rel=1e-9)
    assert c.omega == pytest.approx(math.sqrt(2), rel=1e-9)
    # Gb grows with A: above A0 the loop gain exceeds its margin, so the cycle is unstable.
    # Independent check: roots of s(s+1)(s+2) + K·N by numpy.
    for A, grows in ((3 * B * (1 + 1e-3), True), (3 * B * (1 - 1e-3), False)):
        roots = np.roots([1, 3, 2, K * float(describing.Gb(A, B))])
        assert (roots.real.max() > 0) == grows
    assert c.stable is False and c.loeb_stable is False


def test_closed_form_relay_limit_cycle_is_stable():
    # Coulomb relay 4T/(πA) on the same loop: A0 = 4·T·K/(6π), ω = √2, stable (Slotine & Li).
    K, T = 10.0, 0.5
    cycles = lc.find_limit_cycles(_third_order(K), describing.CoulombNonlinearity(T),
                                  np.logspace(-3, 2, 400), np.logspace(-2, 2, 800))
    assert len(cycles) == 1
    assert cycles[0].amplitude == pytest.approx(4 * T * K / (6 * math.pi), rel=1e-9)
    assert cycles[0].omega == pytest.approx(math.sqrt(2), rel=1e-9)
    assert cycles[0].stable and cycles[0].loeb_stable


def test_mil_limit_cycle_residual_and_python_control():
    cycles = lc.limit_cycles(P, "mil")
    assert len(cycles) == 1
    c = cycles[0]
    L = loops.open_loop(P, "mil", "backlash")
    # residual recomputed independently: python-control's evaluation, our closed-form DF
    assert abs(1 + complex(describing.backlash_df(c.amplitude, B)) * L(1j * c.omega)) < 1e-10
    assert c.amplitude_over_b == pytest.approx(c.amplitude / B)
    assert c.piston_amplitude == pytest.approx(P.Dp / P.A * c.amplitude)
    # python-control's own solver, with the dead zone excluded (it fails inside it)
    A = B * (1 + np.logspace(-3, 2, 300))
    w = np.logspace(0, 3, 2000)
    resp = control.describing_function_response(L, describing.to_control_backlash(B), A,
                                                omega=w, refine=True)
    pts = [(a, om) for a, om in resp.intersections]
    assert len(pts) == 1
    # python-control refines with scipy's default minimiser tolerances: agreement to 1e-4,
    # and ours is the closer solution of 1 + N·L = 0
    assert pts[0][0] == pytest.approx(c.amplitude, rel=1e-4)
    assert pts[0][1] == pytest.approx(c.omega, rel=1e-4)
    theirs = abs(1 + complex(describing.backlash_df(pts[0][0], B)) * L(1j * pts[0][1]))
    assert c.residual <= theirs
    # stability: the frozen-N root criterion and Loeb's agree, but the loop keeps a
    # structural root at s = 0, so the cycle is not labelled stable
    assert lc.limit_cycle_stable(L, lc.backlash_df_callable(B), c.amplitude, c.omega)
    assert c.loeb_stable and not c.stable
    assert c.stability.startswith("undetermined: a neutral root at s = 0")


def test_dead_zone_grid_is_handled_without_warnings():
    L = loops.open_loop(P, "mil", "backlash")
    A = B * np.logspace(-1, 2, 2000)  # starts deep inside the dead zone (N = 0)
    cycles = lc.find_limit_cycles(L, lc.backlash_df_callable(B), A, np.logspace(-1, 4, 2000))
    ref = lc.limit_cycles(P, "mil")
    assert len(cycles) == 1
    assert cycles[0].amplitude == pytest.approx(ref[0].amplitude, rel=1e-9)


def test_no_limit_cycle_is_an_answer():
    assert lc.limit_cycles(P, "conventional") == []
    assert lc.limit_cycles(P, "conventional", complex_df=False) == []


def test_real_df_unstable_cycle_against_interconnected_roots():
    # KposConv x 6: the real-DF cycle sits where N·L touches -1 on the real axis.  The loop
    # built by loops.closed_loop with the real gain N is an independent route to the roots.
    q = dataclasses.replace(P, KposConv=6 * P.KposConv)
    cycles = lc.limit_cycles(q, "conventional", complex_df=False)
    assert len(cycles) == 1
    c = cycles[0]
    assert abs(c.N.imag) < 1e-14
    assert c.omega == pytest.approx(stability.margins(q, "conventional", "backlash").omega_pc,
                                    rel=1e-6)
    up = loops.closed_loop_poles(q, "conventional", Gb=float(describing.Gb(c.amplitude * 1.001,
                                                                          B)))
    down = loops.closed_loop_poles(q, "conventional", Gb=float(describing.Gb(c.amplitude * 0.999,
                                                                            B)))
    assert up.real.max() > 0 > down.real.max()
    assert not c.stable and not c.loeb_stable


def test_smallest_gain_real_df_equals_gain_margin():
    # With the real Gb (≤ 1, → 1 at large amplitude) a cycle appears exactly when N = 1
    # would be unstable: at KposConv · GM of the position cut.
    gm = stability.margins(P, "conventional", "position").gm
    f = lc.smallest_gain_with_limit_cycle(P, "conventional", complex_df=False,
                                          factors=np.geomspace(1, 10, 12))
    assert f == pytest.approx(gm, rel=2e-3)
    f_complex = lc.smallest_gain_with_limit_cycle(P, "conventional",
                                                  factors=np.geomspace(1, 10, 12))
    assert f_complex < f  # the DF's phase lag brings the cycle in earlier


def test_sweep_response_is_the_outer_product():
    L = loops.open_loop(P, "conventional", "backlash")
    A = B * np.array([1.5, 3.0, 10.0])
    w = np.logspace(0, 3, 50)
    H = lc.sweep_response(L, lc.backlash_df_callable(B), A, w)
    assert H.shape == (3, 50)
    for i, a in enumerate(A):
        np.testing.assert_allclose(H[i], complex(describing.backlash_df(a, B)) * L(1j * w),
                                   rtol=1e-10)


def test_margins_vs_amplitude_against_python_control_frd():
    L = loops.open_loop(P, "conventional", "backlash")
    A = B * np.array([1.2, 2.0, 5.0, 50.0])
    w = np.logspace(-1, 4, 20000)
    m = lc.margins_vs_amplitude(L, lc.backlash_df_callable(B), A, w)
    H = lc.sweep_response(L, lc.backlash_df_callable(B), A, w)
    for i in range(A.size):
        gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(H[i], w))
        assert m.gm[i] == pytest.approx(gm, rel=1e-3)
        assert m.pm_deg[i] == pytest.approx(pm, abs=0.05)
        assert m.omega_pc[i] == pytest.approx(wpc, rel=1e-3)
        assert m.omega_gc[i] == pytest.approx(wgc, rel=1e-3)


def test_backlash_sweep_real_vs_complex():
    sc = lc.backlash_sweep(P, "conventional", [2.0, 5.0])
    sr = lc.backlash_sweep(P, "conventional", [2.0, 5.0], complex_df=False)
    Hc, mc, Hr, mr = sc.H, sc.margins, sr.H, sr.margins
    # same magnitude route, the complex DF only adds phase lag: smaller phase margin
    assert np.all(mc.pm_deg < mr.pm_deg)
    assert np.all(np.abs(Hc) >= np.abs(Hr) * (1 - 1e-12))


def test_bad_input():
    with pytest.raises(ValueError, match=r"b must be > 0 \[rad\].*has no backlash"):
        lc.limit_cycles(dataclasses.replace(P, b=0.0), "mil")
    with pytest.raises(ValueError, match="config must be one of"):
        lc.limit_cycles(P, "pid")
    L = loops.open_loop(P, "mil", "backlash")
    df = lc.backlash_df_callable(B)
    with pytest.raises(ValueError, match="amplitudes must hold at least 2 values"):
        lc.find_limit_cycles(L, df, [], np.logspace(0, 2, 10))
    with pytest.raises(ValueError, match=r"omega \[rad/s\] must be strictly increasing"):
        lc.find_limit_cycles(L, df, [0.02, 0.03], [10.0, 1.0])
    with pytest.raises(ValueError, match="amplitudes must hold numbers > 0"):
        lc.sweep_response(L, df, [-1.0, 1.0], [1.0, 2.0])
    mimo = control.ss(np.eye(2) * -1, np.eye(2), np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="the loop must be SISO"):
        lc.find_limit_cycles(mimo, df, [0.02, 0.03], [1.0, 2.0])
    with pytest.raises(ValueError, match="must be continuous-time"):
        lc.find_limit_cycles(control.tf([1], [1, 0.5], 0.1), df, [0.02, 0.03], [1.0, 2.0])
    with pytest.raises(TypeError, match="python-control LTI system"):
        lc.find_limit_cycles(lambda s: s, df, [0.02, 0.03], [1.0, 2.0])
    with pytest.raises(ValueError, match="amplitudes_over_b must not be empty"):
        lc.backlash_sweep(P, "mil", [])


def test_other_roots_against_the_characteristic_polynomial():
    # A relay T sign(u) around L = K/((s + 1)^3 (s + 10)): at the cycle N = 4T/(πA) is real
    # and the characteristic polynomial (s + 1)^3 (s + 10) + K N has the pair ±jω and two
    # other roots, the quadratic left after dividing by s² + ω² (numpy, independent of the
    # package's eigenvalue route).
    K, T = 200.0, 1.0
    den = np.polymul(np.polymul(np.polymul([1, 1], [1, 1]), [1, 1]), [1, 10])
    L = control.tf([K], den)
    relay = describing.CoulombNonlinearity(T)
    (c,) = lc.find_limit_cycles(L, relay, np.geomspace(1e-3, 1e3, 400),
                                np.geomspace(1e-2, 1e2, 800))
    char = np.polyadd(den, [K * float(c.N.real)])
    quotient, remainder = np.polydiv(char, [1.0, 0.0, c.omega ** 2])
    assert np.max(np.abs(remainder)) < 1e-8 * np.max(np.abs(char))
    others = np.roots(quotient)
    assert others.size == 2
    assert c.other_roots_max_real == pytest.approx(float(others.real.max()), rel=1e-9)


def test_gb_is_monotone_with_its_exact_half_point():
    # The closed-form tests above need Gb increasing (one solution of Gb(A) = 6/K).  And Eq. (4)
    # at θm = 2b: u = 2b/θm - 1 = 0, so Gb = (1/π)(π/2 - asin 0 - 0) = 1/2 exactly.
    r = np.linspace(1.0001, 100, 10000)
    assert np.all(np.diff(describing.Gb(r * B, B)) > 0)
    assert float(describing.Gb(2 * B, B)) == pytest.approx(0.5, abs=2e-16)


def test_cut_loop_by_signal_names():
    sys = control.tf([2.0], [1.0, 1.0], inputs="omega_p", outputs="omega_m")
    assert complex(lc.cut_loop(sys)(0)) == pytest.approx(-2.0)
    with pytest.raises(ValueError, match="no input named 'omega_p'; its inputs are u"):
        lc.cut_loop(control.tf([1.0], [1.0, 1.0], inputs="u", outputs="omega_m"))
    with pytest.raises(ValueError, match="no output named 'omega_m'"):
        lc.cut_loop(control.tf([1.0], [1.0, 1.0], inputs="omega_p", outputs="y"))
    with pytest.raises(TypeError, match="python-control LTI system"):
        lc.cut_loop("loop")


# ------------------------------------------------------------------ validity of the DF
LOWPASS = control.tf([4.0], [1.0, 3.0, 2.0, 0.0])  # 4/(s(s+1)(s+2)): filters well


def _lowpass_cycle():
    cycles = lc.find_limit_cycles(LOWPASS, lc.backlash_df_callable(0.1),
                                  0.1 * (1 + np.logspace(-6, 3, 400)), np.logspace(-2, 1, 400))
    (c,) = [c for c in cycles if c.loeb_stable]
    return c


def test_df_applies_on_a_low_pass_loop():
    c = _lowpass_cycle()
    v = c.validity
    assert v.applies and v.reasons == ()
    assert c.stable and c.stability == "stable"
    # filter ratio from python-control's own evaluation of L
    k = np.arange(3, 22, 2)
    ratio = np.abs([complex(LOWPASS(1j * kk * c.omega)) for kk in k]) / abs(
        complex(LOWPASS(1j * c.omega)))
    assert v.filter_ratio == pytest.approx(ratio.max(), rel=1e-12)
    assert v.filter_order == 3 and v.filter_ratio < 0.2
    # the gap mode is L's poles (0, -1, -2): the integrator is neutral, nothing unstable,
    # and it is not structural (with N(A) it moves)
    np.testing.assert_allclose(np.sort(v.gap_roots.real), [-2.0, -1.0, 0.0], atol=1e-12)
    assert v.neutral_roots.size == 0
    # the other roots: s^3 + 3 s^2 + 2 s + 4 N = (s - jω)(s - r1)(s - r2) (complex N)
    # gives r1 + r2 = -3 - jω, from the sum of the roots
    assert v.other_roots.size == 2
    assert np.sum(v.other_roots) == pytest.approx(-3.0 - 1j * c.omega, abs=1e-9)
    assert v.other_roots_max_real < 0


def test_df_does_not_apply_on_the_mil_loop():
    (c,) = lc.limit_cycles(P, "mil")
    v = c.validity
    assert not v.applies and len(v.reasons) == 3
    text = " | ".join(v.reasons)
    assert "filters harmonics poorly: |L(3jω)|/|L(jω)| = 0.68" in text
    assert "the gap mode is unstable: real pole at 52.2 1/s" in text
    assert "a neutral root at s = 0" in text
    # the gap mode from an independent route: the interconnected closed loop with N = 0
    poles0 = loops.closed_loop_poles(P, "mil", Gb=0.0)
    assert v.gap_mode_max_real == pytest.approx(poles0.real.max(), rel=1e-9)
    # structural: a root at the origin of the closed loop for N = 0 and N = 1 alike
    for n in (0.0, 1.0):
        poles = loops.closed_loop_poles(P, "mil", Gb=n)
        assert np.min(np.abs(poles)) < 1e-9 * np.max(np.abs(poles))
    assert v.neutral_roots.size == 1 and abs(v.neutral_roots[0]) < 1e-9 * 3540
    # the other live roots are in the open left half-plane: only the neutral root stops
    # the label from being "stable"
    live = np.setdiff1d(v.other_roots, v.neutral_roots)
    assert live.real.max() < -2.0
    assert not c.stable and c.loeb_stable
    record = c.as_record()
    assert record["df_applies"] is False and record["df_validity"] == "; ".join(v.reasons)
    assert record["filter_ratio"] == v.filter_ratio
    assert record["gap_mode_max_real"] == v.gap_mode_max_real
    assert record["other_roots_max_real"] == c.other_roots_max_real
    assert record["stability"] == c.stability
    import json
    assert json.loads(json.dumps(record)) == record


def test_stability_label_follows_the_other_roots():
    # the label's logic on constructed root sets: a root in the right half-plane makes
    # the cycle unstable, one on the axis or a structural one at 0 leaves it undetermined,
    # whatever the amplitude criterion says
    def validity(others, neutral=()):
        others = np.array(others, complex)
        return lc.DFValidity(0.05, 3, 21, 0.2, np.array([-1.0 + 0j]), -1.0,
                             np.array([10j, *others]), others,
                             float(others.real.max()) if others.size else -math.inf,
                             np.array(neutral, complex), True, ())

    assert lc._stability_label(True, True, validity([-1.0, -2.0])) == "stable"
    assert lc._stability_label(False, False, validity([-1.0])) == "unstable"
    assert lc._stability_label(True, True, validity([0.5, -1.0])).startswith(
        "unstable: another closed-loop root in the right half-plane (real pole at 0.5")
    assert lc._stability_label(True, True, validity([1e-12j, -1.0], [1e-12j])).startswith(
        "undetermined: a neutral root at s = 0")
    assert lc._stability_label(True, True, validity([3j, -1.0])).startswith(
        "undetermined: another closed-loop root on the imaginary axis")
    assert lc._stability_label(True, False, validity([-1.0])) == (
        "undetermined: the frozen-N and Loeb criteria disagree")


def test_df_validity_bad_input():
    with pytest.raises(ValueError, match="max_order must be an integer >= 3"):
        lc.df_validity(LOWPASS, lc.backlash_df_callable(0.1), 0.3, 1.0, max_order=1)
    with pytest.raises(ValueError, match="omega \\[rad/s\\] must be a finite number > 0"):
        lc.df_validity(LOWPASS, lc.backlash_df_callable(0.1), 0.3, -1.0)


# ------------------------------------------------------------------ the two searches
def _same_cycles(a, b):
    """The same cycles: amplitudes and frequencies within the refinement's agreement (both
    refine to |1 + N·L| < 1e-10 from nearby starts: 1e-9 relative) and the same labels."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.amplitude == pytest.approx(y.amplitude, rel=1e-9)
        assert x.omega == pytest.approx(y.omega, rel=1e-9)
        assert x.stability == y.stability


@pytest.mark.parametrize("config", ["conventional", "mil"])
@pytest.mark.parametrize("factor", [1.0, 4.5, 6.0])
@pytest.mark.parametrize("complex_df", [True, False])
def test_amplitude_search_finds_the_polylines_cycles_on_the_actuator(config, factor,
                                                                     complex_df):
    gain = "KposConv" if config == "conventional" else "KposMIL"
    p = dataclasses.replace(P, **{gain: getattr(P, gain) * factor})
    L = loops.open_loop(p, config, "backlash")
    N = lc.backlash_df_callable(p.b, complex_df)
    A = p.b * (1 + np.logspace(-8, 4, 1000))
    w = np.logspace(-2, 5, 2000)
    fast = lc.find_limit_cycles(L, N, A, w, method="amplitude")
    _same_cycles(fast, lc.find_limit_cycles(L, N, A, w, method="polylines"))
    _same_cycles(fast, lc.limit_cycles(p, config, complex_df, A, w))  # "auto" takes it


def test_amplitude_search_on_a_loop_with_two_cycles():
    # 40(s + 0.5)²/(s³(s/20 + 1)²) is conditionally stable: its phase crosses -180° twice
    # (near 0.53 and 19 rad/s), and a unit relay, 4/(πA), answers at each crossing with
    # A = 4|L(jω_pc)|/π.
    L = control.tf(40 * np.polymul([1, 0.5], [1, 0.5]),
                   np.polymul([1, 0, 0, 0], np.polymul([1 / 20, 1], [1 / 20, 1])))
    relay = describing.CoulombNonlinearity(1.0)
    A, w = np.geomspace(1e-3, 1e3, 600), np.geomspace(1e-2, 1e2, 4000)
    fast = lc.find_limit_cycles(L, relay, A, w, method="amplitude")
    assert len(fast) == 2
    for c in fast:
        h = complex(L(1j * c.omega))
        assert abs(h.imag) <= 1e-9 * abs(h) and h.real < 0
        assert c.amplitude == pytest.approx(4 * abs(h) / math.pi, rel=1e-9)
    _same_cycles(fast, lc.find_limit_cycles(L, relay, A, w, method="polylines"))


@pytest.mark.parametrize("K", [0.5, 4.0, 10.0])
def test_amplitude_search_on_the_backlash_around_a_third_order_loop(K):
    N = describing.BacklashNonlinearity(0.1)
    A, w = 0.1 * (1 + np.logspace(-6, 3, 500)), np.logspace(-2, 1, 500)
    fast = lc.find_limit_cycles(_third_order(K), N, A, w, method="amplitude")
    _same_cycles(fast, lc.find_limit_cycles(_third_order(K), N, A, w, method="polylines"))
    assert (len(fast) > 0) == (K > 0.5)  # K = 0.5: inside the margin, no cycle


def test_amplitude_search_on_a_loop_with_none():
    # 1/(s + 1) never reaches the negative real axis: no relay cycle, by either search
    L = control.tf([1.0], [1.0, 1.0])
    relay = describing.CoulombNonlinearity(1.0)
    A, w = np.geomspace(1e-3, 1e3, 300), np.geomspace(1e-2, 1e2, 300)
    assert lc.find_limit_cycles(L, relay, A, w, method="amplitude") == []
    assert lc.find_limit_cycles(L, relay, A, w, method="polylines") == []


def test_amplitude_search_refuses_a_non_monotonic_describing_function():
    # the Chinniah friction's DF falls then rises with the velocity amplitude (its negative
    # slope a2): "auto" intersects the polylines for it, "amplitude" says why it cannot
    L = loops.open_loop(P, "mil", "friction")
    N = lc.cut_describing_function(P, "friction")
    A, w = np.geomspace(1e-6, 10.0, 400), np.logspace(-2, 5, 800)
    assert lc._locus_parameter(N(A)) is None
    with pytest.raises(ValueError, match="strictly monotonic"):
        lc.find_limit_cycles(L, N, A, w, method="amplitude")
    _same_cycles(lc.find_limit_cycles(L, N, A, w),
                 lc.find_limit_cycles(L, N, A, w, method="polylines"))


def test_refined_cycles_against_least_squares_and_the_lu_route():
    # A study's cycles (Newton on the modal form) against the previous route: scipy's
    # least_squares on python-control's own evaluation of L(jω) (and the closed-form DF) from
    # starts 1% away, and each cycle's classification by limit_cycle_at (LU solves of
    # (jωI - A) for L): the same roots to 1e-9 relative (both converge to |1 + N·L| of
    # rounding; the roots' conditioning is below 1e3), the same labels and validity, and the
    # same number of cycles as the polylines search.
    from scipy.optimize import least_squares

    grid = [dataclasses.replace(P, KposMIL=kp, Kinner=ki)
            for kp in (1e4, 1.5e5, 3e5, 5e5) for ki in (0.0, 0.5, 1.0)]
    n = 0
    for p in grid:
        L = loops.open_loop(p, "mil", "backlash")
        N = lc.backlash_df_callable(p.b)
        cycles = lc.limit_cycles(p, "mil", n_amplitudes=300, n_omega=1500)
        assert len(cycles) == len(lc.limit_cycles(p, "mil", n_amplitudes=300, n_omega=1500,
                                                  method="polylines"))
        for c in cycles:
            def g(x, L=L, b=p.b):
                v = 1 + complex(describing.backlash_df(math.exp(x[0]), b)) * complex(
                    L(1j * math.exp(x[1])))
                return [v.real, v.imag]

            sol = least_squares(g, [math.log(1.01 * c.amplitude), math.log(0.99 * c.omega)],
                                xtol=1e-15, ftol=1e-15, gtol=1e-15)
            assert math.exp(sol.x[0]) == pytest.approx(c.amplitude, rel=1e-9)
            assert math.exp(sol.x[1]) == pytest.approx(c.omega, rel=1e-9)
            ref = lc.limit_cycle_at(L, N, c.amplitude, c.omega)
            assert (ref.stability, ref.stable, ref.loeb_stable) == (c.stability, c.stable,
                                                                   c.loeb_stable)
            assert ref.validity.reasons == c.validity.reasons
            assert ref.validity.filter_ratio == pytest.approx(c.validity.filter_ratio, rel=1e-9)
            scale = float(np.max(np.abs(ref.validity.cycle_roots)))  # the roots' rounding
            assert abs(ref.other_roots_max_real - c.other_roots_max_real) <= 1e-12 * scale
            n += 1
    assert n >= 10


_P = EHAParameters()


@pytest.mark.parametrize("config, p", [
    ("mil", _P), ("mil", dataclasses.replace(_P, KposMIL=3e5)),
    ("conventional", dataclasses.replace(_P, KposConv=4.05 * _P.KposConv))])
def test_compiled_route_finds_the_same_cycles(config, p):
    # a study's route (the numba kernels of the modal sums) against the numpy route
    ref = lc.limit_cycles(p, config, n_amplitudes=300, n_omega=1500)
    ours = lc.limit_cycles(p, config, n_amplitudes=300, n_omega=1500, compiled=True)
    assert len(ours) == len(ref)
    for a, b in zip(ref, ours, strict=True):
        assert a.stable == b.stable
        assert b.omega == pytest.approx(a.omega, rel=1e-10)
        assert b.amplitude == pytest.approx(a.amplitude, rel=1e-10)
