"""Stability of a loop: closed-loop verdicts, gain/phase/stability margins, frequency response.

One concern, one module: stability and margins of any SISO loop from its state space (the
verdict, the crossings, the margins and the frequency response they share, on the modal
form of :mod:`eha_lti._modal`).

:func:`loop_margins` gives the margins of any SISO python-control loop ``L`` closing as
``1 + L = 0``; :func:`margins` those of a loop cut of the actuator (:mod:`eha_lti.configs`),
with the closed-loop verdict read from the poles of the whole closed loop.

Every crossing of ``L(jω)`` is found on a dense logarithmic grid of the state-space
frequency response in modal form (:mod:`eha_lti._modal`) and refined by Newton's method on
the same evaluation: python-control's
``stability_margins(..., returnall=True)`` information without its transfer-function route,
whose polynomial roots are ill-conditioned for the actuator's loops (coefficients spanning
30 decades, near-cancelling pole-zero pairs at s = 0 that leave spurious crossings).  The
verdict is always read from the closed-loop poles, never from the margins: loops with several
crossings or an unstable ``L`` make margins alone misleading.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME Dynamic Systems and Control Conference, DSCC2009-2586,
   Hollywood CA, 2009.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ._loopmatrices import check_backlash_gain, closed_loop_poles, cut_matrices
from ._modal import GRID_RTOL, MODAL_RTOL, ModalLoops
from ._validation import UserInputError, check_number, check_real_array, json_ready
from .configs import check_cut, cuts_for
from .parameters import EHAParameters

if TYPE_CHECKING:
    import control

__all__ = [
    "MIN_MARGIN_GB",
    "ClosedLoopVerdict",
    "Crossings",
    "Margins",
    "as_siso_ss",
    "closed_loop_eigenvalues",
    "cut_margins",
    "frequency_response",
    "loop_margins",
    "margins",
    "verdict",
]

#: Smallest backlash gain Gb of :func:`margins` (see there).
MIN_MARGIN_GB = 1e-3


@dataclass(frozen=True)
class ClosedLoopVerdict:
    """Closed-loop stability from the poles.

    Attributes
    ----------
    verdict : {"stable", "marginal", "unstable"}
    max_real_pole : float
        Largest real part of the closed-loop poles [1/s].
    poles : numpy.ndarray
        All closed-loop poles [1/s].

    Examples
    --------
    >>> from eha_lti.stability import ClosedLoopVerdict, verdict
    >>> v = verdict([-1.0, -2.0 + 3.0j, -2.0 - 3.0j])
    >>> isinstance(v, ClosedLoopVerdict), v.verdict, v.max_real_pole
    (True, 'stable', -1.0)
    """

    verdict: str
    max_real_pole: float
    poles: np.ndarray = field(repr=False)


def verdict(poles: Any, rtol: float = 1e-9) -> ClosedLoopVerdict:
    """Classify poles: unstable if any real part > tol, marginal if within tol of 0.

    ``tol = rtol·max(1, max|p|)`` absorbs the rounding of the eigenvalue solver on poles that
    span several decades.

    Parameters
    ----------
    poles : array_like
        Closed-loop poles [1/s], finite.
    rtol : float
        Relative tolerance, ``0 <= rtol < 1``.

    Examples
    --------
    >>> from eha_lti import EHAParameters, closed_loop_poles
    >>> from eha_lti.stability import verdict
    >>> verdict([-1.0, 1j, -1j]).verdict
    'marginal'
    >>> v = verdict([-1.0, 2.0])
    >>> v.verdict, v.max_real_pole
    ('unstable', 2.0)
    >>> verdict(closed_loop_poles(EHAParameters(), "mil")).verdict  # its pole at s = 0
    'marginal'
    >>> verdict([float("nan")])
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: poles must be finite; got nan at position 0
    """
    rtol = check_number("rtol", rtol, low=0.0, high=1.0, high_open=True)
    try:
        p = np.asarray(poles, complex).ravel()
    except (TypeError, ValueError):
        raise UserInputError(f"poles must be an array of numbers; got {poles!r}") from None
    bad = np.flatnonzero(~np.isfinite(p))
    if bad.size:
        first = p[bad[0]]
        shown = float(first.real) if first.imag == 0 or np.isnan(first.real) else complex(first)
        raise UserInputError(f"poles must be finite; got {shown!r} at position "
                             f"{int(bad[0])}")
    if p.size == 0:
        return ClosedLoopVerdict("stable", -math.inf, p)
    tol = rtol * max(1.0, float(np.max(np.abs(p))))
    max_re = float(np.max(p.real))
    word = "unstable" if max_re > tol else "marginal" if max_re >= -tol else "stable"
    return ClosedLoopVerdict(word, max_re, p)


def as_siso_ss(L: Any, name: str = "the loop") -> control.StateSpace:
    """A SISO continuous-time state space from any python-control LTI loop.

    Raises
    ------
    TypeError
        ``L`` is not a python-control LTI system.
    UserInputError
        ``L`` is MIMO, discrete-time, or improper.

    Examples
    --------
    >>> import control
    >>> from eha_lti.stability import as_siso_ss
    >>> sys = as_siso_ss(control.tf([1.0], [1.0, 1.0]))
    >>> type(sys).__name__, sys.nstates
    ('StateSpace', 1)
    >>> as_siso_ss(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: the loop must be proper: ...
    """
    import control  # here: margins() and the CLI's margins need no python-control objects

    if not isinstance(L, control.LTI):
        raise TypeError(f"{name} must be a python-control LTI system; got {type(L).__name__}")
    if L.ninputs != 1 or L.noutputs != 1:
        raise UserInputError(f"{name} must be SISO; got {L.noutputs} outputs x {L.ninputs} "
                             "inputs")
    if L.isdtime(strict=True):
        raise UserInputError(f"{name} must be continuous-time; got a discrete-time system")
    if isinstance(L, control.StateSpace):
        return L
    try:
        return control.ss(L)
    except ValueError as err:
        raise UserInputError(f"{name} must be proper: {err}") from err


@dataclass(frozen=True)
class Crossings:
    """Every gain and phase crossing of a loop ``L(jω)``.

    Attributes
    ----------
    gm : tuple of float
        Gain margin [-] at each phase crossing (``1/|L|`` where ``∠L = -180°``).
    omega_pc : tuple of float
        Phase-crossover frequencies [rad/s] (0 for a real, negative ``L(0)``).
    pm_deg : tuple of float
        Phase margin [deg] at each gain crossing (``|L| = 1``), in ``[-180, 180)``.
    omega_gc : tuple of float
        Gain-crossover frequencies [rad/s].

    Examples
    --------
    >>> import control
    >>> from eha_lti.stability import loop_margins
    >>> c = loop_margins(control.tf([4.0], [1.0, 3.0, 2.0, 0.0])).crossings
    >>> [round(w, 4) for w in c.omega_pc], [round(g, 4) for g in c.gm]  # 1.5 at √2 rad/s
    ([1.4142], [1.5])
    >>> sorted(c.as_record())
    ['gm', 'omega_gc', 'omega_pc', 'pm_deg']
    """

    gm: tuple[float, ...]
    omega_pc: tuple[float, ...]
    pm_deg: tuple[float, ...]
    omega_gc: tuple[float, ...]

    def as_record(self) -> dict[str, Any]:
        """JSON-ready lists (non-finite numbers as ``None``).

        Examples
        --------
        >>> import control
        >>> from eha_lti.stability import loop_margins
        >>> loop_margins(control.tf([1.0], [1.0, 1.0])).crossings.as_record()["omega_pc"]
        []
        """
        return json_ready({"gm": list(self.gm), "omega_pc": list(self.omega_pc),
                           "pm_deg": list(self.pm_deg), "omega_gc": list(self.omega_gc)})


@dataclass(frozen=True)
class Margins:
    """Stability margins of one loop, and the closed-loop verdict from its poles.

    Attributes
    ----------
    config, cut : str
        Configuration and loop cut (:mod:`eha_lti.configs`); ``""`` for a user's loop.
    Gb : float
        Real backlash gain used (1 for a user's loop).
    gm : float
        Gain margin as a ratio [-]: the phase crossing nearest 1 in dB (smallest
        ``|log gm|``); ``inf`` when the phase never crosses -180°.
    gm_db : float
        Gain margin [dB].
    omega_pc : float
        Its phase-crossover frequency [rad/s] (where ∠L = -180°), ``nan`` if none.
    pm_deg : float
        Phase margin [deg]: the gain crossing of smallest ``|pm|``; ``inf`` when |L| never
        crosses 1.
    omega_gc : float
        Its gain-crossover frequency [rad/s] (where |L| = 1), ``nan`` if none.
    sm : float
        Stability margin: smallest distance of ``L(jω)`` from -1 [-].
    omega_sm : float
        Frequency of the stability margin [rad/s].
    crossings : Crossings
        Every crossing, as ``stability_margins(..., returnall=True)`` lists them.
    verdict : str
        ``"stable"``, ``"marginal"`` or ``"unstable"`` from the closed-loop poles.
    max_real_pole : float
        Largest real part of the closed-loop poles [1/s].
    open_loop_unstable_poles : int
        Number of poles of L in the open right half-plane (Nyquist needs them to read the
        margins: with an unstable L, positive margins do not mean stability).

    Examples
    --------
    >>> from eha_lti import EHAParameters, Margins, margins
    >>> m = margins(EHAParameters(), "mil", "backlash")
    >>> isinstance(m, Margins), m.verdict, m.open_loop_unstable_poles
    (True, 'marginal', 1)
    >>> round(m.gm, 4), round(m.pm_deg, 2), len(m.crossings.omega_gc)
    (1.0088, 2.69, 3)
    """

    config: str
    cut: str
    Gb: float
    gm: float
    gm_db: float
    omega_pc: float
    pm_deg: float
    omega_gc: float
    sm: float
    omega_sm: float
    crossings: Crossings
    verdict: str
    max_real_pole: float
    open_loop_unstable_poles: int

    def as_record(self) -> dict[str, Any]:
        """A JSON-ready record (non-finite numbers as ``None``).

        Examples
        --------
        >>> import json
        >>> from eha_lti import EHAParameters, margins
        >>> record = margins(EHAParameters(), "speed", "backlash").as_record()
        >>> record["gm"], record["pm_deg"], record["verdict"]  # no crossings: inf -> None
        (None, None, 'stable')
        >>> json.loads(json.dumps(record))["cut"]
        'backlash'
        """
        return json_ready({
            "config": self.config, "cut": self.cut, "Gb": self.Gb, "gm": self.gm,
            "gm_db": self.gm_db, "omega_pc": self.omega_pc, "pm_deg": self.pm_deg,
            "omega_gc": self.omega_gc, "sm": self.sm, "omega_sm": self.omega_sm,
            "verdict": self.verdict, "max_real_pole": self.max_real_pole,
            "open_loop_unstable_poles": self.open_loop_unstable_poles,
            "crossings": self.crossings.as_record(),
        })


def frequency_response(sys: control.StateSpace, omega: Any) -> np.ndarray:
    """``L(jω)`` of a SISO state space on a frequency grid, in one batched solve.

    ``C (jωI - A)⁻¹ B + D`` for all ω at once (numpy's stacked ``solve``); accurate where
    the polynomial (transfer-function) form is ill-conditioned.  At a pole on the imaginary
    axis (``ω = 0`` for a loop with an integrator) the response is ``inf``.

    Parameters
    ----------
    sys : control.StateSpace
        SISO.
    omega : array_like
        Frequencies [rad/s], finite and ``>= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.stability import frequency_response
    >>> L = open_loop(EHAParameters(), "conventional", "position")
    >>> w = np.array([1.0, 10.0, 100.0])
    >>> h = frequency_response(L, w)
    >>> h.shape, h.dtype
    ((3,), dtype('complex128'))
    >>> bool(np.allclose(h, [complex(L(1j * wk)) for wk in w]))
    True
    >>> import control
    >>> frequency_response(control.ss(control.tf([1.0], [1.0, 0.0])), [0.0, 2.0]).tolist()
    [(inf+0j), -0.5j]
    >>> frequency_response(control.tf([1.0], [1.0, 0.0]), [0.0]).tolist()  # a TF is converted
    [(inf+0j)]
    >>> frequency_response(L, [float("nan")])
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: omega [rad/s] must hold finite numbers; got nan at position 0
    """
    import control

    if not isinstance(sys, control.StateSpace) or sys.ninputs != 1 or sys.noutputs != 1:
        sys = as_siso_ss(sys, "sys")  # a transfer function, or the error naming what it is
    omega = check_real_array("omega", omega, unit="rad/s", nonempty=False)
    if not (np.all(np.isfinite(omega)) and np.all(omega >= 0)):
        check_real_array("omega", omega, unit="rad/s", nonempty=False)
        raise UserInputError("omega [rad/s] must hold numbers >= 0")
    if sys.nstates == 0:
        return np.full(omega.shape, complex(sys.D[0, 0]))
    n = sys.nstates
    M = 1j * omega.reshape(-1, 1, 1) * np.eye(n) - sys.A
    rhs = np.broadcast_to(sys.B[:, :1].astype(complex), (omega.size, n, 1))
    try:
        x = np.linalg.solve(M, rhs)[..., 0]
    except np.linalg.LinAlgError:  # a pole on the imaginary axis at one of the frequencies
        return np.array([complex(frequency_response(sys, np.array([w]))[0])
                         if np.linalg.cond(Mk) < 1e15 else complex(np.inf, 0.0)
                         for w, Mk in zip(omega.ravel(), M, strict=True)]).reshape(omega.shape)
    # C x for every ω: einsum, not ``x @ C`` (a complex matrix-vector product that OpenBLAS
    # would hand to a worker thread above a few hundred rows; einsum does not call BLAS).
    return (np.einsum("ij,j->i", x, sys.C[0].astype(complex)) + sys.D[0, 0]).reshape(
        omega.shape)


def _log_grid(poles: np.ndarray) -> np.ndarray:
    """``log ω`` of the crossing search's grid: 1e-4 times the smallest non-zero pole
    magnitude to 1e3 times the largest [rad/s], 200 points a decade."""
    mag = np.abs(poles) if poles.size else np.array([1.0])
    top = float(mag.max())
    nz = mag[mag > 1e-9 * max(1.0, top)]
    lo = 1e-4 * (float(nz.min()) if nz.size else 1.0)
    hi = 1e3 * max(1.0, top)
    return np.linspace(math.log(lo), math.log(hi), int(200 * math.log10(hi / lo)) + 1)


def _log_grid_bounds(poles: np.ndarray) -> tuple[list[float], list[float], list[int]]:
    """The ends in ``log ω`` and the sizes of :func:`_log_grid` of each row of ``poles``
    ``(K, n)``: its ``numpy.linspace(start, stop, size)``."""
    if not poles.shape[1]:
        grids = [_log_grid(p) for p in poles]
        return [g[0] for g in grids], [g[-1] for g in grids], [g.size for g in grids]
    mag = np.abs(poles)
    top = mag.max(1)
    nz = np.where(mag > 1e-9 * np.maximum(1.0, top)[:, None], mag, np.inf).min(1)
    starts, stops, sizes = [], [], []
    for t, z in zip(top.tolist(), nz.tolist(), strict=True):
        lo = 1e-4 * (z if z < math.inf else 1.0)
        hi = 1e3 * max(1.0, t)
        starts.append(math.log(lo))
        stops.append(math.log(hi))
        sizes.append(int(200 * math.log10(hi / lo)) + 1)
    return starts, stops, sizes


def _grid(poles: np.ndarray) -> np.ndarray:
    """The crossing search's grid [rad/s] (:func:`_log_grid`)."""
    return np.exp(_log_grid(poles))


_NEWTON_ITERATIONS = 60  # at most, per root (:func:`_newton`)


def _newton(fun: Any, lo: np.ndarray, hi: np.ndarray, x: np.ndarray, f_lo: np.ndarray,
            tol: np.ndarray, flat: np.ndarray, max_iter: int = _NEWTON_ITERATIONS
            ) -> np.ndarray:
    """Roots of ``fun`` in the brackets ``[lo, hi]`` (``f_lo``: the sign of ``f`` at
    ``lo``, the opposite one at ``hi``), all at once: Halley's step where ``f''`` is given,
    else Newton's, from ``x``, bisection where a step would leave the bracket.

    Until a step or the bracket is below ``tol`` (or ``f = 0``), or a step is below
    ``1e-10``, or below ``min(√tol, 1e-7)`` when it is Halley's (cubic convergence: the
    error after it is of the order of its cube), when a thousandth of the step before it
    (quadratic convergence: of the order of its square times ``f''/(2f')``), or for the
    roots ``flat`` (the extremum of a function whose value is what is sought: its error
    is of the order of the square of that).  All relative to ``max(1, |x|)``.
    ``fun(x, idx) -> (f, df/dx, d²f/dx²)`` at the points ``x`` of the roots ``idx`` still
    sought (``d²f/dx²`` NaN where Newton's step is taken)."""
    lo, hi, x = lo.copy(), hi.copy(), x.copy()
    quad = np.minimum(np.sqrt(tol), 1e-7)
    first = np.minimum(tol, 1e-10)
    prev = np.full(x.size, np.inf)  # the last step of each root (inf: none yet)
    live = np.arange(x.size)
    for _ in range(max_iter):
        xl = x[live]
        f, fp, fpp = fun(xl, live)
        same = np.sign(f) == f_lo[live]
        lo_l = lo[live] = np.where(same, xl, lo[live])
        hi_l = hi[live] = np.where(same, hi[live], xl)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            newton = f / fp
            halley = newton / (1.0 - 0.5 * newton * fpp / fp)
            cubic = np.isfinite(halley)
            step = np.where(f == 0, 0.0, np.where(cubic, halley, newton))
        size = np.maximum(1.0, np.abs(xl))
        a_step = np.abs(step)
        done = (a_step <= first[live] * size) | (hi_l - lo_l <= tol[live] * size) | (
            (a_step <= quad[live] * size) & (cubic | flat[live] | (a_step <= 1e-3 * prev[live])))
        xn = np.clip(xl - step, lo_l, hi_l)
        bad = ~done & (~np.isfinite(xn) | (xn == lo_l) | (xn == hi_l))
        x[live] = np.where(bad, 0.5 * (lo_l + hi_l), xn)
        prev[live] = np.where(bad, np.inf, a_step)
        live = live[~done]
        if not live.size:
            break
    return x


_GAIN, _PHASE, _SM = 0, 1, 2  # the kinds of root (_modal_kernel.crossing_roots's)
_SM_SAMPLES = 65  # the stability margin's dense sample between the grid's neighbours
_SM_STEPS = np.linspace(0.0, 1.0, _SM_SAMPLES)  # its positions between them
_SM_STEPS.setflags(write=False)


def _crossings_of(loops: ModalLoops) -> list[dict[str, Any]]:
    """Every gain and phase crossing of each ``L_k(jω)`` and its stability margin, refined.

    Each loop's grid spans 1e-4 times its smallest non-zero pole magnitude to 1e3 times the
    largest, 200 points a decade; sign changes of ``log|L|`` (gain crossings) and of
    ``Im L`` with ``Re L < 0`` (phase crossings at -180°) are refined by Halley's method in
    ``log ω`` from the interpolated grid crossing, with bisection where a step would leave
    the grid interval (:func:`_newton`: to ``1e-14`` in ``log ω``, or a converged step
    below ``1e-7``).  A phase crossing at ω = 0 is reported when ``L(0)`` is finite, real
    and negative.  The stability margin, the smallest ``|1 + L|``, is searched between the
    grid minimum's neighbours on a dense sample (a lightly damped resonance can leave a dip
    narrower than the grid) and refined from its best point by Newton's method on
    ``d|1 + L|²/d log ω = 0`` (from the parabola through the three best samples, to
    ``1e-10`` in ``log ω`` or a step below ``1e-7``; the sample's value where that is not
    smaller).  All the loops at once: one evaluation of every ``L_k`` and its derivatives
    per iteration (mostly two); ``L`` at the roots from the last evaluation's Taylor
    polynomial.
    """
    K = loops.K
    starts, stops, sizes = _log_grid_bounds(loops.poles)
    lw, h = loops.log_segments(starts, stops, sizes, rtol=GRID_RTOL)
    start = np.cumsum([0, *sizes])
    which = np.repeat(np.arange(K), sizes)
    re, im = h.real, h.imag
    mag2 = re * re + im * im  # |L|²: only its side of 1 is read on the grid
    pair = which[:-1] == which[1:]
    above, below = mag2 > 1.0, mag2 < 1.0
    i_gc = np.flatnonzero(pair & ((above[:-1] & below[1:]) | (below[:-1] & above[1:])))
    up, down, left = im > 0, im < 0, re < 0
    i_pc = np.flatnonzero(pair & ((up[:-1] & down[1:]) | (down[:-1] & up[1:]))
                          & left[:-1] & left[1:])
    # the stability margin: each grid's minimum, its neighbours sampled densely
    dist2 = (1.0 + re) ** 2 + im * im  # |1 + L|²
    k_min = np.array([start[k] + int(np.argmin(dist2[start[k]:start[k + 1]]))
                      for k in range(K)])
    ka = np.maximum(k_min - 1, start[:-1])
    kb = np.minimum(k_min + 1, start[1:] - 1)
    fine = lw[ka][:, None] + _SM_STEPS * (lw[kb] - lw[ka])[:, None]  # (K, samples)
    fine_h = loops.response(np.exp(fine.ravel()), np.repeat(np.arange(K), _SM_SAMPLES))
    fine_d2 = (np.abs(1 + fine_h) ** 2).reshape(K, _SM_SAMPLES)
    j = np.argmin(fine_d2, axis=1)
    rows = np.arange(K)
    ja, jb = np.maximum(j - 1, 0), np.minimum(j + 1, _SM_SAMPLES - 1)
    den = fine_d2[rows, ja] - 2 * fine_d2[rows, j] + fine_d2[rows, jb]
    inner = (den > 0) & (j > 0) & (j < _SM_SAMPLES - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_sm = np.where(inner, fine[rows, j] - 0.25 * (fine[rows, jb] - fine[rows, ja])
                        * (fine_d2[rows, jb] - fine_d2[rows, ja]) / den, fine[rows, j])
        h_ends = np.concatenate([h[i_gc], h[i_gc + 1], h[i_pc], h[i_pc + 1]])
        mag = np.log(np.abs(h_ends))
        sin_phase = h_ends.imag / np.abs(h_ends)
    # every root at once: gain crossings, phase crossings, the stability margins
    idx = np.concatenate([i_gc, i_pc]).astype(int)
    kind = np.concatenate([np.full(i_gc.size, _GAIN), np.full(i_pc.size, _PHASE),
                           np.full(K, _SM)])
    owner = np.concatenate([which[idx], rows])
    g, c = i_gc.size, i_pc.size
    f_grid = np.concatenate([mag[:g], sin_phase[2 * g:2 * g + c]])
    f_next = np.concatenate([mag[g:2 * g], sin_phase[2 * g + c:]])
    lo = np.concatenate([lw[idx], fine[rows, ja]])
    hi = np.concatenate([lw[idx + 1], fine[rows, jb]])
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = np.concatenate([lw[idx] + f_grid / (f_grid - f_next) * (lw[idx + 1] - lw[idx]),
                             np.clip(x_sm, lo[idx.size:], hi[idx.size:])])
    f_lo = np.concatenate([np.sign(f_grid), np.full(K, -1.0)])
    tol = np.where(kind == _SM, 1e-10, 1e-14)

    # L and its first two derivatives in log ω where each root was last evaluated
    last = np.full((4, kind.size), np.nan, complex)  # x, L, dL/dx, d²L/dx²

    def fun(x: np.ndarray, live: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kd = kind[live]
        om = np.exp(x)
        L, dL, d2L = loops.derivatives(om, owner[live])
        Lx = om * dL  # dL/d log ω
        u = Lx / L  # d log L / d log ω
        absL = np.abs(L)
        z = 1 + L
        Lxx = Lx + om * om * d2L
        last[:, live] = x, L, Lx, Lxx
        g1 = 2 * (z.conjugate() * Lx).real  # d|1 + L|²/d log ω
        g1 = np.where(np.abs(g1) <= 1e-14 * (z.real ** 2 + z.imag ** 2), 0.0, g1)  # flat
        du = Lxx / L - u * u  # d²log L/d(log ω)²
        sin, cos = L.imag / absL, L.real / absL
        gain = kd == _GAIN
        f = np.where(gain, np.log(absL), np.where(kd == _PHASE, sin, g1))
        fp = np.where(gain, u.real, np.where(
            kd == _PHASE, cos * u.imag, 2 * (np.abs(Lx) ** 2 + (z.conjugate() * Lxx).real)))
        fpp = np.where(gain, du.real, np.where(  # d² log|L|, d² sin(∠L); none for the margin
            kd == _PHASE, cos * du.imag - sin * u.imag * u.imag, np.nan))
        return f, fp, fpp

    if loops.compiled:  # the same steps, root by root, by the compiled kernel
        from ._modal_kernel import crossing_roots

        roots_of: Any = crossing_roots  # a numba dispatcher
        *modal, minus_A, b_lu, c_lu = loops.compiled_arrays()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            x_roots = roots_of(kind, owner, lo, hi, x0, f_lo, tol, kind == _SM, *modal,
                               MODAL_RTOL, minus_A, b_lu, c_lu, _NEWTON_ITERATIONS, last)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            x_roots = _newton(fun, lo, hi, x0, f_lo, tol, kind == _SM)
    roots = np.exp(x_roots)
    # L at the roots: Taylor's from the last evaluation where the last step was below 1e-6
    # (the remainder ~|d³L/dx³| step³/6, below 1e-18), evaluated again elsewhere
    step = x_roots - last[0].real
    values = last[1] + step * (last[2] + 0.5 * step * last[3])
    again = np.flatnonzero(~(np.abs(step) <= 1e-6))
    if again.size:
        values[again] = loops.response(roots[again], owner[again])
    # each loop's gain and phase crossings are contiguous (its grid's share of the grids)
    cut = np.arange(K + 1)
    b_gc, b_pc = np.searchsorted(which[i_gc], cut), g + np.searchsorted(which[i_pc], cut)
    pm_all = (np.degrees(np.angle(values[:g])) + 180.0 + 180.0) % 360.0 - 180.0
    out = []
    grid_min, fine_min = dist2[k_min].tolist(), fine_d2[rows, j].tolist()
    for k in range(K):
        gc, pc = roots[b_gc[k]:b_gc[k + 1]], roots[b_pc[k]:b_pc[k + 1]]
        h_pc = values[b_pc[k]:b_pc[k + 1]]
        i_sm = idx.size + k
        refined = abs(1 + complex(values[i_sm]))
        sample = math.sqrt(min(grid_min[k], fine_min[k]))
        w_sample = float(np.exp(lw[k_min[k]])) if grid_min[k] <= fine_min[k] \
            else float(math.exp(fine[k, j[k]]))
        w_sm, sm = (float(roots[i_sm]), refined) if refined < sample else (w_sample, sample)
        # A finite, real, negative L(0): the phase sits at -180° at DC.
        dc, dc_next = h[start[k]], h[min(start[k] + 200, start[k + 1] - 1)]
        dc_pc = bool(dc.real < 0 and abs(dc.imag) < 1e-6 * abs(dc)
                     and abs(dc_next - dc) < 1e-3 * abs(dc))
        if dc_pc:
            wpc, lpc = np.concatenate([[0.0], pc]), np.abs(np.concatenate([[dc], h_pc]))
        else:
            wpc, lpc = pc, np.abs(h_pc)
        with np.errstate(divide="ignore"):  # |L| = 0 at a crossing: any gain keeps it
            gm = 1.0 / lpc if lpc.size else lpc
        out.append({"omega_pc": wpc, "gm": gm, "omega_gc": gc,
                    "pm_deg": pm_all[b_gc[k]:b_gc[k + 1]], "sm": float(sm), "omega_sm": w_sm})
    return out


def _margins_from(systems: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
                  verdicts: list[ClosedLoopVerdict], config: str, cuts: list[str],
                  Gb: float, compiled: bool = False) -> list[Margins]:
    """The :class:`Margins` of the loops ``systems`` (SISO ``(A, B, C, D)``), evaluated
    together where they share their order (``compiled``: :class:`ModalLoops`'s)."""
    out: list[Margins | None] = [None] * len(systems)
    by_order: dict[int, list[int]] = {}
    for i, sys in enumerate(systems):
        by_order.setdefault(sys[0].shape[0], []).append(i)
    for members in by_order.values():
        loops = ModalLoops([systems[i] for i in members], compiled)
        loops.remember()  # a study point's limit-cycle search reuses its backlash cut's
        for k, (i, c) in enumerate(zip(members, _crossings_of(loops), strict=True)):
            out[i] = _margins_record(c, loops.poles[k], verdicts[i], config, cuts[i], Gb)
    return [m for m in out if m is not None]


def _margins_record(c: dict[str, Any], ol_poles: np.ndarray, v: ClosedLoopVerdict,
                    config: str, cut: str, Gb: float) -> Margins:
    gm_all, wpc_all, pm_all, wgc_all = (tuple(c[k].tolist()) for k in
                                        ("gm", "omega_pc", "pm_deg", "omega_gc"))
    if gm_all:  # the crossing nearest 1 in dB (the first of equals, as numpy's argmin)
        i = min(range(len(gm_all)), key=lambda i: abs(math.log(gm_all[i]))
                if gm_all[i] > 0 else math.inf)
        gm, omega_pc = gm_all[i], wpc_all[i]
    else:
        gm, omega_pc = math.inf, math.nan
    if pm_all:
        j = min(range(len(pm_all)), key=lambda j: abs(pm_all[j]))
        pm, omega_gc = pm_all[j], wgc_all[j]
    else:
        pm, omega_gc = math.inf, math.nan
    gm_db = 20 * math.log10(gm) if gm > 0 else -math.inf
    tol = 1e-9 * max(1.0, float(np.abs(ol_poles).max())) if ol_poles.size else 0.0
    return Margins(
        config=config, cut=cut, Gb=Gb, gm=gm, gm_db=gm_db, omega_pc=omega_pc, pm_deg=pm,
        omega_gc=omega_gc, sm=c["sm"], omega_sm=c["omega_sm"],
        crossings=Crossings(gm=gm_all, omega_pc=wpc_all, pm_deg=pm_all, omega_gc=wgc_all),
        verdict=v.verdict, max_real_pole=v.max_real_pole,
        open_loop_unstable_poles=int(np.count_nonzero(ol_poles.real > tol)),
    )


def closed_loop_eigenvalues(L: Any, gain: complex = 1.0) -> np.ndarray:
    """Roots of ``1 + gain·L(s) = 0``: the eigenvalues of ``A - B·gain·C/(1 + gain·D)`` [1/s].

    ``gain`` may be complex (a describing-function value).

    Examples
    --------
    >>> import control
    >>> import numpy as np
    >>> from eha_lti.stability import closed_loop_eigenvalues
    >>> roots = closed_loop_eigenvalues(control.tf([2.0], [1.0, 3.0]))  # s + 3 + 2 = 0
    >>> roots.round(12).tolist()
    [(-5+0j)]
    """
    Lss = as_siso_ss(L)
    g = complex(gain)
    d = complex(Lss.D[0, 0])
    if Lss.nstates == 0:
        return np.array([], complex)
    return np.linalg.eigvals(Lss.A - g * (Lss.B @ Lss.C) / (1 + g * d))


def loop_margins(L: Any) -> Margins:
    """Stability margins of any SISO loop ``L`` closing as ``1 + L = 0``.

    The verdict comes from the roots of ``1 + L(s) = 0`` (:func:`closed_loop_eigenvalues`).

    Examples
    --------
    ``L = 4/(s(s+1)(s+2))``: the phase crosses -180° at ``ω = √2`` rad/s, where
    ``|L| = 4/6``, so the gain margin is 1.5:

    >>> import control
    >>> from eha_lti.stability import loop_margins
    >>> m = loop_margins(control.tf([4.0], [1.0, 3.0, 2.0, 0.0]))
    >>> round(m.gm, 9), round(m.omega_pc ** 2, 9), m.verdict
    (1.5, 2.0, 'stable')
    """
    Lss = as_siso_ss(L)
    return _margins_from([(Lss.A, Lss.B, Lss.C, Lss.D)], [verdict(closed_loop_eigenvalues(Lss))],
                         "", [""], 1.0)[0]


def margins(params: EHAParameters, config: str = "mil", cut: str = "backlash",
            Gb: float = 1.0) -> Margins:
    """Stability margins at a loop cut of the actuator and the closed-loop verdict.

    ``L`` is :func:`eha_lti.loops.open_loop`; the verdict comes from the poles of the whole
    closed loop (:func:`eha_lti.loops.closed_loop_poles`).  For ``cut="backlash"`` the
    backlash gain ``Gb`` multiplies ``L`` (so the margins are those of ``Gb·L``, and ``gm``
    is the factor by which ``Gb`` may grow).

    ``Gb`` must be at least :data:`MIN_MARGIN_GB`: ``Gb = 0`` is the gap (the motor turns
    freely, decoupled from the pump), where the loops through the backlash are identically
    zero and have no margins; below ``1e-3`` they are indistinguishable from zero near
    ``ω = 0`` in floating point (the MIL position loop shows spurious crossings at
    ``3e-4`` rad/s from ``Gb = 1e-6`` on).  The closed loop with ``Gb = 0`` is a
    legitimate model: :func:`eha_lti.loops.closed_loop` and
    :func:`~eha_lti.loops.closed_loop_poles` accept it.

    Examples
    --------
    >>> from eha_lti import EHAParameters, margins
    >>> m = margins(EHAParameters(), "conventional", "position")
    >>> m.verdict, round(m.gm, 2), round(m.omega_pc, 1)
    ('stable', 4.06, 197.9)
    >>> margins(EHAParameters(), "conventional", "position", Gb=0.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: backlash gain Gb must be >= 0.001 for margins; got 0.0 (Gb = 0 ...
    """
    check_cut(config, cut)
    return cut_margins(params, config, (cut,), Gb)[0]


def cut_margins(params: EHAParameters, config: str = "mil", cuts: Any = None,
                Gb: float = 1.0, compiled: bool = False) -> tuple[Margins, ...]:
    """:func:`margins` of several loop cuts of ``config`` at once (default: those of the
    linear analysis, :func:`eha_lti.configs.cuts_for`), in the order given.

    The same numbers as :func:`margins` cut by cut: the loops are evaluated together (one
    modal reduction each, every frequency grid and every Newton iteration for all of them in
    one pass), which is what a parameter study's point and ``eha-lti margins`` need.
    ``compiled`` evaluates the modal sums, the LU solves where they fail and the crossings'
    Newton iterations by numba kernels (:mod:`eha_lti._modal_kernel`): a study's route,
    where a point costs milliseconds.  numba is loaded on the first call (0.65-0.92 s from its
    cache; a fresh install compiles the kernels once, 15.6-21.0 s on the project's 2-core
    machine).  The margins agree with the numpy route's to the rounding of the sums: within
    1e-11 on the Table's loops and their variants, within 1e-8 on random, partly
    ill-conditioned ones, where ``L`` itself is no more accurate (``tests/test_modal.py``;
    6.7e-9 the worst on every cut of the three configurations at 250 random sets).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.stability import cut_margins, margins
    >>> table = cut_margins(EHAParameters(), "mil")
    >>> [m.cut for m in table]
    ['speed', 'position', 'backlash', 'inner']
    >>> table[2] == margins(EHAParameters(), "mil", "backlash")
    True
    """
    chosen = cuts_for(config) if cuts is None else (cuts,) if isinstance(cuts, str) \
        else tuple(cuts)
    for cut in chosen:
        check_cut(config, cut)
    Gb = check_backlash_gain(Gb)
    if Gb < MIN_MARGIN_GB:
        raise UserInputError(
            f"backlash gain Gb must be >= {MIN_MARGIN_GB:g} for margins; got {Gb!r} (Gb = 0 "
            "is the gap: the motor turns freely and the loops through the backlash are zero, "
            "without margins; closed_loop_poles takes any Gb >= 0)")
    v = verdict(closed_loop_poles(params, config, Gb))
    systems = cut_matrices(params, config, chosen, Gb, with_gain=True)
    return tuple(_margins_from(systems, [v] * len(chosen), config, list(chosen), Gb,
                               compiled))
