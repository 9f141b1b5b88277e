"""Exact periodic orbits: held against simulate, closed forms and independent integrations."""

import dataclasses
import json
import math

import control
import numpy as np
import pytest
import scipy.linalg
from numba import njit
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from eha_lti import EHAParameters, UserInputError, open_loop
from eha_lti import _kernel as k
from eha_lti import _orbit_kernel as ok
from eha_lti.model import STATE_NAMES, Nonlinearities, kernel_arrays
from eha_lti.oscillation import measure_oscillation
from eha_lti.periodic import (
    SECTIONS,
    Play,
    Relay,
    ShootingEquations,
    loop_periodic_orbit,
    periodic_orbit,
)
from eha_lti.simulate import simulate

P = EHAParameters()
BACKLASH_ONLY = Nonlinearities(backlash=True, coulomb=False, chinniah=False,
                               variable_volumes=False)


@pytest.fixture(scope="module")
def backlash_orbit():
    """The MIL loop with the backlash as its only nonlinearity (compare's model)."""
    return periodic_orbit(P, "mil", BACKLASH_ONLY, start="simulation")


@pytest.fixture(scope="module")
def full_orbit():
    """The MIL loop with every nonlinearity on, a 0.1 mm step demand."""
    return periodic_orbit(P, "mil", Nonlinearities(), start="simulation", xd=1e-4)


def _simulate_from(orbit, nl, dt, periods=1, xd=0.0):
    """simulate() from the orbit's section state for whole periods, dt dividing T."""
    return simulate(P, "mil", f"step:{xd!r}", duration=periods * orbit.period, dt=dt,
                    nonlinearities=nl, x_init=dict(zip(STATE_NAMES, orbit.state, strict=True)))


def _end_state(r):
    """The last state of a simulation, the integrator states recovered from ωd and Vc."""
    wm, v, x = r.omega_m[-1], r.xdot[-1], r.x[-1]
    xd = r.xd[-1]
    z_speed = (r.Vc[-1] - P.Kp * (r.omega_d[-1] - wm)) / P.KI  # Eq. (26)
    inner = r.omega_d[-1] - P.KposMIL * (xd - x) + P.KB * v  # Fig. 11, σ = +1
    z_inner = (inner + P.Kinner * (wm - P.A / P.Dp * v)) / P.Pinner  # printed Ginner
    return np.array([r.Ic[-1], wm, r.theta_m[-1], r.P1[-1], r.P2[-1], x, v, z_speed, z_inner,
                     r.theta_p[-1]])


# ------------------------------------------------------------------ the model is simulate's
def test_mode_equations_are_the_simulation_kernels():
    """Bit for bit, in every mode where the kernel's friction and contact agree with it."""
    rng = np.random.default_rng(1)
    for config in ("conventional", "mil"):
        for nl in (Nonlinearities(), BACKLASH_ONLY,
                   Nonlinearities(coulomb=True, chinniah=True, variable_volumes=False)):
            prm, flags = kernel_arrays(P, config, nl).prm, kernel_arrays(P, config, nl).flags
            for _ in range(50):
                y = rng.standard_normal(k.N_STATE) * [1, 5, 0.1, 1e4, 1e4, 1e-3, 1e-2, 1e-2,
                                                      1e-2, 0.1]
                y[k.S_P2] = y[k.S_P1] - rng.uniform(-0.8, 0.8) * P.a3 / P.A  # |F| < a3
                for bl, c in ((ok.BL_GAP, 0.0), (ok.BL_POS, 1.0)):
                    for ld, stuck_l in ((ok.L_POS, 0), (ok.L_STUCK, 1)):
                        yy = y.copy()
                        yy[k.S_WM] = abs(yy[k.S_WM])
                        yy[k.S_V] = abs(yy[k.S_V]) if ld == ok.L_POS else 0.0
                        if not nl.chinniah and ld == ok.L_STUCK:
                            continue
                        mo = ok.M_POS if nl.coulomb else ok.M_FREE
                        ld_mode = ld if nl.chinniah else ok.L_FREE
                        mine, ref = np.zeros(k.N_STATE), np.zeros(k.N_STATE)
                        ok.mode_rhs(yy, bl, mo, ld_mode, 1e-4, prm, flags, mine)
                        k.rhs(yy, 1e-4, c, 0, stuck_l, prm, flags, ref)
                        assert np.array_equal(mine[:k.N_ODE], ref[:k.N_ODE])


def test_symmetries_hold_in_every_mode():
    """f(y + ε v) = f(y) for (b) and (c), and d/dt (z_inner - θm + (A/Dp) x) = 0 exactly."""
    rng = np.random.default_rng(2)
    for vv in (False, True):
        arrays = kernel_arrays(P, "mil", Nonlinearities(variable_volumes=vv))
        prm, flags = arrays.prm, arrays.flags
        v_b = np.zeros(k.N_STATE)
        v_b[k.S_TM] = v_b[k.S_TP] = 1.0
        v_c = np.zeros(k.N_STATE)
        v_c[k.S_X], v_c[k.S_ZI] = P.Pinner, P.KposMIL  # KposMIL·δx = σ·Pinner·δz_inner
        for _ in range(30):
            y = rng.standard_normal(k.N_STATE) * [1, 5, 0.1, 1e4, 1e4, 1e-3, 1e-2, 1e-2, 1e-2,
                                                  0.1]
            for mode in ((ok.BL_GAP, ok.M_POS, ok.L_NEG), (ok.BL_NEG, ok.M_NEG, ok.L_POS),
                         (ok.BL_POS, ok.M_STUCK, ok.L_STUCK)):
                if mode[1] == ok.M_STUCK:  # a stuck velocity is 0 in its mode
                    y[k.S_WM] = 0.0
                if mode[2] == ok.L_STUCK:
                    y[k.S_V] = 0.0
                f = np.zeros(k.N_STATE)
                ok.mode_rhs(y, *mode, 0.0, prm, flags, f)
                for v, exact in ((v_b, True), (v_c, not vv)):
                    g = np.zeros(k.N_STATE)
                    ok.mode_rhs(y + 1e-3 * v, *mode, 0.0, prm, flags, g)
                    if exact:
                        # exact up to the rounding of the shifted state
                        assert np.allclose(g, f, rtol=1e-12, atol=1e-9)
                    elif vv:
                        assert not np.allclose(g, f, rtol=1e-12, atol=1e-9)
                conserved = f[k.S_ZI] - f[k.S_TM] + P.A / P.Dp * f[k.S_X]
                assert abs(conserved) <= 1e-12 * (abs(f[k.S_TM]) + P.A / P.Dp * abs(f[k.S_X]))


# ------------------------------------------------------------------ the MIL backlash orbit
def test_simulation_returns_to_the_orbit_and_converges_with_dt(backlash_orbit):
    o = backlash_orbit
    assert o.found and o.stable
    scale = 0.5 * np.ptp(o.states, axis=0)
    errors = []
    for dt0 in (1e-5, 5e-6, 2.5e-6, 1.25e-6):
        dt = o.period / round(o.period / dt0)  # whole steps per period
        end = _end_state(_simulate_from(o, BACKLASH_ONLY, dt))
        errors.append(float(np.max(np.abs(end - o.state) / scale)))
    # simulate resolves each switching to one step: its error is first order in dt (measured
    # 8.6e-4, 2.6e-4, 1.3e-4, 1.4e-5 of each state's half range); it must fall at every
    # halving and by more than the 8 of first order over three halvings
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < errors[0] / 8
    assert errors[0] < 2e-3


def test_orbit_converged_in_the_step(backlash_orbit):
    """Period and amplitude against step halving (RK4: 16 times smaller per halving)."""
    o = backlash_orbit
    half = periodic_orbit(P, "mil", BACKLASH_ONLY, start=o.state, step=o.step / 2)
    double = periodic_orbit(P, "mil", BACKLASH_ONLY, start=o.state, step=2 * o.step)
    d_coarse = abs(double.period - o.period)
    d_fine = abs(o.period - half.period)
    assert d_fine < d_coarse / 8  # fourth order (measured 2.9e-9 s, then 1.9e-10 s)
    assert d_fine < 1e-9 * o.period
    assert abs(o.amplitude_half_ptp - half.amplitude_half_ptp) < 1e-11
    assert half.impacts == o.impacts


def test_multipliers_against_a_finite_difference_monodromy_of_simulate(backlash_orbit):
    o = backlash_orbit
    names = o.monodromy_coordinates
    assert names == STATE_NAMES  # in the gap every state is free
    scale = 0.5 * np.ptp(o.states, axis=0)
    dt = o.period / round(o.period / 1.25e-6)
    base = o.monodromy_state
    M_sim = np.zeros((len(names), len(names)))
    for j in range(len(names)):
        d = 1e-4 * scale[j]
        ends = []
        for sign in (1.0, -1.0):
            y = base.copy()
            y[j] += sign * d
            fake = dataclasses.replace(o, state=y)
            ends.append(_end_state(_simulate_from(fake, BACKLASH_ONLY, dt)))
        M_sim[:, j] = (ends[0] - ends[1]) / (2 * d)
    S = scale
    rel = (np.linalg.norm((M_sim - o.monodromy) / S[:, None] * S[None, :])
           / np.linalg.norm(o.monodromy / S[:, None] * S[None, :]))
    # simulate's switchings fall on its step grid: its finite differences carry a noise of
    # about 1 % of the matrix at dt = 1.25e-6 and a step of 1e-4 of the ranges (measured
    # 0.5 %; 1.2-3.5 % at steps 3e-5 and 3e-4, where roundoff or curvature take over)
    assert rel < 0.03
    mu = o.multipliers[o.neutral:]
    lead = mu[np.abs(mu) > 0.1]
    assert lead.size == 2  # 0.6162 and 0.2222
    mu_sim = np.linalg.eigvals(M_sim)
    for m, tol in zip(lead, (2e-3, 2e-2), strict=True):
        # eigenvalues move by about the matrix noise times their condition number
        assert np.min(np.abs(mu_sim - m)) < tol


@pytest.mark.parametrize("KposMIL", [P.KposMIL, 1.1e5])
def test_exact_jacobians_against_the_integrations_differences(KposMIL):
    # with the backlash alone every mode is affine: expm and saltation matrices replace the
    # finite differences of the integration; the same orbit (8 and 22 impacts), the same
    # multipliers (the differences' own accuracy is about 1e-4 on the neutral ones)
    p = dataclasses.replace(P, KposMIL=KposMIL)
    fd = periodic_orbit(p, "mil", BACKLASH_ONLY, start="df", exact_jacobian=False)
    ex = periodic_orbit(p, "mil", BACKLASH_ONLY, start="df")
    assert fd.found and ex.found and ex.impacts == fd.impacts and ex.residual < 1e-10
    assert ex.omega == pytest.approx(fd.omega, rel=1e-9)
    assert ex.neutral == fd.neutral == 3 and ex.stable is fd.stable is True
    lead = np.sort(np.abs(ex.multipliers[ex.neutral:]))[::-1][:2]
    ref = np.sort(np.abs(fd.multipliers[fd.neutral:]))[::-1][:2]
    assert lead == pytest.approx(ref, abs=1e-4)
    # the exact Jacobian carries the flow onto itself: the trivial multiplier is 1
    assert np.min(np.abs(ex.multipliers - 1.0)) < 1e-8


def test_neutral_multipliers_and_their_reasons(backlash_orbit):
    o = backlash_orbit
    assert o.neutral == 3
    assert "flow" in o.neutral_reasons[0]
    assert any("θm and θp" in r for r in o.neutral_reasons)
    assert any("x and z_inner" in r for r in o.neutral_reasons)
    assert np.allclose(o.multipliers[:3], 1.0, atol=1e-4)  # FD accuracy of the trivial one
    assert o.symmetry_residual < 1e-4
    others = o.multipliers[3:]
    assert np.all(np.abs(others) < 1.0) and o.stable
    # the contact releases at ωm = 0 lose directions: multipliers at 0
    assert np.sum(np.abs(others) < 1e-6) >= 2
    # z_inner - θm + (A/Dp)·x is a left eigenvector of M with eigenvalue 1
    idx = [STATE_NAMES.index(n) for n in o.monodromy_coordinates]
    grad = np.zeros(len(STATE_NAMES))
    grad[k.S_ZI], grad[k.S_TM], grad[k.S_X] = 1.0, -1.0, P.A / P.Dp
    g = grad[idx]
    assert np.allclose(g @ o.monodromy, g, rtol=0, atol=1e-4 * np.linalg.norm(g))


def test_record_csv_and_plot(backlash_orbit, tmp_path):
    o = backlash_orbit
    record = o.as_record()
    json.dumps(record)
    for key in ("config", "period", "omega", "amplitude_first_harmonic", "amplitude_half_ptp",
                "multipliers", "neutral", "stable", "residual", "modes"):
        assert key in record
    assert record["neutral"] == 3 and record["stable"] is True
    assert sum(record["mode_fractions"].values()) == pytest.approx(1.0, abs=1e-12)
    path = tmp_path / "orbit.csv"
    o.to_csv(path)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (o.t.size, 1 + len(STATE_NAMES))
    # the record ends at the located return, within the root finding's 1e-11 of T
    assert data[-1, 0] == pytest.approx(o.period, rel=1e-10)
    ax = o.plot()
    assert [line.get_label() for line in ax.get_lines()] == ["θm (input)", "θp (output)"]


def test_amplitudes_from_the_orbits_own_samples(backlash_orbit):
    o = backlash_orbit
    half_ptp = 0.5 * np.ptp(o.theta_m)  # the samples: every step and switching
    assert o.amplitude_half_ptp == pytest.approx(half_ptp, rel=1e-8)
    w = 2 * math.pi / o.period
    c1 = 2 / o.period * np.trapezoid(o.theta_m * np.exp(-1j * w * o.t), o.t)
    assert o.amplitude_first_harmonic == pytest.approx(abs(c1), rel=1e-6)  # trapezoid O(h²)


# ------------------------------------------------------------------ the full model
def test_shooting_equations_at_the_orbit_and_their_jacobian(backlash_orbit):
    """The equations hold at the orbit, their Jacobian is the derivative of their residual
    (central differences along random directions), and finishing them gives the orbit."""
    eq = ShootingEquations(backlash_orbit, P)
    x = eq.unknowns
    r = eq.residual(x, P)
    assert eq.defect(r) <= 1e-9 and r.size >= x.size  # one equation per symmetry too many
    J = eq.jacobian(x, P)
    rng = np.random.default_rng(1)
    for _ in range(3):
        d = rng.standard_normal(x.size)
        d /= np.linalg.norm(d)
        h = 1e-7
        fd = (eq.residual(x + h * d, P) - eq.residual(x - h * d, P)) / (2 * h)
        assert np.linalg.norm(fd - J @ d) <= 1e-4 * np.linalg.norm(J @ d)
    o = eq.orbit(x, P)
    assert o.found and o.omega == pytest.approx(backlash_orbit.omega, rel=1e-10)
    assert o.impacts == backlash_orbit.impacts
    # other nodes, another product of segment Jacobians: the multipliers to 1e-5
    np.testing.assert_allclose(np.sort(np.abs(o.multipliers)),
                               np.sort(np.abs(backlash_orbit.multipliers)), atol=1e-5)
    again = eq.remeshed(x, P)
    assert again.defect(again.residual(again.unknowns, P)) <= 1e-9


def test_shooting_equations_follow_the_parameter():
    """Solved by least squares at a neighbouring gain from the orbit's unknowns, the
    equations give the orbit that a long simulation at that gain settles on."""
    q0 = dataclasses.replace(P, KposMIL=2.7e5)
    q1 = dataclasses.replace(P, KposMIL=2.71e5)
    eq = ShootingEquations(periodic_orbit(q0, "mil", BACKLASH_ONLY), q0)
    x = eq.unknowns
    assert eq.defect(eq.residual(x, q1)) > 1e-6  # the orbit moves with KposMIL
    for _ in range(8):
        r = eq.residual(x, q1)
        if eq.defect(r) <= 1e-11:
            break
        x = x + np.linalg.lstsq(eq.jacobian(x, q1), -r, rcond=None)[0]
    assert eq.defect(eq.residual(x, q1)) <= 1e-10
    o = eq.orbit(x, q1)
    assert o.found and o.stable
    T = o.period
    dt = T / round(T / 5e-6)
    r = simulate(q1, "mil", "step:0.0", duration=40 * T, dt=dt, nonlinearities=BACKLASH_ONLY,
                 x_init=dict(zip(STATE_NAMES, o.state, strict=True)))
    w = measure_oscillation(r, "theta_m", window=(10 * T, 40 * T)).omega
    assert abs(w / o.omega - 1) < 1e-3


def test_shooting_equations_of_the_full_model(full_orbit):
    """With the Chinniah friction and variable volumes (differences, the drift unknown)."""
    eq = ShootingEquations(full_orbit, P, xd=1e-4)
    x = eq.unknowns
    assert eq.defect(eq.residual(x, P)) <= 1e-8
    o = eq.orbit(x, P)
    assert o.found and o.omega == pytest.approx(full_orbit.omega, rel=1e-8)


def test_shooting_equations_bad_input(backlash_orbit):
    with pytest.raises(UserInputError, match="found PeriodicOrbit"):
        ShootingEquations(dataclasses.replace(backlash_orbit, found=False), P)
    with pytest.raises(UserInputError, match="not of a Lur'e loop"):
        ShootingEquations(dataclasses.replace(backlash_orbit, config="loop"), P)


def test_full_model_stick_slip_orbit_against_simulate(full_orbit):
    o = full_orbit
    assert o.found
    assert o.mode_fractions["contact+, load stuck"] > 0.1  # the stick-slip cycle
    errors = []
    for dt0 in (1e-5, 2.5e-6):
        dt = o.period / round(o.period / dt0)
        r = _simulate_from(o, Nonlinearities(), dt, periods=20, xd=1e-4)
        osc = measure_oscillation(r, "theta_m", (0.0, 20 * o.period))
        errors.append(abs(osc.omega / o.omega - 1))
    # measured 5.8e-7 and 3.7e-8: the simulation's frequency converges to the orbit's
    assert errors[1] < errors[0] / 4
    assert errors[1] < 2e-7


def test_full_model_nearly_neutral_direction(full_orbit):
    o = full_orbit
    assert o.neutral == 2  # the flow and the θ shift; variable volumes break (c)
    mu = o.multipliers[o.neutral:]
    near = mu[np.argmin(np.abs(mu - 1))]
    assert 0 < abs(near - 1) < 1e-5  # nearly neutral, not neutral
    assert any("nearly neutral" in n for n in o.notes)
    # the same orbit with constant volumes: the direction is neutral and the orbit stable
    const = periodic_orbit(P, "mil", Nonlinearities(variable_volumes=False), start=o.state,
                           xd=1e-4)
    assert const.neutral == 3 and const.stable
    assert const.period == pytest.approx(o.period, rel=1e-6)


def test_full_model_period_converged_in_the_step(full_orbit):
    o = full_orbit
    periods = [periodic_orbit(P, "mil", Nonlinearities(), start=o.state, xd=1e-4,
                              step=h).period for h in (4e-5, 2e-5, 1e-5)]
    d1, d2 = abs(periods[0] - periods[1]), abs(periods[1] - periods[2])
    assert d2 < d1 / 8 and d2 < 1e-9 * o.period


def test_motor_stick_slip_with_the_backlash():
    """Coulomb motor friction with the backlash: the motor sticks once per half period."""
    nl = Nonlinearities(chinniah=False, variable_volumes=False)
    o = periodic_orbit(P, "mil", nl, start="df")
    assert o.found and o.stable and o.neutral == 3
    assert 0 < o.mode_fractions["gap, motor stuck"] < 0.05  # measured 0.94 %
    errors = []
    for dt0 in (1e-5, 2.5e-6):
        dt = o.period / round(o.period / dt0)
        r = _simulate_from(o, dataclasses.replace(nl, omega_band=1e-6), dt, periods=10)
        errors.append(abs(measure_oscillation(r, "theta_m", (0.0, 10 * o.period)).omega
                          / o.omega - 1))
    # measured 2.0e-4 and 8.8e-6 (with the default Karnopp band of 1e-3 rad/s the finer run
    # stays 7.4e-5 off: the band is a device of the fixed step, not of the model)
    assert errors[1] < errors[0] / 4 and errors[1] < 1e-4


# ------------------------------------------------------------------ no orbit
def test_conventional_loop_comes_to_rest():
    o = periodic_orbit(P, "conventional", BACKLASH_ONLY, start="simulation")
    assert not o.found and "rest" in o.reason
    assert o.stable is None and math.isnan(o.period)
    json.dumps(o.as_record())
    with pytest.raises(UserInputError, match="no orbit"):
        o.to_csv("unused.csv")
    o = periodic_orbit(P, "conventional", BACKLASH_ONLY, start={"theta_m": 0.03})
    assert not o.found and "rest" in o.reason


def test_df_start_without_a_describing_function_cycle():
    o = periodic_orbit(P, "conventional", BACKLASH_ONLY, start="df")
    assert not o.found and "describing-function" in o.reason


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kwargs, match", [
    ({"config": "speed"}, "config"),
    ({"nonlinearities": Nonlinearities(backlash=False, coulomb=False, chinniah=False)},
     "nonlinearities"),
    ({"start": np.full(10, np.nan)}, "start"),
    ({"start": np.zeros(3)}, "start"),
    ({"start": "dff"}, "start"),
    ({"start": {"omega": 1.0}}, "start"),
    ({"nonlinearities": Nonlinearities(backlash=False)}, "start"),
    ({"section": "impact"}, "section"),
    ({"nonlinearities": Nonlinearities(chinniah=False), "section": "load_breakaway+"},
     "section"),
    ({"step": 1e-3}, "step"),
    ({"xd": 1.0}, "xd"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(UserInputError, match=match):
        periodic_orbit(P, **{"config": "mil", "nonlinearities": BACKLASH_ONLY, **kwargs})


def test_df_start_needs_a_backlash():
    with pytest.raises(UserInputError, match="start='df'"):
        periodic_orbit(dataclasses.replace(P, b=0.0), "mil", Nonlinearities(), start="df")


def test_bad_loop_input():
    L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    with pytest.raises(UserInputError, match="nonlinearity"):
        loop_periodic_orbit(L, "relay")
    with pytest.raises(UserInputError, match="strictly proper"):
        loop_periodic_orbit(control.tf([1.0, 0.0, 0.0, 1.0], [1.0, 3.0, 2.0, 1.0]), Relay(1.0))
    with pytest.raises(UserInputError, match="L must be"):
        loop_periodic_orbit(np.eye(2), Relay(1.0))
    with pytest.raises(UserInputError, match="start"):
        loop_periodic_orbit(L, Relay(1.0), start=np.array([np.inf, 0.0, 0.0]))
    with pytest.raises(UserInputError, match="Play.b"):
        Play(-1.0)
    assert SECTIONS[0] == "impact+"


# ------------------------------------------------------------------ Lur'e loops
def _tsypkin_half_period(residues, poles, guess):
    """Half period θ of the symmetric relay oscillation from the partial fractions of L.

    ``L(s) = Σ r_i/(s - p_i)`` with a relay ``u = T sign(e)``, ``e = -y``.  On the half
    period ``(0, θ)`` with ``u = +T`` each mode ``z_i`` (``ż = p z + r u``, ``y = Σ z``)
    obeys ``z(θ) = e^{pθ} z(0) + (rT/p)(e^{pθ} - 1)``; the symmetric oscillation has
    ``z(θ) = -z(0)``, so ``z_i(0) = -(r_i T/p_i) tanh(p_i θ/2)`` (``-r T θ/2`` for ``p = 0``).
    The relay switches at ``e = -y = 0``: ``Σ (r_i/p_i) tanh(p_i θ/2) = 0``, a condition
    free of ``T`` and of the loop gain.  For ``1/(s(s+1)(s+2))``, with ``r = (1/2, -1, 1/2)``
    at ``p = (0, -1, -2)``: ``θ/4 - tanh(θ/2) + tanh(θ)/4 = 0``.
    """
    def condition(theta):
        return sum(r * theta / 2 if p == 0 else r / p * math.tanh(p * theta / 2)
                   for r, p in zip(residues, poles, strict=True))

    return brentq(condition, 0.5 * guess, 2 * guess, xtol=1e-15, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("den, residues, poles, gain", [
    ([1.0, 3.0, 2.0, 0.0], (0.5, -1.0, 0.5), (0.0, -1.0, -2.0), 1.0),
    ([1.0, 6.0, 11.0, 6.0], (0.5, -1.0, 0.5), (-1.0, -2.0, -3.0), 10.0),
])
def test_relay_period_is_tsypkins(den, residues, poles, gain):
    L = control.tf([gain], den)
    orbit = loop_periodic_orbit(L, Relay(2.0))
    dfw = orbit.notes[0]
    theta = _tsypkin_half_period(residues, poles, math.pi / 2)
    assert orbit.found and orbit.stable, dfw
    assert orbit.period == pytest.approx(2 * theta, rel=1e-10)  # measured 1e-13
    assert orbit.neutral == 1 and orbit.impacts == 0
    assert [m.mode for m in orbit.modes] == ["relay+", "relay-"]
    assert orbit.modes[0].t_end == pytest.approx(theta, rel=1e-10)  # symmetric


def test_relay_multipliers_against_saltation_matrices():
    """The monodromy over one period, written out: M = S Φ(θ) S Φ(θ) at the switch to +."""
    L = control.ss(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]))
    orbit = loop_periodic_orbit(L, Relay(1.0))
    A, B, C = np.asarray(L.A), np.asarray(L.B)[:, 0], np.asarray(L.C)[0]
    theta = orbit.period / 2
    x0 = orbit.state  # at the switch to +: e = -C x = 0
    Phi = scipy.linalg.expm(A * theta)
    x1 = orbit.states[np.argmin(np.abs(orbit.t - theta))]
    n = -C  # ∇e

    def saltation(x, u_before, u_after):
        f_minus, f_plus = A @ x + B * u_before, A @ x + B * u_after
        return np.eye(3) + np.outer(f_plus - f_minus, n) / (n @ f_minus)

    M = saltation(x0, -1.0, 1.0) @ Phi @ saltation(x1, 1.0, -1.0) @ Phi
    mu = np.sort(np.abs(np.linalg.eigvals(M)))[::-1]
    mine = np.sort(np.abs(orbit.multipliers))[::-1]
    assert mu[0] == pytest.approx(1.0, abs=1e-9)  # the flow
    assert np.allclose(mine, mu, rtol=1e-6, atol=1e-9)  # 0.13956, 8.4e-6


@njit(cache=True)
def _play_loop_rk4(A, B, C, b, x0, u0, dt, n):
    """Brute force: RK4 on ẋ = A x + B u, the play operator applied after every step."""
    x = x0.copy()
    u = u0
    e_out = np.empty(n + 1)
    e_out[0] = -(C @ x)
    for i in range(n):
        k1 = A @ x + B * u
        k2 = A @ (x + 0.5 * dt * k1) + B * u
        k3 = A @ (x + 0.5 * dt * k2) + B * u
        k4 = A @ (x + dt * k3) + B * u
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        e = -(C @ x)
        u = min(max(u, e - b), e + b)
        e_out[i + 1] = e
    return e_out


def _brute_period(L, b, orbit, dt, periods):
    A, B, C = (np.ascontiguousarray(np.asarray(m, float)) for m in (L.A, L.B[:, 0], L.C[0]))
    n = int(round(periods * orbit.period / dt))
    e = _play_loop_rk4(A, B, C, b, orbit.state[:-1].copy(), float(orbit.state[-1]), dt, n)
    t = dt * np.arange(n + 1)
    level = 0.5 * (e.max() + e.min())
    up = np.flatnonzero((e[:-1] < level) & (e[1:] >= level))
    t_up = t[up] + dt * (level - e[up]) / (e[up + 1] - e[up])
    return (t_up[-1] - t_up[0]) / (up.size - 1), 0.5 * np.ptp(e)


@pytest.mark.parametrize("L, b", [
    (control.ss(control.tf([5.0], [1.0, 1.0, 0.0])), 0.1),
    (control.ss(control.tf([40.0], [1.0, 7.0, 10.0, 0.0])), 0.1),
])
def test_play_loop_against_brute_force(L, b):
    orbit = loop_periodic_orbit(L, Play(b))
    assert orbit.found and orbit.stable
    errors = []
    for dt in (2e-4, 5e-5):
        period, amp = _brute_period(L, b, orbit, dt, periods=8)
        errors.append((abs(period / orbit.period - 1), abs(amp / orbit.amplitude_half_ptp - 1)))
    # the brute force resolves each contact change to one step: its period error is first
    # order in dt (measured 2.4e-4 then 6.1e-5 for the first loop, 4 times smaller for a 4
    # times smaller step) and its sampled amplitude error about as large
    assert errors[1][0] < errors[0][0] / 2
    assert errors[1][0] < 2e-4 and errors[1][1] < 3e-4


def _play_flow(A, B, C, b, z0, duration, atol):
    """The play-operator loop (``D = 0``) by DOP853 with its own switching events."""
    z, t = np.array(z0, float), 0.0
    d = -C @ z[:-1] - z[-1]
    rate = -C @ (A @ z[:-1] + B * z[-1])
    mode = 1 if (d >= b * (1 - 1e-9) and rate > 0) else (
        -1 if (d <= -b * (1 - 1e-9) and rate < 0) else 0)
    while t < duration:
        if mode == 0:  # gap: u frozen; impact when e - u reaches ±b
            def f(t, z):
                return np.append(A @ z[:-1] + B * z[-1], 0.0)

            def plus(t, z):
                return (-C @ z[:-1] - z[-1]) - b

            def minus(t, z):
                return (-C @ z[:-1] - z[-1]) + b

            plus.terminal = minus.terminal = True
            plus.direction, minus.direction = 1, -1
            events = [plus, minus]
        else:  # contact: u moves with e; release when ė changes sign
            def f(t, z):
                dx = A @ z[:-1] + B * z[-1]
                return np.append(dx, -C @ dx)

            def release(t, z, s=mode):
                return s * (-C @ (A @ z[:-1] + B * z[-1]))

            release.terminal = True
            release.direction = -1
            events = [release]
        sol = solve_ivp(f, (t, duration), z, method="DOP853", rtol=1e-12, atol=atol,
                        events=events)
        z, t = sol.y[:, -1], sol.t[-1]
        if sol.status == 1:
            hit = next(i for i, te in enumerate(sol.t_events) if te.size)
            if mode == 0:
                mode = 1 if hit == 0 else -1
                z[-1] = -C @ z[:-1] - mode * b
            else:
                mode = 0
    return z


def test_backlash_cut_orbit_solves_the_loop():
    """The describing function's own model: the orbit against an adaptive integration.

    A fixed-step brute force does not serve here: its one-step contact errors act like a
    small change of the model, to which this orbit's period is extremely sensitive (the
    brute force gives 0.62, 0.69 and 1.04 s at dt = 2e-6, 1e-6, 5e-7 against 0.7486 s).
    """
    L = open_loop(P, "mil", "backlash")
    orbit = loop_periodic_orbit(L, Play(P.b))
    A, B, C = np.asarray(L.A), np.asarray(L.B)[:, 0], np.asarray(L.C)[0]
    scale = np.max(np.abs(orbit.states), axis=0)
    atol = 1e-14 * scale
    errors = []
    i = 0
    while True:  # windows of 10 ms from the orbit's own samples
        j = int(np.searchsorted(orbit.t, orbit.t[i] + 0.01))
        if j >= orbit.t.size:
            break
        z = _play_flow(A, B, C, P.b, orbit.states[i], orbit.t[j] - orbit.t[i], atol)
        errors.append(float(np.max(np.abs(z - orbit.states[j]) / scale)))
        i = j
    assert len(errors) > 50
    assert max(errors) < 1e-9  # measured 4.9e-11 (DOP853 at rtol 1e-12)
    z = _play_flow(A, B, C, P.b, orbit.states[0], orbit.period, atol)
    # the whole period in one piece: the gap phases amplify the reference integration's
    # error, by an amount that depends on where the period starts and on the last digits of
    # the orbit: measured 3e-10 to 2.7e-6 from the starting phases 0, 0.1, 0.25 and 0.5 of
    # the period, and 2.5e-5 from phase 0 of the orbit found from the polyline search's
    # describing-function cycle (its period equal to 6e-12).  The windows above are the
    # accuracy check; this one fails for a period off by 2e-6 or more (the period taken 1e-6
    # and 1e-5 too long gives 6e-5 and 6e-4).
    assert np.max(np.abs(z - orbit.states[0]) / scale) < 1e-4


def test_backlash_cut_orbit_is_the_describing_functions_model():
    """The describing function's own model oscillates far below the DF's frequency."""
    L = open_loop(P, "mil", "backlash")
    orbit = loop_periodic_orbit(L, Play(P.b))
    assert orbit.found and orbit.neutral == 2  # the flow and the equilibrium shift
    assert orbit.omega < 0.3 * 35.39  # DF: 35.39 rad/s; the exact orbit: 8.39 rad/s
    assert orbit.amplitude_half_ptp / P.b == pytest.approx(2.303, abs=1e-3)


# --------------------------------------------------------------------------- eha-lti orbit
def test_cli_orbit_json_record(capsys, backlash_orbit):
    from eha_lti.cli import main

    assert main(["orbit", "--nonlinearities", "backlash", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)["results"]
    assert {"config", "period", "omega", "amplitude_first_harmonic", "amplitude_half_ptp",
            "multipliers", "neutral", "stable", "residual", "modes"} <= set(record)
    # the CLI's orbit (simulation start) is the library's (DF start): the same isolated cycle
    assert record["omega"] == pytest.approx(backlash_orbit.omega, rel=1e-9)
    assert record["neutral"] == 3 and record["stable"] is True
    assert all(len(m) == 2 for m in record["multipliers"])


def test_cli_orbit_falls_back_on_the_df_start(capsys):
    # the full model from rest settles at xd = 0 while the stick-slip cycle exists beside it
    from eha_lti.cli import main

    assert main(["orbit"]) == 0
    out = capsys.readouterr().out
    assert "from a simulation from rest (θm(0) = b): motion came to rest" in out
    assert "ω = 84.73" in out


def test_cli_orbit_bad_input(capsys):
    from eha_lti.cli import main

    assert main(["orbit", "--nonlinearities", "variable_volumes"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nonlinearities must switch" in err
    assert main(["orbit", "--step", "1"]) == 2
    assert "step" in capsys.readouterr().err


def test_the_period_found_is_the_minimal_one(backlash_orbit):
    # V0 = (1 + 1e-5)·A·x0: a multiplier near -0.55 makes the transient alternate between
    # periods, so twice the period repeats first; the orbit must not be double-covered.
    # Definition: for every proper divisor m of the returns, θm(t + T/m) differs from θm(t).
    q = dataclasses.replace(P, V0=(1 + 1e-5) * P.A * P.x0)
    o = periodic_orbit(q, "mil", BACKLASH_ONLY, start=backlash_orbit.state)
    assert o.found
    tt = np.linspace(0.0, o.period, 4000, endpoint=False)
    for m in range(2, o.returns + 1):
        if o.returns % m == 0:
            shifted = np.interp(tt + o.period / m, o.t - o.t[0], o.theta_m, period=o.period)
            here = np.interp(tt, o.t - o.t[0], o.theta_m)
            assert np.max(np.abs(shifted - here)) > 0.1 * P.b, m
    # and the cycle has its fundamental at 2π/T (a double cover would have |c1| = 0)
    assert o.amplitude_first_harmonic > 2 * P.b
