"""Numba kernel of the nonlinear actuator model: right-hand side and fixed-step RK4 loop.

Private to :mod:`eha_lti.simulate`, which documents the model, packs the arrays and
checks every argument.  Nothing here validates its input.

Layout
------
``prm`` (float64, ``N_PRM``) holds the parameters at the indices below, ``flags`` (int64,
``N_FLAGS``) the switches, the state vector (float64, ``N_STATE``) is
``[Ic, omega_m, theta_m, P1, P2, x, xdot, z_speed, z_inner, theta_p]``: the first
``N_ODE`` are integrated by RK4, ``theta_p`` is the play operator's state, updated after
every step.  Output arrays have ``N_OUT`` rows, ``OUT_COLUMNS``, one column per stored sample.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# --- parameter indices ---------------------------------------------------------------------
(P_LC, P_RC, P_KC, P_KW, P_KV, P_JPM, P_TDB, P_DP, P_A, P_X0, P_BETA, P_VLINE, P_LEAK,
 P_XI, P_PPIPE, P_M, P_BLOAD, P_A1, P_A2, P_A3, P_BHALF, P_KP, P_KI, P_KPOS, P_KB,
 P_GINT, P_GDIR, P_SIGMA, P_WBAND, P_VBAND,
 # derived: 1/Lc, 1/Jpm, 1/M, A/Dp, βe/(Vl + A x0)
 P_INV_LC, P_INV_JPM, P_INV_M, P_A_DP, P_BETA_V) = range(35)
N_PRM = 35

# --- flag indices ----------------------------------------------------------------------------
F_MIL, F_BACKLASH, F_COULOMB, F_CHINNIAH, F_VOLUME = range(5)
N_FLAGS = 5

# --- state indices ---------------------------------------------------------------------------
S_IC, S_WM, S_TM, S_P1, S_P2, S_X, S_V, S_ZS, S_ZI, S_TP = range(10)
N_ODE = 9
N_STATE = 10

OUT_COLUMNS = ("t", "xd", "x", "xdot", "omega_m", "theta_m", "theta_p", "omega_p", "P1", "P2",
               "Ic", "Vc", "omega_d")
N_OUT = len(OUT_COLUMNS)

# --- kernel status codes -----------------------------------------------------------------------
OK = 0
DIVERGED = 1


@njit(cache=True)
def contact(s, prm, flags):
    """1.0 when the backlash transmits motion and torque (at a face, motor not leaving it)."""
    b = prm[P_BHALF]
    if flags[F_BACKLASH] == 0 or b <= 0.0:
        return 1.0
    delta = s[S_TM] - s[S_TP]
    tol = 1e-12 * (b + abs(s[S_TM]))
    if delta >= b - tol and s[S_WM] >= 0.0:
        return 1.0
    if delta <= -b + tol and s[S_WM] <= 0.0:
        return 1.0
    return 0.0


@njit(cache=True)
def controller(s, xd, prm, flags):
    """Speed demand ωd [rad/s] and motor voltage Vc [V] of the state ``s``."""
    omega_d = prm[P_KPOS] * (xd - s[S_X])  # Eq. (27)
    if flags[F_MIL] != 0:
        e_inner = s[S_WM] - prm[P_A_DP] * s[S_V]
        omega_inner = prm[P_GINT] * s[S_ZI] + prm[P_GDIR] * e_inner  # Eq. (25)
        omega_d += prm[P_SIGMA] * omega_inner - prm[P_KB] * s[S_V]  # Fig. 11
    V_c = prm[P_KP] * (omega_d - s[S_WM]) + prm[P_KI] * s[S_ZS]  # Eq. (26)
    return omega_d, V_c


@njit(cache=True)
def motor_torque_ext(s, c, prm):
    """Net torque on the motor before Coulomb friction [N·m]: Kc Ic - Kv ωm - c·T_pump."""
    T_pump = prm[P_DP] * (s[S_P1] - s[S_P2] + 2.0 * prm[P_PPIPE])
    return prm[P_KC] * s[S_IC] - prm[P_KV] * s[S_WM] - c * T_pump


@njit(cache=True)
def load_force_ext(s, prm):
    """Net force on the load before Chinniah friction [N]: A (P1 - P2) - B ẋ."""
    return prm[P_A] * (s[S_P1] - s[S_P2]) - prm[P_BLOAD] * s[S_V]


@njit(cache=True)
def chamber_volumes(x, prm, flags):
    """Volumes of chambers 1 and 2 including the line volume [m³]."""
    if flags[F_VOLUME] != 0:
        return (prm[P_VLINE] + prm[P_A] * (prm[P_X0] + x),
                prm[P_VLINE] + prm[P_A] * (prm[P_X0] - x))
    v = prm[P_VLINE] + prm[P_A] * prm[P_X0]
    return v, v


@njit(cache=True)
def motor_friction(wm, T_ext, stuck, prm, flags):
    """Motor friction torque [N·m]: Coulomb with stiction, or the constant TDB."""
    tdb = prm[P_TDB]
    if flags[F_COULOMB] == 0:
        return tdb  # the linear model's constant disturbance torque TDB
    if stuck != 0 or wm == 0.0:
        return min(max(T_ext, -tdb), tdb)  # static: balances the drive up to TDB
    return tdb if wm > 0.0 else -tdb


@njit(cache=True)
def load_friction(v, F_ext, stuck, prm, flags):
    """Chinniah load friction [N], Eqs. (1)-(3), with stiction (0 when switched off)."""
    if flags[F_CHINNIAH] == 0:
        return 0.0
    a3 = prm[P_A3]
    if stuck != 0 or v == 0.0:
        return min(max(F_ext, -a3), a3)  # static: balances the drive up to a3
    if v > 0.0:
        return prm[P_A1] * v * v + a3 + prm[P_A2] * v
    return -prm[P_A1] * v * v - a3 + prm[P_A2] * v


@njit(cache=True)
def rhs(s, xd, c, stuck_m, stuck_l, prm, flags, ds):
    """Time derivative of the first ``N_ODE`` states into ``ds``.

    ``c`` backlash contact (0/1), ``stuck_m``/``stuck_l`` motor/load stuck (0/1).
    """
    omega_d, V_c = controller(s, xd, prm, flags)
    wm = s[S_WM]
    v = s[S_V]
    # Eqs. (13)-(14): Lc dIc/dt = Vc - Rc Ic - Kω ωm
    ds[S_IC] = (V_c - prm[P_RC] * s[S_IC] - prm[P_KW] * wm) * prm[P_INV_LC]
    # Eq. (16): Jpm dωm/dt = Kc Ic - Kv ωm - T_f - c·Dp(P1 - P2 + 2 Ppipe)
    T_ext = motor_torque_ext(s, c, prm)
    ds[S_WM] = (T_ext - motor_friction(wm, T_ext, stuck_m, prm, flags)) * prm[P_INV_JPM]
    ds[S_TM] = wm
    # Eqs. (5)-(6) per chamber with the pump flow, cross-port leakage and Ppipe flow
    if flags[F_VOLUME] != 0:
        V1, V2 = chamber_volumes(s[S_X], prm, flags)
        k1 = prm[P_BETA] / V1
        k2 = prm[P_BETA] / V2
    else:
        k1 = prm[P_BETA_V]
        k2 = k1
    q_pump = prm[P_DP] * c * wm
    q_cross = prm[P_XI] * (s[S_P1] - s[S_P2])
    q_pipe = 2.0 * prm[P_XI] * prm[P_PPIPE]
    q_piston = prm[P_A] * v
    ds[S_P1] = k1 * (q_pump - q_piston - q_cross - prm[P_LEAK] * s[S_P1] - q_pipe)
    ds[S_P2] = k2 * (-q_pump + q_piston + q_cross - prm[P_LEAK] * s[S_P2] + q_pipe)
    # Eq. (7) with B and the Chinniah friction of Eqs. (1)-(3)
    F_ext = load_force_ext(s, prm)
    ds[S_V] = (F_ext - load_friction(v, F_ext, stuck_l, prm, flags)) * prm[P_INV_M]
    ds[S_X] = v
    ds[S_ZS] = omega_d - wm
    if flags[F_MIL] != 0:
        ds[S_ZI] = wm - prm[P_A_DP] * v
    else:
        ds[S_ZI] = 0.0


@njit(cache=True)
def motor_sticks(s, dt, prm, flags):
    """Whether the motor is stuck for the next step (Karnopp band, or reversal within dt)."""
    if flags[F_COULOMB] == 0:
        return 0
    wm = s[S_WM]
    saved = s[S_WM]
    s[S_WM] = 0.0
    T_rest = motor_torque_ext(s, contact(s, prm, flags), prm)  # drive at rest
    s[S_WM] = saved
    if abs(T_rest) > prm[P_TDB]:
        return 0
    if abs(wm) < prm[P_WBAND]:
        return 1
    T_ext = motor_torque_ext(s, contact(s, prm, flags), prm)
    accel = (T_ext - motor_friction(wm, T_ext, 0, prm, flags)) / prm[P_JPM]
    if wm * accel < 0.0 and abs(wm) <= abs(accel) * dt:
        return 1  # the sliding friction would stop the motor within this step
    return 0


@njit(cache=True)
def load_sticks(s, dt, prm, flags):
    """Whether the load is stuck for the next step (Karnopp band, or reversal within dt)."""
    if flags[F_CHINNIAH] == 0:
        return 0
    v = s[S_V]
    if abs(prm[P_A] * (s[S_P1] - s[S_P2])) > prm[P_A3]:  # drive at rest
        return 0
    if abs(v) < prm[P_VBAND]:
        return 1
    F_ext = load_force_ext(s, prm)
    accel = (F_ext - load_friction(v, F_ext, 0, prm, flags)) / prm[P_M]
    if v * accel < 0.0 and abs(v) <= abs(accel) * dt:
        return 1  # the sliding friction would stop the load within this step
    return 0


@njit(cache=True)
def rhs_ode(s, xd, prm, flags):
    """The model as one ODE (for python-control's nlsys): ``dθp/dt = c·ωm``, plain Karnopp.

    Stuck when inside the velocity band with the drive within the static friction; no
    reversal prediction and no zeroing of the velocity.
    """
    c = contact(s, prm, flags)
    stuck_m = motor_sticks(s, 0.0, prm, flags)
    stuck_l = load_sticks(s, 0.0, prm, flags)
    ds = np.zeros(N_STATE)
    rhs(s, xd, c, stuck_m, stuck_l, prm, flags, ds)
    if flags[F_BACKLASH] != 0 and prm[P_BHALF] > 0.0:
        ds[S_TP] = c * s[S_WM]
    else:
        ds[S_TP] = s[S_WM]
    return ds


@njit(cache=True)
def outputs(s, t, xd, prm, flags, out, row):
    """Column ``row`` of ``out`` (rows ``OUT_COLUMNS``) from the state ``s`` at time ``t``."""
    omega_d, V_c = controller(s, xd, prm, flags)
    out[0, row] = t
    out[1, row] = xd
    out[2, row] = s[S_X]
    out[3, row] = s[S_V]
    out[4, row] = s[S_WM]
    out[5, row] = s[S_TM]
    out[6, row] = s[S_TP]
    out[7, row] = contact(s, prm, flags) * s[S_WM]
    out[8, row] = s[S_P1]
    out[9, row] = s[S_P2]
    out[10, row] = s[S_IC]
    out[11, row] = V_c
    out[12, row] = omega_d


@njit(cache=True)
def run(prm, flags, s0, xd_half, dt, n_steps, stride, bounds, out, s_end):
    """Integrate ``n_steps`` fixed RK4 steps of ``dt`` from ``s0``; a column every ``stride``.

    ``out`` has shape ``(N_OUT, n_rows)``; ``xd_half[j]`` is the demand at ``t = j·dt/2``.
    Returns ``(status, step, state)``: ``status`` ``OK`` or ``DIVERGED`` (then ``step`` is
    the index of the step that left the bounds and ``state`` the index of the first
    offending state).  ``s_end`` receives the last state (on divergence: the offending one).

    Each step: the stick decisions (stuck velocities set to 0) and the backlash contact
    are made at the step's start and frozen over its four RK4 stages; after the step the
    play operator moves θp and the pump volume of the step is corrected to ``Dp·Δθp``.
    """
    s = s0.copy()
    s_new = np.empty(N_STATE)
    tmp = np.empty(N_STATE)
    k1 = np.empty(N_STATE)
    k2 = np.empty(N_STATE)
    k3 = np.empty(N_STATE)
    k4 = np.empty(N_STATE)
    b = prm[P_BHALF]
    has_backlash = flags[F_BACKLASH] != 0 and b > 0.0
    h2 = 0.5 * dt
    h6 = dt / 6.0
    stuck_m = motor_sticks(s, dt, prm, flags)
    if stuck_m:
        s[S_WM] = 0.0
    stuck_l = load_sticks(s, dt, prm, flags)
    if stuck_l:
        s[S_V] = 0.0
    outputs(s, 0.0, xd_half[0], prm, flags, out, 0)
    row = 1
    for k in range(n_steps):
        c = contact(s, prm, flags)
        xa = xd_half[2 * k]
        xm = xd_half[2 * k + 1]
        xb = xd_half[2 * k + 2]
        tmp[S_TP] = s[S_TP]
        rhs(s, xa, c, stuck_m, stuck_l, prm, flags, k1)
        for i in range(N_ODE):
            tmp[i] = s[i] + h2 * k1[i]
        rhs(tmp, xm, c, stuck_m, stuck_l, prm, flags, k2)
        for i in range(N_ODE):
            tmp[i] = s[i] + h2 * k2[i]
        rhs(tmp, xm, c, stuck_m, stuck_l, prm, flags, k3)
        for i in range(N_ODE):
            tmp[i] = s[i] + dt * k3[i]
        rhs(tmp, xb, c, stuck_m, stuck_l, prm, flags, k4)
        for i in range(N_ODE):
            s_new[i] = s[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        # Play operator: θp_new = clip(θp, θm_new - b, θm_new + b); the pump volume of the
        # step is made exactly Dp·Δθp (RK4 delivered Dp·c·Δθm).
        if has_backlash:
            tp = min(max(s[S_TP], s_new[S_TM] - b), s_new[S_TM] + b)
            dvol = prm[P_DP] * ((tp - s[S_TP]) - c * (s_new[S_TM] - s[S_TM]))
            if dvol != 0.0:
                V1, V2 = chamber_volumes(s_new[S_X], prm, flags)
                s_new[S_P1] += prm[P_BETA] / V1 * dvol
                s_new[S_P2] -= prm[P_BETA] / V2 * dvol
            s_new[S_TP] = tp
        else:
            s_new[S_TP] = s_new[S_TM]
        for i in range(N_ODE):
            if not abs(s_new[i]) <= bounds[i]:
                for j in range(N_STATE):
                    s_end[j] = s_new[j]
                return DIVERGED, k, i
        for i in range(N_STATE):
            s[i] = s_new[i]
        # Stick decisions for the next step (Karnopp): a stuck velocity is exactly 0.
        stuck_m = motor_sticks(s, dt, prm, flags)
        if stuck_m:
            s[S_WM] = 0.0
        stuck_l = load_sticks(s, dt, prm, flags)
        if stuck_l:
            s[S_V] = 0.0
        if (k + 1) % stride == 0:
            outputs(s, (k + 1) * dt, xb, prm, flags, out, row)
            row += 1
    for j in range(N_STATE):
        s_end[j] = s[j]
    return OK, n_steps, -1
