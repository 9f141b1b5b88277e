"""Describing-function predictions held against the nonlinear simulation.

:func:`compare` sets each limit cycle predicted by :func:`eha_lti.limit_cycles.limit_cycles`
beside the oscillation that :func:`eha_lti.simulate.simulate` produces for the same
configuration, with the relative differences.  :func:`harmonic_balance` refines the
first-harmonic prediction with several odd harmonics of the backlash loop, for the cases
where the oscillation is far from a sinusoid.

The simulation used for the comparison has the backlash as its only nonlinearity by default
(``Nonlinearities(backlash=True, coulomb=False, chinniah=False, variable_volumes=False)``):
that is the nonlinearity the describing function describes.  Pass ``nonlinearities=`` to
compare against the full model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import root

from .limit_cycles import LimitCycle, as_siso_ss, limit_cycles
from .loops import frequency_response, open_loop
from .parameters import EHAParameters
from .simulate import Nonlinearities, Oscillation, measure_oscillation, simulate

__all__ = ["BACKLASH_ONLY", "HarmonicBalance", "Comparison", "harmonic_balance", "compare",
           "play_operator_period"]

BACKLASH_ONLY = Nonlinearities(backlash=True, coulomb=False, chinniah=False,
                               variable_volumes=False)


def play_operator_period(theta_m: np.ndarray, b: float, periods: int = 3) -> np.ndarray:
    """Steady-state output of a play operator (half-width ``b``) for one period of input.

    The period is repeated ``periods`` times from a centred start and the last one returned
    (two periods always suffice for a play operator to forget its start).

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti.compare import play_operator_period
    >>> theta_m = 0.02 * np.sin(2 * np.pi * (np.arange(8) + 0.5) / 8)
    >>> theta_p = play_operator_period(theta_m, 0.01)
    >>> theta_p.round(5).tolist()
    [-0.00235, 0.00848, 0.00848, 0.00848, 0.00235, -0.00848, -0.00848, -0.00848]
    >>> bool(np.all(np.abs(theta_m - theta_p) <= 0.01 + 1e-15))  # never beyond the free play
    True
    """
    u = np.tile(np.asarray(theta_m, float), periods)
    y = np.empty_like(u)
    state = float(u[0])
    for i, ui in enumerate(u):  # a time recursion: each sample depends on the last
        state = min(max(state, ui - b), ui + b)
        y[i] = state
    return y[-theta_m.size:]


@dataclass(frozen=True)
class HarmonicBalance:
    """A multi-harmonic balance solution of the backlash loop.

    Attributes
    ----------
    omega : float
        Fundamental frequency [rad/s].
    harmonics : numpy.ndarray
        Orders used (odd: 1, 3, 5, ...).
    coefficients : numpy.ndarray
        Complex θm coefficients ``c_k`` with ``θm(t) = Re Σ c_k e^{jkωt}`` [rad].
    amplitude : float
        Half the peak-to-peak excursion of the reconstructed θm [rad].
    first_harmonic : float
        ``|c_1|`` [rad].
    residual : float
        Largest harmonic residual ``|c_k + L(jkω)·P_k|`` relative to ``|c_1|``.
    converged : bool

    Examples
    --------
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.compare import HarmonicBalance, harmonic_balance
    >>> from eha_lti.limit_cycles import limit_cycles
    >>> p = EHAParameters()
    >>> [cycle] = limit_cycles(p, "mil")
    >>> hb = harmonic_balance(open_loop(p, "mil", "backlash"), p.b, cycle.omega,
    ...                       cycle.amplitude, n_harmonics=2)
    >>> isinstance(hb, HarmonicBalance), hb.harmonics.tolist(), hb.coefficients.shape
    (True, [1, 3], (2,))
    """

    omega: float
    harmonics: np.ndarray
    coefficients: np.ndarray
    amplitude: float
    first_harmonic: float
    residual: float
    converged: bool


def harmonic_balance(L: Any, b: float, omega0: float, amplitude0: float, n_harmonics: int = 5,
                     n_samples: int = 1024) -> HarmonicBalance:
    """Solve the backlash loop with ``n_harmonics`` odd harmonics (1, 3, ..., 2n-1).

    Unknowns: ω, the fundamental's amplitude (its phase fixed: ``c_1`` real-negative-imaginary,
    a sine) and the complex coefficients of the higher harmonics of θm.  Equations: for each
    harmonic ``k``, ``c_k + L(jkω)·P_k = 0`` where ``P_k`` is the k-th Fourier coefficient
    of the play operator's steady output θp over one period (the loop is ``θm = -L·θp``).
    Started from the first-harmonic solution (``omega0``, ``amplitude0``).

    Parameters
    ----------
    L : control.LTI
        The backlash cut ``L = -θm/θp``.
    b : float
        Backlash half-width [rad] (total free play ``2b``).
    omega0, amplitude0 : float
        Start: the describing-function limit cycle [rad/s], [rad].
    n_harmonics : int
        Number of odd harmonics (1 = the describing function itself).
    n_samples : int
        Samples per period for the play operator and the Fourier projection.

    Returns
    -------
    HarmonicBalance

    Examples
    --------
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.compare import harmonic_balance
    >>> from eha_lti.limit_cycles import limit_cycles
    >>> p = EHAParameters()
    >>> [cycle] = limit_cycles(p, "mil")
    >>> L = open_loop(p, "mil", "backlash")
    >>> hb1 = harmonic_balance(L, p.b, cycle.omega, cycle.amplitude, n_harmonics=1)
    >>> hb1.converged, round(hb1.omega / cycle.omega, 4)  # one harmonic: the DF itself
    (True, 1.0)
    >>> hb3 = harmonic_balance(L, p.b, cycle.omega, cycle.amplitude, n_harmonics=3)
    >>> hb3.harmonics.tolist(), hb3.converged, round(hb3.omega, 1)
    ([1, 3, 5], True, 25.8)
    """
    if n_harmonics < 1:
        raise ValueError(f"n_harmonics must be an integer >= 1; got {n_harmonics!r}")
    if not (b > 0 and math.isfinite(b)):
        raise ValueError(f"b must be finite and > 0 [rad]; got {b!r}")
    Lss = as_siso_ss(L)
    ks = np.arange(1, 2 * n_harmonics, 2)
    tau = 2 * np.pi * (np.arange(n_samples) + 0.5) / n_samples
    E = np.exp(1j * np.outer(ks, tau))  # (n_h, n_samples)

    def unpack(z: np.ndarray) -> tuple[float, np.ndarray]:
        omega = math.exp(z[0])
        c = np.empty(ks.size, complex)
        c[0] = -1j * z[1]
        c[1:] = z[2::2] + 1j * z[3::2]
        return omega, c

    def residual(z: np.ndarray) -> np.ndarray:
        omega, c = unpack(z)
        theta_m = np.real(c @ E)
        theta_p = play_operator_period(theta_m, b)
        P = 2.0 / n_samples * (np.exp(-1j * np.outer(ks, tau)) @ theta_p)
        r = (c + frequency_response(Lss, ks * omega) * P) / abs(c[0])
        return np.concatenate([[r[0].real, r[0].imag], np.ravel(np.column_stack([r[1:].real,
                                                                                 r[1:].imag]))])

    z0 = np.concatenate([[math.log(omega0), amplitude0], np.zeros(2 * (ks.size - 1))])
    sol = root(residual, z0, method="hybr", options={"xtol": 1e-12})
    omega, c = unpack(sol.x)
    theta_m = np.real(c @ E)
    res = float(np.max(np.abs(residual(sol.x))))
    return HarmonicBalance(omega=omega, harmonics=ks, coefficients=c,
                           amplitude=float(np.ptp(theta_m) / 2), first_harmonic=float(abs(c[0])),
                           residual=res, converged=bool(sol.success and res < 1e-6))


@dataclass(frozen=True)
class Comparison:
    """A describing-function limit cycle beside the simulated oscillation.

    Attributes
    ----------
    config : str
    prediction : LimitCycle or None
        The describing-function limit cycle (None when none is predicted).
    refined : HarmonicBalance or None
        Multi-harmonic refinement of the prediction.
    measured : Oscillation
        What the simulation shows (θm over the second half of the run).
    amplitude_error : float
        ``measured/predicted - 1`` for the amplitude [-] (nan without both).
    omega_error : float
        ``measured/predicted - 1`` for the frequency [-].
    refined_amplitude_error, refined_omega_error : float
        The same for the harmonic-balance refinement.
    notes : list of str
        Remarks on the comparison (e.g. an unstable predicted limit cycle).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.compare import Comparison, compare
    >>> [c] = compare(EHAParameters(), "conventional", duration=0.5)
    >>> isinstance(c, Comparison), c.prediction, c.measured.oscillating
    (True, None, False)
    """

    config: str
    prediction: LimitCycle | None
    refined: HarmonicBalance | None
    measured: Oscillation
    amplitude_error: float = math.nan
    omega_error: float = math.nan
    refined_amplitude_error: float = math.nan
    refined_omega_error: float = math.nan
    notes: list[str] = field(default_factory=list)


def compare(params: EHAParameters, config: str = "mil", duration: float = 6.0,
            nonlinearities: Nonlinearities = BACKLASH_ONLY, n_harmonics: int = 5,
            complex_df: bool = True, theta_m0: float | None = None) -> list[Comparison]:
    """Every predicted limit cycle of ``config`` beside a simulation of the actuator.

    The simulation starts at rest with the motor against one side of the free play
    (``θm0 = b``, unless given) and a zero demand; the oscillation is measured on θm over the
    second half of the run.  With no prediction, one record with ``prediction=None`` says
    whether the simulation oscillates anyway.

    Returns
    -------
    list of Comparison

    Examples
    --------
    >>> import math
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.compare import compare
    >>> [c] = compare(EHAParameters(), "mil", duration=0.5, n_harmonics=3)
    >>> round(c.prediction.omega, 2), c.refined.converged, c.measured.signal
    (35.39, True, 'theta_m')
    >>> c.measured.sustained, math.isnan(c.amplitude_error)  # 0.5 s: too short to settle
    (False, True)
    """
    cycles = limit_cycles(params, config, complex_df)
    theta0 = params.b if theta_m0 is None else theta_m0
    res = simulate(params, config, "step:0", duration=duration, nonlinearities=nonlinearities,
                   theta_m0=theta0)
    osc = measure_oscillation(res, "theta_m", (duration / 2, duration))
    if not cycles:
        return [Comparison(config, None, None, osc)]
    L = open_loop(params, config, "backlash")
    out = []
    for c in cycles:
        hb = harmonic_balance(L, params.b, c.omega, c.amplitude, n_harmonics)
        notes = []
        if not c.stable:
            notes.append("unstable limit cycle: not expected to persist in simulation")
        rel = (lambda m, p: m / p - 1) if osc.sustained else (lambda m, p: math.nan)
        out.append(Comparison(
            config, c, hb, osc, rel(osc.amplitude, c.amplitude), rel(osc.omega, c.omega),
            rel(osc.amplitude, hb.amplitude) if hb.converged else math.nan,
            rel(osc.omega, hb.omega) if hb.converged else math.nan, notes))
    return out
