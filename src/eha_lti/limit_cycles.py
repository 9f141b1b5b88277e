"""Amplitude-dependent loops and limit cycles: ``1 + N(A)·L(jω) = 0`` for any SISO loop.

The general functions take any SISO python-control LTI loop ``L`` (closing as
``1 + N·L = 0``) and any describing function ``N(A)`` (a vectorised callable, or an object
with a ``describing_function`` method such as the classes of :mod:`eha_lti.describing`).
The actuator's functions (:func:`limit_cycles`, :func:`backlash_sweep`) call them with the
``backlash`` cut of :func:`eha_lti.loops.open_loop` (``L = -θm/θp``) and the backlash
describing function of half-width ``b`` (total free play ``2b``).

Solving: the Nyquist curve ``L(jω)`` and the locus ``-1/N(A)`` are intersected as polylines
(every segment pair at once, in numpy), each intersection is refined by Newton's method on
``g(log A, log ω) = 1 + N(A)·L(jω)`` to ``|g| < 1e-10``, and duplicates are merged.  Inside
the backlash dead zone (``A ≤ b``, ``N = 0``) the locus is at infinity: those amplitudes are
dropped before ``-1/N`` is formed, so no division by zero occurs (python-control's
``describing_function_response`` returns NaN intersections there).

Stability (stated criterion): a limit cycle is *stable* when a small growth of the
amplitude damps the oscillation and a small shrink makes it grow, read from the closed-loop
root nearest ``jω`` with ``N`` frozen at ``N(A(1 ± ε))``, ``ε = 1e-4``: its real part is
``< 0`` at ``A(1+ε)`` and ``> 0`` at ``A(1-ε)``.  The other roots are reported separately
(``other_roots_max_real``).  The tests hold the criterion against Loeb's,
``∂U/∂A·∂V/∂ω - ∂U/∂ω·∂V/∂A > 0`` for ``g = 1 + N(A)·L(jω) = U + jV``
(:func:`loeb_stable`).

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
.. [2] J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991, §5.4.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from . import describing
from .loops import frequency_response, open_loop
from .parameters import EHAParameters

__all__ = [
    "LimitCycle",
    "AmplitudeMargins",
    "as_df",
    "as_siso_ss",
    "cut_loop",
    "sweep_response",
    "find_limit_cycles",
    "limit_cycle_stable",
    "critical_root_real_parts",
    "loeb_stable",
    "margins_vs_amplitude",
    "limit_cycles",
    "backlash_df_callable",
    "backlash_sweep",
    "smallest_gain_with_limit_cycle",
]

DFCallable = Callable[[np.ndarray], np.ndarray]


def as_siso_ss(L: Any) -> control.StateSpace:
    """A SISO continuous-time state space from any python-control LTI loop.

    Raises
    ------
    TypeError
        ``L`` is not a python-control LTI system.
    ValueError
        ``L`` is MIMO, discrete-time, or improper.

    Examples
    --------
    >>> import control
    >>> from eha_lti.limit_cycles import as_siso_ss
    >>> sys = as_siso_ss(control.tf([1.0], [1.0, 1.0]))
    >>> type(sys).__name__, sys.nstates
    ('StateSpace', 1)
    >>> as_siso_ss(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    ValueError: the loop must be proper: ...
    """
    if not isinstance(L, control.LTI):
        raise TypeError(f"the loop must be a python-control LTI system; got {type(L).__name__}")
    if L.ninputs != 1 or L.noutputs != 1:
        raise ValueError(f"the loop must be SISO; got {L.noutputs} outputs x {L.ninputs} inputs")
    if L.isdtime(strict=True):
        raise ValueError("the loop must be continuous-time; got a discrete-time system")
    if isinstance(L, control.StateSpace):
        return L
    try:
        return control.ss(L)
    except ValueError as err:
        raise ValueError(f"the loop must be proper: {err}") from err


def cut_loop(system: Any, input: str = "omega_p", output: str = "omega_m"
             ) -> control.StateSpace:
    """``L = -output/input`` of a user's interconnected system, by signal name.

    For a loop closed around :func:`eha_lti.plant.eha_plant` with ``backlash_cut=True`` the
    defaults give the backlash cut ``L = -ωm/ωp`` that closes as ``1 + N·L = 0``.

    Raises
    ------
    TypeError
        ``system`` is not a python-control LTI system.
    ValueError
        ``system`` has no input ``input`` or no output ``output`` (the message lists the
        signals it has).

    Examples
    --------
    >>> import control
    >>> from eha_lti.limit_cycles import cut_loop
    >>> sys = control.tf([2.0], [1.0, 1.0], inputs="omega_p", outputs="omega_m")
    >>> float(cut_loop(sys)(0).real)
    -2.0
    """
    if not isinstance(system, control.LTI):
        raise TypeError(f"the loop must be a python-control LTI system; got "
                        f"{type(system).__name__}")
    if input not in system.input_labels:
        raise ValueError(f"the system has no input named {input!r}; its inputs are "
                         f"{', '.join(system.input_labels)}")
    if output not in system.output_labels:
        raise ValueError(f"the system has no output named {output!r}; its outputs are "
                         f"{', '.join(system.output_labels)}")
    return as_siso_ss(-system[output, input])


def as_df(nonlinearity: Any) -> DFCallable:
    """A vectorised ``A -> N(A)`` from a callable or a describing-function object.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti.describing import BacklashNonlinearity, backlash_df
    >>> from eha_lti.limit_cycles import as_df
    >>> df = as_df(BacklashNonlinearity(0.01))
    >>> N = df(np.array([0.005, 0.05]))
    >>> N.dtype, bool(np.allclose(N, backlash_df([0.005, 0.05], 0.01)))
    (dtype('complex128'), True)
    >>> as_df(lambda A: 2.0 / A)(np.array([1.0, 4.0])).tolist()
    [(2+0j), (0.5+0j)]
    """
    if hasattr(nonlinearity, "describing_function"):
        f = nonlinearity.describing_function

        def df(A: np.ndarray) -> np.ndarray:
            A = np.asarray(A, float)
            try:
                return np.asarray(f(A), complex).reshape(A.shape)
            except (TypeError, ValueError):  # scalar-only implementations
                return np.array([complex(f(float(a))) for a in A.ravel()]).reshape(A.shape)

        return df
    if callable(nonlinearity):
        return lambda A: np.asarray(nonlinearity(np.asarray(A, float)), complex)
    raise TypeError("the nonlinearity must be callable N(A) or have describing_function(A)")


@dataclass(frozen=True)
class LimitCycle:
    """A predicted limit cycle: a solution of ``1 + N(A)·L(jω) = 0``.

    Attributes
    ----------
    amplitude : float
        Amplitude A of the nonlinearity's input (θm [rad] for the backlash).
    omega : float
        Frequency [rad/s].
    frequency_hz : float
        Frequency [Hz].
    N : complex
        Describing function at the amplitude.
    residual : float
        ``|1 + N(A)·L(jω)|`` after refinement.
    stable : bool
        Stability by the frozen-N root criterion (module docstring).
    loeb_stable : bool
        Stability by Loeb's criterion (should agree).
    other_roots_max_real : float
        Largest real part of the other closed-loop roots with N frozen at N(A) [1/s]: when
        > 0 the loop diverges elsewhere and the limit cycle is not observable; when ≈ 0 (a
        structural pole at the origin, as in the MIL loop) the oscillation may drift.
    amplitude_over_b : float
        ``A/b`` (``nan`` outside the backlash analysis).
    piston_amplitude : float
        Equivalent piston amplitude ``(Dp/A)·θm`` [m] (``nan`` outside the actuator).
    config : str
        Configuration name, or ``""``.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import LimitCycle, limit_cycles
    >>> [cycle] = limit_cycles(EHAParameters(), "mil")
    >>> isinstance(cycle, LimitCycle), cycle.stable, cycle.loeb_stable
    (True, True, True)
    >>> round(cycle.amplitude_over_b, 3), round(cycle.frequency_hz, 3)
    (2.317, 5.632)
    """

    amplitude: float
    omega: float
    frequency_hz: float
    N: complex
    residual: float
    stable: bool
    loeb_stable: bool
    other_roots_max_real: float = -math.inf
    amplitude_over_b: float = math.nan
    piston_amplitude: float = math.nan
    config: str = ""

    def as_record(self) -> dict[str, Any]:
        """JSON record with the CLI's keys.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import limit_cycles
        >>> record = limit_cycles(EHAParameters(), "mil")[0].as_record()
        >>> sorted(record)  # doctest: +NORMALIZE_WHITESPACE
        ['N_imag', 'N_real', 'amplitude', 'amplitude_over_b', 'config', 'frequency_hz',
         'omega', 'piston_amplitude', 'residual', 'stable']
        >>> record["config"], round(record["N_real"], 4), round(record["N_imag"], 4)
        ('mil', 0.5868, -0.3124)
        """
        return {"config": self.config, "amplitude": self.amplitude,
                "amplitude_over_b": self.amplitude_over_b, "omega": self.omega,
                "frequency_hz": self.frequency_hz, "N_real": self.N.real,
                "N_imag": self.N.imag, "stable": self.stable,
                "piston_amplitude": self.piston_amplitude, "residual": self.residual}


def _check_grid(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values, float).ravel()
    if arr.size < 2:
        raise ValueError(f"{name} must hold at least 2 values; got {arr.size}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and > 0")
    if np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    return arr


def sweep_response(L: Any, nonlinearity: Any, amplitudes: Any, omega: Any) -> np.ndarray:
    """``N(A)·L(jω)`` on the grid amplitudes × omega, one vectorised product.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(len(amplitudes), len(omega))``.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.describing import BacklashNonlinearity
    >>> from eha_lti.limit_cycles import sweep_response
    >>> L = open_loop(EHAParameters(), "mil", "backlash")
    >>> H = sweep_response(L, BacklashNonlinearity(0.01), [0.015, 0.02, 0.05],
    ...                    np.logspace(0, 3, 50))
    >>> H.shape, H.dtype
    ((3, 50), dtype('complex128'))
    """
    A = _check_grid("amplitudes", amplitudes)
    w = _check_grid("omega", omega)
    return as_df(nonlinearity)(A)[:, None] * frequency_response(as_siso_ss(L), w)[None, :]


def _segment_intersections(P: np.ndarray, Q: np.ndarray, chunk: int = 256
                           ) -> list[tuple[int, int, float, float]]:
    """All crossings of polylines P (the -1/N locus) and Q (the Nyquist curve)."""
    p0, dp = P[:-1], np.diff(P)
    q0, dq = Q[:-1], np.diff(Q)
    out: list[tuple[int, int, float, float]] = []
    for start in range(0, q0.size, chunk):  # blocks bound the memory, numpy does the pairs
        qa, qd = q0[start:start + chunk][None, :], dq[start:start + chunk][None, :]
        pa, pd = p0[:, None], dp[:, None]
        r = qa - pa
        den = (pd.real * qd.imag - pd.imag * qd.real)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (r.real * qd.imag - r.imag * qd.real) / den
            u = (r.real * pd.imag - r.imag * pd.real) / den
        hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        for i, j in zip(*np.nonzero(hit), strict=True):
            out.append((int(i), int(j) + start, float(t[i, j]), float(u[i, j])))
    return out


def _closed_loop_eigs(L: control.StateSpace, N: complex) -> np.ndarray:
    """Roots of ``1 + N·L(s) = 0``: eigenvalues of ``A - B N C/(1 + N D)``."""
    d = complex(L.D[0, 0])
    return np.linalg.eigvals(L.A - N * (L.B @ L.C) / (1 + N * d))


def critical_root_real_parts(L: Any, nonlinearity: Any, amplitude: float, omega: float,
                             eps: float = 1e-4) -> tuple[float, float, float]:
    """Real parts of the closed-loop root nearest ``jω`` with ``N`` frozen at ``A(1 ± ε)``.

    Returns
    -------
    (re_up, re_down, others) : tuple of float
        Real part of the critical root at ``N(A(1+ε))`` and at ``N(A(1-ε))`` [1/s], and the
        largest real part of all the other roots at ``N(A)`` [1/s].

    Examples
    --------
    A relay of unit height around ``L = 1/(s(s+1)(s+2))``, whose limit cycle is at
    ``ω = √2`` rad/s and ``A = 4/(6π)``:

    >>> import math
    >>> import control
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import critical_root_real_parts
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    >>> up, down, others = critical_root_real_parts(L, CoulombNonlinearity(1.0),
    ...                                             2 / (3 * math.pi), math.sqrt(2))
    >>> up < 0 < down, round(others, 9)
    (True, -3.0)
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)

    def critical(a: float) -> tuple[float, np.ndarray]:
        eig = _closed_loop_eigs(Lss, complex(df(np.array([a]))[0]))
        k = int(np.argmin(np.abs(eig - 1j * omega)))
        return float(eig[k].real), np.delete(eig, k)

    re_up, _ = critical(amplitude * (1 + eps))
    re_down, _ = critical(amplitude * (1 - eps))
    _, rest = critical(amplitude)
    rest = rest[np.abs(rest + 1j * omega) > 1e-6 * max(omega, 1.0)]  # drop the conjugate
    return re_up, re_down, float(rest.real.max()) if rest.size else -math.inf


def limit_cycle_stable(L: Any, nonlinearity: Any, amplitude: float, omega: float,
                       eps: float = 1e-4) -> bool:
    """Frozen-N criterion: the oscillation is stable iff the closed-loop root nearest ``jω``
    moves into ``Re < 0`` when the amplitude grows to ``A(1+ε)`` and into ``Re > 0`` when it
    shrinks to ``A(1-ε)`` (a perturbed amplitude is pushed back from both sides).

    Examples
    --------
    >>> import math
    >>> import control
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import limit_cycle_stable
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])  # 1/(s(s+1)(s+2)) with a unit relay
    >>> limit_cycle_stable(L, CoulombNonlinearity(1.0), 2 / (3 * math.pi), math.sqrt(2))
    True
    """
    re_up, re_down, _ = critical_root_real_parts(L, nonlinearity, amplitude, omega, eps)
    return bool(re_up < 0 < re_down)


def loeb_stable(L: Any, nonlinearity: Any, amplitude: float, omega: float,
                h: float = 1e-6) -> bool:
    """Loeb's criterion for ``g = 1 + N(A)·L(jω) = U + jV``: stable iff
    ``∂U/∂A·∂V/∂ω - ∂U/∂ω·∂V/∂A > 0`` (central differences, relative step ``h``).

    Valid when all other closed-loop roots are in the left half-plane.

    Examples
    --------
    >>> import math
    >>> import control
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import loeb_stable
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])  # 1/(s(s+1)(s+2)) with a unit relay
    >>> loeb_stable(L, CoulombNonlinearity(1.0), 2 / (3 * math.pi), math.sqrt(2))
    True
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)

    def g(a: float, w: float) -> complex:
        return 1 + complex(df(np.array([a]))[0]) * complex(frequency_response(
            Lss, np.array([w]))[0])

    da, dw = h * amplitude, h * omega
    gA = (g(amplitude + da, omega) - g(amplitude - da, omega)) / (2 * da)
    gW = (g(amplitude, omega + dw) - g(amplitude, omega - dw)) / (2 * dw)
    return bool(gA.real * gW.imag - gW.real * gA.imag > 0)


def find_limit_cycles(L: Any, nonlinearity: Any, amplitudes: Any, omega: Any,
                      tol: float = 1e-10) -> list[LimitCycle]:
    """Every solution of ``1 + N(A)·L(jω) = 0`` within the grids, refined and classified.

    Parameters
    ----------
    L : control.LTI
        SISO continuous-time loop, closing as ``1 + N·L = 0``.
    nonlinearity : callable or DescribingFunctionNonlinearity
        ``N(A)``; amplitudes where ``N = 0`` (a dead zone) are left out.
    amplitudes, omega : array_like
        Increasing grids [amplitude units], [rad/s]; they set where to look, the refinement
        sets the accuracy.
    tol : float
        Required ``|1 + N·L|`` after refinement.

    Returns
    -------
    list of LimitCycle
        Sorted by amplitude; empty when there is none (an answer, not an error).

    Examples
    --------
    A relay ``T sign(u)`` around ``L = 1/(s(s+1)(s+2))``: ``L(j√2) = -1/6``, so the
    limit cycle is at ``ω = √2`` rad/s with ``4T/(πA) = 6``:

    >>> import math
    >>> import control
    >>> import numpy as np
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import find_limit_cycles
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    >>> [cycle] = find_limit_cycles(L, CoulombNonlinearity(1.0), np.geomspace(0.01, 10, 200),
    ...                             np.geomspace(0.1, 10, 400))
    >>> round(cycle.omega**2, 9), round(cycle.amplitude * 6 * math.pi / 4, 9), cycle.stable
    (2.0, 1.0, True)
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)
    A = _check_grid("amplitudes", amplitudes)
    w = _check_grid("omega", omega)
    N = df(A)
    alive = np.abs(N) > 0
    A, N = A[alive], N[alive]
    if A.size < 2:
        return []
    locus = -1.0 / N
    nyq = frequency_response(Lss, w)
    found: list[LimitCycle] = []
    for i, j, t, u in _segment_intersections(locus, nyq):
        la = math.log(A[i]) + t * math.log(A[i + 1] / A[i])
        lw = math.log(w[j]) + u * math.log(w[j + 1] / w[j])
        sol = _newton(Lss, df, la, lw, tol)
        if sol is None:
            continue
        a, om, n, res = sol
        if any(abs(a - c.amplitude) <= 1e-6 * a and abs(om - c.omega) <= 1e-6 * om
               for c in found):
            continue
        _, _, others = critical_root_real_parts(Lss, df, a, om)
        found.append(LimitCycle(amplitude=a, omega=om, frequency_hz=om / (2 * math.pi), N=n,
                                residual=res, stable=limit_cycle_stable(Lss, df, a, om),
                                loeb_stable=loeb_stable(Lss, df, a, om),
                                other_roots_max_real=others))
    return sorted(found, key=lambda c: c.amplitude)


def _newton(L: control.StateSpace, df: DFCallable, la: float, lw: float, tol: float
            ) -> tuple[float, float, complex, float] | None:
    """Newton on (log A, log ω) for g = 1 + N(A) L(jω), finite-difference Jacobian."""

    def g(x: np.ndarray) -> complex:
        return 1 + complex(df(np.array([math.exp(x[0])]))[0]) * complex(
            frequency_response(L, np.array([math.exp(x[1])]))[0])

    x = np.array([la, lw])
    for _ in range(60):
        gx = g(x)
        if abs(gx) < tol:
            break
        h = 1e-7
        ga = (g(x + [h, 0]) - g(x - [h, 0])) / (2 * h)
        gw = (g(x + [0, h]) - g(x - [0, h])) / (2 * h)
        J = np.array([[ga.real, gw.real], [ga.imag, gw.imag]])
        try:
            step = np.linalg.solve(J, [-gx.real, -gx.imag])
        except np.linalg.LinAlgError:
            return None
        step = np.clip(step, -0.5, 0.5)  # damped: never leave the neighbourhood in one step
        x = x + step
    a, om = math.exp(x[0]), math.exp(x[1])
    n = complex(df(np.array([a]))[0])
    res = abs(g(x))
    if res >= tol or n == 0:
        return None
    return a, om, n, res


# ------------------------------------------------------------------ margins vs amplitude
@dataclass(frozen=True)
class AmplitudeMargins:
    """Gain and phase margin of ``N(A)·L(jω)`` for each amplitude.

    Attributes
    ----------
    amplitudes : numpy.ndarray
        Amplitudes [amplitude units].
    gm : numpy.ndarray
        Gain margin [-] (phase crossing nearest |L| = 1 in dB); ``inf`` when none.
    omega_pc : numpy.ndarray
        Its frequency [rad/s] (``nan`` when none).
    pm_deg : numpy.ndarray
        Phase margin [deg] at the gain crossing of smallest |PM|; ``inf`` when none.
    omega_gc : numpy.ndarray
        Its frequency [rad/s].

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import AmplitudeMargins, backlash_sweep
    >>> m = backlash_sweep(EHAParameters(), "mil", amplitudes_over_b=[2.0, 10.0])[3]
    >>> isinstance(m, AmplitudeMargins), m.gm.shape, bool(np.all(m.amplitudes == [0.02, 0.1]))
    (True, (2,), True)
    """

    amplitudes: np.ndarray
    gm: np.ndarray
    omega_pc: np.ndarray
    pm_deg: np.ndarray
    omega_gc: np.ndarray


def margins_vs_amplitude(L: Any, nonlinearity: Any, amplitudes: Any, omega: Any
                         ) -> AmplitudeMargins:
    """Margins of ``N(A)·L`` for every amplitude at once, from the gridded response.

    Crossings are sign changes along ω of ``log|H|`` (gain) and of ``Im H`` with ``Re H < 0``
    (phase at -180°), located by linear interpolation in ``log ω``; the whole grid is
    processed as arrays (no loop over amplitudes).  Accuracy is that of the ω grid: use a
    dense one (the tests hold it against ``control.stability_margins`` on ``control.frd``).

    Examples
    --------
    A unit relay around ``L = 1/(s(s+1)(s+2))`` has ``N·L = (4/(πA))·L``, whose gain
    margin is ``6πA/4``:

    >>> import math
    >>> import control
    >>> import numpy as np
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import margins_vs_amplitude
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    >>> A = [2 / (3 * math.pi), 4 / (3 * math.pi)]
    >>> m = margins_vs_amplitude(L, CoulombNonlinearity(1.0), A, np.geomspace(0.1, 10, 2000))
    >>> np.round(m.gm, 4).tolist(), np.round(m.omega_pc, 4).tolist()
    ([1.0, 2.0], [1.4142, 1.4142])
    """
    H = sweep_response(L, nonlinearity, amplitudes, omega)
    A = np.asarray(amplitudes, float).ravel()
    lw = np.log(np.asarray(omega, float).ravel())
    with np.errstate(divide="ignore"):
        mag = np.log(np.abs(H))
    # gain crossings
    sg = (np.sign(mag[:, :-1]) * np.sign(mag[:, 1:]) < 0) & np.isfinite(mag[:, :-1]) \
        & np.isfinite(mag[:, 1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        f = mag[:, :-1] / (mag[:, :-1] - mag[:, 1:])
    f = np.where(sg, f, 0.0)
    lw_gc = lw[:-1] + f * np.diff(lw)
    with np.errstate(divide="ignore", invalid="ignore"):
        ph_gc = np.angle(H[:, :-1] * np.exp(1j * f * np.angle(H[:, 1:] / H[:, :-1])))
    pm = (np.degrees(ph_gc) + 360.0) % 360.0 - 180.0
    pm_masked = np.where(sg, np.abs(pm), np.inf)
    k = np.argmin(pm_masked, axis=1)
    rows = np.arange(H.shape[0])
    has_gc = np.isfinite(pm_masked[rows, k])
    pm_deg = np.where(has_gc, pm[rows, k], np.inf)
    omega_gc = np.where(has_gc, np.exp(lw_gc[rows, k]), np.nan)
    # phase crossings (Im H changes sign with Re H < 0 on both sides)
    im = H.imag
    sp_ = (np.sign(im[:, :-1]) * np.sign(im[:, 1:]) < 0) & (H.real[:, :-1] < 0) \
        & (H.real[:, 1:] < 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fp = im[:, :-1] / (im[:, :-1] - im[:, 1:])
        re_pc = H.real[:, :-1] + fp * (H.real[:, 1:] - H.real[:, :-1])
        gm_all = -1.0 / re_pc
        score = np.where(sp_, np.abs(np.log(np.abs(gm_all))), np.inf)
    kp = np.argmin(score, axis=1)
    has_pc = np.isfinite(score[rows, kp])
    gm = np.where(has_pc, gm_all[rows, kp], np.inf)
    lw_pc = np.where(sp_, lw[:-1] + fp * np.diff(lw), 0.0)  # fp is finite where sp_ holds
    omega_pc = np.where(has_pc, np.exp(lw_pc[rows, kp]), np.nan)
    return AmplitudeMargins(A, gm, omega_pc, pm_deg, omega_gc)


# ------------------------------------------------------------------ the actuator
def backlash_df_callable(b: float, complex_df: bool = True) -> DFCallable:
    """``N(θm)`` of the backlash of half-width ``b`` [rad] (total free play ``2b``).

    ``complex_df=True``: the full describing function with its phase lag
    (:func:`eha_lti.describing.backlash_df`); ``False``: the paper's real Eq. (4)
    (:func:`eha_lti.describing.Gb`).

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti.limit_cycles import backlash_df_callable
    >>> N = backlash_df_callable(0.01)(np.array([0.005, 0.05]))
    >>> complex(N[0]), round(float(N[1].imag), 4)  # dead zone, then the phase lag
    (0j, -0.2037)
    >>> N_real = backlash_df_callable(0.01, complex_df=False)(np.array([0.02]))
    >>> round(float(N_real[0].real), 12), float(N_real[0].imag)  # Eq. (4)
    (0.5, 0.0)
    """
    f = describing.backlash_df if complex_df else describing.Gb
    return lambda A: np.asarray(f(np.asarray(A, float), b), complex)


def _backlash_loop(params: EHAParameters, config: str) -> control.StateSpace:
    if config not in ("speed", "conventional", "mil"):
        raise ValueError(f"config must be one of speed, conventional, mil; got {config!r}")
    if params.b <= 0:
        raise ValueError("the backlash half-width b must be > 0 [rad] for a describing-function "
                         f"analysis (b = {params.b!r}: the configuration has no backlash)")
    return open_loop(params, config, "backlash")


def _default_grids(params: EHAParameters, L: control.StateSpace,
                   n_amplitudes: int, n_omega: int) -> tuple[np.ndarray, np.ndarray]:
    poles = np.abs(np.linalg.eigvals(L.A))
    hi = 1e2 * max(1.0, float(poles.max()))
    A = params.b * (1.0 + np.logspace(-8, 4, n_amplitudes))
    w = np.logspace(-2, math.log10(hi), n_omega)
    return A, w


def limit_cycles(params: EHAParameters, config: str = "conventional", complex_df: bool = True,
                 amplitudes: Any = None, omega: Any = None, n_amplitudes: int = 1000,
                 n_omega: int = 2000) -> list[LimitCycle]:
    """Limit cycles of the backlash loop of ``config``: ``1 + N(θm)·L(jω) = 0``.

    ``L = -θm/θp`` is the backlash cut (:func:`eha_lti.loops.open_loop`); ``N`` the backlash
    describing function of half-width ``params.b`` (assumed: not in the paper), complex
    (default) or the paper's real Eq. (4).  Default grids: ``θm/b - 1`` from 1e-8 to 1e4
    (log-spaced) and ω from 1e-2 to 100 times the largest pole of L.

    Returns
    -------
    list of LimitCycle
        With ``amplitude`` θm [rad], ``amplitude_over_b``, ``piston_amplitude``
        ``(Dp/A)·θm`` [m], ``omega`` [rad/s], ``frequency_hz``, ``N`` and ``stable``.

    Raises
    ------
    ValueError
        Unknown config, or ``b = 0`` (no backlash to analyse).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import limit_cycles
    >>> p = EHAParameters()
    >>> limit_cycles(p, "conventional")
    []
    >>> [cycle] = limit_cycles(p, "mil")
    >>> round(cycle.amplitude_over_b, 3), round(cycle.omega, 2), round(cycle.piston_amplitude, 9)
    (2.317, 35.39, 7.8e-06)
    >>> limit_cycles(p, "mil", complex_df=False)  # the paper's real Gb of Eq. (4): none
    []
    """
    L = _backlash_loop(params, config)
    A0, w0 = _default_grids(params, L, n_amplitudes, n_omega)
    A = A0 if amplitudes is None else amplitudes
    w = w0 if omega is None else omega
    cycles = find_limit_cycles(L, backlash_df_callable(params.b, complex_df), A, w)
    return [LimitCycle(**{**c.__dict__, "amplitude_over_b": c.amplitude / params.b,
                          "piston_amplitude": params.Dp / params.A * c.amplitude,
                          "config": config}) for c in cycles]


def backlash_sweep(params: EHAParameters, config: str = "conventional",
                   amplitudes_over_b: Any = None, omega: Any = None, complex_df: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, AmplitudeMargins]:
    """``N(θm)·L(jω)`` of the backlash loop on a grid, and the margins per amplitude.

    Returns
    -------
    amplitudes : numpy.ndarray
        θm [rad].
    omega : numpy.ndarray
        [rad/s].
    H : numpy.ndarray
        ``N(θm)·L(jω)``, shape ``(len(amplitudes), len(omega))``.
    margins : AmplitudeMargins

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import backlash_sweep
    >>> A, w, H, m = backlash_sweep(EHAParameters(), "mil")
    >>> A.shape, w.shape, H.shape, m.gm.shape
    ((40,), (4000,), (40, 4000), (40,))
    """
    L = _backlash_loop(params, config)
    r = np.geomspace(1.01, 100.0, 40) if amplitudes_over_b is None else np.asarray(
        amplitudes_over_b, float)
    if r.size == 0 or np.any(~np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("amplitudes_over_b must be a non-empty array of finite values > 0")
    A = params.b * r
    w = np.logspace(-1, 4, 4000) if omega is None else np.asarray(omega, float)
    df = backlash_df_callable(params.b, complex_df)
    return A, w, sweep_response(L, df, A, w), margins_vs_amplitude(L, df, A, w)


def smallest_gain_with_limit_cycle(params: EHAParameters, config: str = "conventional",
                                   complex_df: bool = True, factors: Any = None
                                   ) -> float | None:
    """Smallest multiple of the position gain at which the backlash loop has a limit cycle.

    Scans ``factors`` (default 0.1 ... 20, 60 log-spaced values) of ``KposConv``/``KposMIL``
    and refines the first factor with a limit cycle by bisection to 1e-4 relative.  Returns
    ``None`` when no factor in the range gives one.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import smallest_gain_with_limit_cycle
    >>> p = EHAParameters()
    >>> smallest_gain_with_limit_cycle(p, "conventional", factors=[2.0]) is None
    True
    >>> factor = smallest_gain_with_limit_cycle(p, "conventional", factors=[4.0, 4.05])
    >>> 4.01 < factor < 4.02
    True
    """
    import dataclasses

    field = "KposConv" if config == "conventional" else "KposMIL"
    base = getattr(params, field)
    fs = np.geomspace(0.1, 20.0, 60) if factors is None else np.asarray(factors, float)

    def has(f: float) -> bool:
        q = dataclasses.replace(params, **{field: base * f})
        return bool(limit_cycles(q, config, complex_df, n_amplitudes=300, n_omega=1500))

    flags = [has(float(f)) for f in fs]
    if not any(flags):
        return None
    k = flags.index(True)
    if k == 0:
        return float(fs[0])
    lo, hi = float(fs[k - 1]), float(fs[k])
    while hi / lo - 1 > 1e-4:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if has(mid) else (mid, hi)
    return hi
