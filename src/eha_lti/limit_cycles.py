"""Amplitude-dependent loops and limit cycles: ``1 + N(A)·L(jω) = 0`` for any SISO loop.

One concern, one module: the solutions of ``1 + N(A)·L(jω) = 0`` (their search, refinement,
stability label and validity check) and the actuator's amplitude-dependent sweeps and margins
built on the same evaluation, as python-control keeps its describing-function analysis in
one ``descfcn.py``.  Most of the length is the notes below and the documented fields of
the results.

The general functions take any SISO python-control LTI loop ``L`` (closing as
``1 + N·L = 0``) and any describing function ``N(A)`` (a vectorised callable, or an object
with a ``describing_function`` method such as the classes of :mod:`eha_lti.describing`).
The actuator's functions (:func:`limit_cycles`, :func:`backlash_sweep`) call them with the
``backlash`` cut of :func:`eha_lti.loops.open_loop` (``L = -θm/θp``) and the backlash
describing function of half-width ``b`` (total free play ``2b``).

Solving: for a describing function whose phase (or, when it is real, whose value) is
monotonic in the amplitude, as the backlash's is, the phase of ``-1/L(jω)`` fixes the only
amplitude that can answer at each frequency, and a cycle lies where the magnitudes cross
between two frequencies of the grid (linear in the grid sizes); for any other, the Nyquist
curve ``L(jω)`` and the locus ``-1/N(A)`` are intersected as polylines (every segment pair
at once, in numpy: quadratic).  Each start is refined on ``g(log A, log ω) = 1 +
N(A)·L(jω)`` to ``|g| < 1e-10`` by Newton's method (``dL/dω`` of the modal form, ``dN/dA``
by a central difference), or, where that does not settle within a factor ``e`` of the
start, by scipy's bounded ``least_squares`` (trust-region reflective), and duplicates are
merged; ``L(jω)`` comes from the loop's modal form (:mod:`eha_lti._modal`).  Inside
the backlash dead zone (``A ≤ b``, ``N = 0``) the locus is at infinity: those amplitudes are
dropped before ``-1/N`` is formed, so no division by zero occurs (python-control's
``describing_function_response`` returns NaN intersections there).

Stability (stated criterion): the amplitude criterion holds when a small growth of the
amplitude damps the oscillation and a small shrink makes it grow, read from the closed-loop
root nearest ``jω`` with ``N`` frozen at ``N(A(1 ± ε))``, ``ε = 1e-4``: its real part is
``< 0`` at ``A(1+ε)`` and ``> 0`` at ``A(1-ε)`` (:func:`limit_cycle_stable`).  The tests
hold it against Loeb's, ``∂U/∂A·∂V/∂ω - ∂U/∂ω·∂V/∂A > 0`` for ``g = 1 + N(A)·L(jω) = U +
jV`` (:func:`loeb_stable`).  Both assume that every other closed-loop root is in the open
left half-plane, so a cycle is labelled ``stable`` only when the criterion holds *and* they
are: a root in the right half-plane makes it ``unstable``, a root on the imaginary axis
(such as a structural root at ``s = 0``, present for every N) ``undetermined``.

Validity (:func:`df_validity`, attached to every cycle): the describing function assumes
that the loop filters the harmonics of the nonlinearity's output (the filter ratio
``max |L(jkω)|/|L(jω)|`` over odd ``k >= 3``), and it describes a cycle in contact with
the faces; with the backlash open (``N = 0``, the gap mode) the loop is ``L``'s own poles,
and an unstable one makes the motion across the gap a run-away, not a sinusoid.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
.. [2] J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991, §5.4.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np

from . import describing
from ._loopmatrices import open_loop_matrices
from ._modal import GRID_RTOL, ModalLoops
from ._validation import (
    UserInputError,
    check_bool,
    check_choice,
    check_grid,
    check_int,
    check_number,
    check_real_array,
    json_ready,
)
from .configs import CONFIGS, check_config, position_gain_field
from .loops import open_loop
from .parameters import EHAParameters, check_params
from .stability import as_siso_ss, closed_loop_eigenvalues, frequency_response

__all__ = [
    "DFValidity",
    "LimitCycle",
    "AmplitudeMargins",
    "BacklashSweep",
    "as_df",
    "cut_loop",
    "sweep_response",
    "find_limit_cycles",
    "limit_cycle_at",
    "limit_cycle_stable",
    "critical_root_real_parts",
    "loeb_stable",
    "df_validity",
    "margins_vs_amplitude",
    "limit_cycles",
    "CUT_SIGNALS",
    "cut_describing_function",
    "backlash_df_callable",
    "backlash_sweep",
    "smallest_gain_with_limit_cycle",
]

DFCallable = Callable[[np.ndarray], np.ndarray]


def cut_loop(system: Any, input: str = "omega_p", output: str = "omega_m"
             ) -> control.StateSpace:
    """``L = -output/input`` of a user's interconnected system, by signal name.

    For a loop closed around :func:`eha_lti.plant.eha_plant` with ``backlash_cut=True`` the
    defaults give the backlash cut ``L = -ωm/ωp`` that closes as ``1 + N·L = 0``.

    Raises
    ------
    TypeError
        ``system`` is not a python-control LTI system.
    UserInputError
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
        raise UserInputError(f"the system has no input named {input!r}; its inputs are "
                         f"{', '.join(system.input_labels)}")
    if output not in system.output_labels:
        raise UserInputError(f"the system has no output named {output!r}; its outputs are "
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
    >>> as_df(lambda A: np.full(A.shape, np.nan))(np.array([1.0]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: the nonlinearity's describing function must be finite; got (nan+0j) ...
    """
    if hasattr(nonlinearity, "describing_function"):
        f = nonlinearity.describing_function

        def raw(A: np.ndarray) -> np.ndarray:
            try:
                return np.asarray(f(A), complex).reshape(A.shape)
            except (TypeError, ValueError):  # scalar-only implementations
                return np.array([complex(f(float(a))) for a in A.ravel()]).reshape(A.shape)
    elif callable(nonlinearity):
        def raw(A: np.ndarray) -> np.ndarray:
            return np.asarray(nonlinearity(A), complex)
    else:
        raise TypeError("the nonlinearity must be callable N(A) or have describing_function(A)")

    def df(A: np.ndarray) -> np.ndarray:
        A = np.asarray(A, float)
        N = raw(A)
        bad = ~np.isfinite(N)
        if bad.any():  # NaN is no answer: not "no limit cycle" but a broken nonlinearity
            k = int(np.flatnonzero(bad.ravel())[0])
            raise UserInputError(f"the nonlinearity's describing function must be finite; got "
                                 f"{complex(N.ravel()[k])} at amplitude {float(A.ravel()[k]):g}")
        return N

    return df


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
        True only when the frozen-N root criterion holds (module docstring), Loeb's agrees,
        and every other closed-loop root is in the open left half-plane.
    loeb_stable : bool
        Loeb's criterion alone (valid when the other roots are in the open left half-plane).
    other_roots_max_real : float
        Largest real part of the other closed-loop roots with N frozen at N(A) [1/s]: when
        > 0 the loop diverges elsewhere and the limit cycle is not observable; when ≈ 0 (a
        structural pole at the origin, as in the MIL loop) the oscillation may drift.
    amplitude_over_b : float
        ``A/b`` (``nan`` outside the backlash analysis).
    piston_amplitude : float
        Equivalent piston amplitude [m]: ``(Dp/A)·θm`` at the backlash cut, the linear
        loop's ``|x/u|/|s/u|`` times the amplitude at the other cuts (``nan`` outside the
        actuator).
    config : str
        Configuration name, or ``""``.
    stability : str
        ``"stable"``, ``"unstable"`` or ``"undetermined: <why>"``, following the roots
        (module docstring).
    validity : DFValidity or None
        Whether the describing function applies (:func:`df_validity`).
    cut : str
        The actuator's cut (``"backlash"``, ``"friction"``, ``"coulomb"``), or ``""``.
    signal : str
        The signal whose amplitude ``amplitude`` is: ``theta_m`` [rad] at the backlash,
        ``xdot`` [m/s] at the load friction, ``omega_m`` [rad/s] at the Coulomb torque.
    theta_m_amplitude : float
        The equivalent motor-angle amplitude [rad] (the amplitude itself at the backlash).

    Examples
    --------
    The MIL cycle meets the amplitude criterion (and Loeb's), but the loop keeps a
    structural root at ``s = 0``, so its stability is not settled by them:

    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import LimitCycle, limit_cycles
    >>> [cycle] = limit_cycles(EHAParameters(), "mil")
    >>> isinstance(cycle, LimitCycle), cycle.stable, cycle.loeb_stable
    (True, False, True)
    >>> cycle.stability
    'undetermined: a neutral root at s = 0 (structural: a root for every N)'
    >>> round(cycle.amplitude_over_b, 3), round(cycle.frequency_hz, 3), cycle.validity.applies
    (2.317, 5.632, False)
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
    stability: str = ""
    validity: DFValidity | None = None
    cut: str = ""
    signal: str = ""
    theta_m_amplitude: float = math.nan

    def as_record(self) -> dict[str, Any]:
        """JSON record with the CLI's keys and the validity check.

        ``df_validity`` is the reasons joined by ``"; "`` (empty when the describing
        function applies); ``other_roots_max_real`` includes a structural root at 0.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import limit_cycles
        >>> record = limit_cycles(EHAParameters(), "mil")[0].as_record()
        >>> sorted(record)  # doctest: +NORMALIZE_WHITESPACE
        ['N_imag', 'N_real', 'amplitude', 'amplitude_over_b', 'config', 'cut', 'df_applies',
         'df_validity', 'filter_ratio', 'frequency_hz', 'gap_mode_max_real', 'omega',
         'other_roots_max_real', 'piston_amplitude', 'residual', 'signal', 'stability',
         'stable', 'stuck_fraction', 'theta_m_amplitude', 'x_amplitude']
        >>> record["config"], round(record["N_real"], 4), round(record["N_imag"], 4)
        ('mil', 0.5868, -0.3124)
        >>> record["df_applies"], round(record["gap_mode_max_real"], 2)
        (False, 52.22)
        """
        v = self.validity
        return json_ready({
            "config": self.config, "amplitude": self.amplitude,
            "amplitude_over_b": self.amplitude_over_b, "omega": self.omega,
            "frequency_hz": self.frequency_hz, "N_real": self.N.real, "N_imag": self.N.imag,
            "stable": self.stable, "stability": self.stability,
            "piston_amplitude": self.piston_amplitude, "residual": self.residual,
            "cut": self.cut, "signal": self.signal, "x_amplitude": self.piston_amplitude,
            "theta_m_amplitude": self.theta_m_amplitude,
            "df_applies": None if v is None else v.applies,
            "df_validity": None if v is None else "; ".join(v.reasons),
            "filter_ratio": math.nan if v is None else v.filter_ratio,
            "gap_mode_max_real": math.nan if v is None else v.gap_mode_max_real,
            "stuck_fraction": math.nan if v is None else v.stuck_fraction,
            "other_roots_max_real": self.other_roots_max_real})


def sweep_response(L: Any, nonlinearity: Any, amplitudes: Any, omega: Any) -> np.ndarray:
    """``N(A)·L(jω)`` on the grid amplitudes × omega, one vectorised product (``L(jω)`` from
    the loop's modal form, :mod:`eha_lti._modal`).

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
    A = check_grid("amplitudes", amplitudes)
    w = check_grid("omega", omega, unit="rad/s")
    Lss = as_siso_ss(L)
    h = ModalLoops([(Lss.A, Lss.B, Lss.C, Lss.D)]).response(w, np.zeros(w.size, int))
    return as_df(nonlinearity)(A)[:, None] * h[None, :]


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
        eig = closed_loop_eigenvalues(Lss, complex(df(np.array([a]))[0]))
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

    def n_of(a: float) -> complex:
        return complex(df(np.array([a]))[0])

    def l_of(w: float) -> complex:
        return complex(frequency_response(Lss, np.array([w]))[0])

    # g = 1 + N(A) L(jω): N at the amplitude and L at ω, each evaluated once
    n0, l0 = n_of(amplitude), l_of(omega)
    da, dw = h * amplitude, h * omega
    gA = ((1 + n_of(amplitude + da) * l0) - (1 + n_of(amplitude - da) * l0)) / (2 * da)
    gW = ((1 + n0 * l_of(omega + dw)) - (1 + n0 * l_of(omega - dw))) / (2 * dw)
    return bool(gA.real * gW.imag - gW.real * gA.imag > 0)


# ------------------------------------------------------------------ validity of the DF
@dataclass(frozen=True)
class DFValidity:
    """Whether the describing-function answer for a limit cycle can be trusted.

    Attributes
    ----------
    filter_ratio : float
        ``max |L(jkω)|/|L(jω)|`` over odd ``k = 3 ... max_order`` at the cycle [-].
    filter_order : int
        The ``k`` of that maximum.
    max_order : int
        The largest order checked.
    filter_threshold : float
        Filter ratio above which the loop is said to filter poorly [-].
    gap_roots : numpy.ndarray
        Closed-loop roots with ``N = 0`` (the backlash open: the poles of L) [1/s].
    gap_mode_max_real : float
        Their largest real part, structural roots at 0 left out [1/s] (``-inf`` if none).
    cycle_roots : numpy.ndarray
        Roots of ``1 + N(A)·L(s) = 0`` [1/s].
    other_roots : numpy.ndarray
        The cycle's roots but the critical one at ``jω`` (and ``-jω`` when N is real)
        [1/s], structural roots included.
    other_roots_max_real : float
        Their largest real part [1/s] (``-inf`` if none).
    neutral_roots : numpy.ndarray
        Structural roots at ``s = 0``: at the origin both with ``N = 0`` and ``N = N(A)``
        (hence for every N, the roots being ``1 + N·L = 0`` for a linear family in N),
        detected as ``|s| <= 1e-9·max|root|``.  Neutral, not stable.
    applies : bool
        No reason below: the describing function's assumptions hold at this cycle.
    reasons : tuple of str
        What makes the describing-function answer doubtful.
    stuck_fraction : float
        At the load friction: the share of the period the load would stick under the
        cycle's force (:func:`eha_lti.friction.sliding_limit_cycles`); ``nan`` elsewhere.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import DFValidity, limit_cycles
    >>> [cycle] = limit_cycles(EHAParameters(), "mil")
    >>> v = cycle.validity
    >>> isinstance(v, DFValidity), v.applies, len(v.reasons), v.neutral_roots.size
    (True, False, 3, 1)
    >>> print(v.reasons[1])
    the gap mode is unstable: real pole at 52.2 1/s
    """

    filter_ratio: float
    filter_order: int
    max_order: int
    filter_threshold: float
    gap_roots: np.ndarray
    gap_mode_max_real: float
    cycle_roots: np.ndarray
    other_roots: np.ndarray
    other_roots_max_real: float
    neutral_roots: np.ndarray
    applies: bool
    reasons: tuple[str, ...]
    stuck_fraction: float = math.nan

    def as_record(self) -> dict[str, Any]:
        """A JSON-ready record (roots as ``[re, im]`` pairs).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import limit_cycles
        >>> record = limit_cycles(EHAParameters(), "mil")[0].validity.as_record()
        >>> record["applies"], record["filter_order"], round(record["filter_ratio"], 3)
        (False, 3, 0.68)
        """
        return json_ready(self.__dict__)

    def plot(self, ax: Any = None) -> Any:
        """The roots with ``N = 0`` (gap) and with ``N(A)`` (cycle) in the s-plane.

        Returns
        -------
        matplotlib.axes.Axes

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import limit_cycles
        >>> ax = limit_cycles(EHAParameters(), "mil")[0].validity.plot()
        >>> ax.get_legend_handles_labels()[1]
        ['gap mode (N = 0)', 'cycle (N = N(A))']
        """
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(5.0, 4.0), layout="constrained").subplots()
        ax.plot(self.gap_roots.real, self.gap_roots.imag, "x", label="gap mode (N = 0)")
        ax.plot(self.cycle_roots.real, self.cycle_roots.imag, "o", mfc="none",
                label="cycle (N = N(A))")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
        ax.legend()
        return ax


def _roots_text(roots: np.ndarray) -> str:
    r = roots[np.argmax(roots.real)]
    if abs(r.imag) <= 1e-9 * max(1.0, abs(r)):
        return f"real pole at {r.real:.3g} 1/s"
    return f"poles at {r.real:.3g} ± {abs(r.imag):.3g}j 1/s"


def df_validity(L: Any, nonlinearity: Any, amplitude: float, omega: float, *,
                max_order: int = 21, filter_threshold: float = 0.2) -> DFValidity:
    """Check the assumptions of a describing-function cycle ``1 + N(A)·L(jω) = 0``.

    Reasons (each makes ``applies`` False): the loop filters the harmonics poorly (filter
    ratio above ``filter_threshold``); the gap mode (``N = 0``) is unstable; a structural
    root at ``s = 0`` (the cycle may drift along a family, and the amplitude criterion
    cannot settle stability); another root in the closed right half-plane.  Root
    tolerances as :func:`eha_lti.stability.verdict`: ``1e-9·max(1, max|root|)``.

    Parameters
    ----------
    L : control.LTI
        SISO loop closing as ``1 + N·L = 0``.
    nonlinearity : callable or DescribingFunctionNonlinearity
        ``N(A)``.
    amplitude, omega : float
        The cycle [amplitude units], [rad/s].
    max_order : int
        Largest harmonic order in the filter ratio (odd orders from 3), >= 3.
    filter_threshold : float
        Largest acceptable filter ratio [-], > 0.  With the default 0.2 a harmonic of θm
        is at most a fifth of the play output's harmonic of the same order, relative to
        the fundamental.

    Returns
    -------
    DFValidity

    Examples
    --------
    A strongly filtering loop, ``K/(s(s+1)(s+2))`` with a backlash, where the describing
    function is known to be good:

    >>> import control
    >>> import numpy as np
    >>> from eha_lti.limit_cycles import backlash_df_callable, df_validity, find_limit_cycles
    >>> L = control.tf([4.0], [1.0, 3.0, 2.0, 0.0])
    >>> N = backlash_df_callable(0.1)
    >>> cycles = find_limit_cycles(L, N, 0.1 * (1 + np.logspace(-6, 3, 400)),
    ...                            np.logspace(-2, 1, 400))
    >>> stable = [c for c in cycles if c.stable][0]
    >>> v = df_validity(L, N, stable.amplitude, stable.omega)
    >>> v.applies, v.reasons, round(v.filter_ratio, 3), round(v.gap_mode_max_real, 9) == 0
    (True, (), 0.09, True)
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)
    amplitude = check_number("amplitude", amplitude, low=0, low_open=True)
    omega = check_number("omega", omega, low=0, low_open=True, unit="rad/s")
    max_order = check_int("max_order", max_order, 3)
    filter_threshold = check_number("filter_threshold", filter_threshold, low=0, low_open=True)
    k = np.arange(3, max_order + 1, 2)
    h = frequency_response(Lss, np.concatenate([[omega], k * omega]))
    n_a = complex(df(np.array([amplitude]))[0])
    gap = np.linalg.eigvals(Lss.A) if Lss.nstates else np.zeros(0, complex)
    cyc = closed_loop_eigenvalues(Lss, n_a) if Lss.nstates else np.zeros(0, complex)
    return _validity(h, n_a, gap, cyc, omega, max_order, filter_threshold)


def _without(roots: np.ndarray, i: int) -> np.ndarray:
    """``numpy.delete(roots, i)`` of a 1-D array (without its generic index handling)."""
    return np.concatenate((roots[:i], roots[i + 1:]))


def _validity(h: np.ndarray, n_a: complex, gap: np.ndarray, cyc: np.ndarray, omega: float,
              max_order: int, filter_threshold: float, critical: int | None = None
              ) -> DFValidity:
    """:func:`df_validity` from ``L`` at ``ω, 3ω, 5ω, ... max_order·ω`` (``h``), ``N(A)``,
    the roots with ``N = 0`` (``gap``) and with ``N(A)`` (``cyc``; ``critical``: the index
    of the one nearest ``jω``, if known)."""
    k = np.arange(3, max_order + 1, 2)
    ratios = np.abs(h[1:]) / abs(h[0])
    i = int(np.argmax(ratios))
    a_gap, a_cyc = np.abs(gap), np.abs(cyc)
    tol_gap = 1e-9 * max(1.0, float(a_gap.max())) if gap.size else 0.0
    tol_cyc = 1e-9 * max(1.0, float(a_cyc.max())) if cyc.size else 0.0
    n_struct = min(int(np.count_nonzero(a_gap <= tol_gap)),
                   int(np.count_nonzero(a_cyc <= tol_cyc)))
    # the critical root (and its mirror when the loop is real), then the structural ones
    if cyc.size:
        rest = _without(cyc, int(np.argmin(np.abs(cyc - 1j * omega)))
                        if critical is None else critical)
    else:
        rest = cyc
    if abs(n_a.imag) <= 1e-12 * abs(n_a) and rest.size:
        j = int(np.argmin(np.abs(rest + 1j * omega)))
        if abs(rest[j] + 1j * omega) <= 1e-6 * max(omega, 1.0):
            rest = _without(rest, j)
    if n_struct:
        order = np.argsort(np.abs(rest))
        neutral, live = rest[order[:n_struct]], rest[order[n_struct:]]
        gap_live = gap[np.argsort(a_gap)[n_struct:]]
    else:
        neutral, live, gap_live = rest[:0], rest, gap
    gap_max = float(gap_live.real.max()) if gap_live.size else -math.inf
    others_max = float(rest.real.max()) if rest.size else -math.inf
    live_max = float(live.real.max()) if live.size else -math.inf
    reasons = []
    if ratios[i] > filter_threshold:
        reasons.append(f"the loop filters harmonics poorly: |L({k[i]}jω)|/|L(jω)| = "
                       f"{ratios[i]:.3g} (threshold {filter_threshold:g}, odd orders 3 to "
                       f"{max_order})")
    if gap_max > tol_gap:
        reasons.append(f"the gap mode is unstable: {_roots_text(gap_live)}")
    if n_struct:
        reasons.append("a neutral root at s = 0 (structural: a root for every N): the cycle "
                       "may drift along a family")
    if live_max > tol_cyc:
        reasons.append(f"another closed-loop root is in the right half-plane "
                       f"({_roots_text(live)}): the loop diverges away from the cycle")
    elif live_max >= -tol_cyc:
        reasons.append(f"another closed-loop root is on the imaginary axis (Re = "
                       f"{live_max:.3g} 1/s)")
    return DFValidity(
        filter_ratio=float(ratios[i]), filter_order=int(k[i]), max_order=max_order,
        filter_threshold=filter_threshold, gap_roots=gap, gap_mode_max_real=gap_max,
        cycle_roots=cyc, other_roots=rest, other_roots_max_real=others_max,
        neutral_roots=neutral, applies=not reasons, reasons=tuple(reasons))


def _stability_label(frozen: bool, loeb: bool, validity: DFValidity) -> str:
    """``stable`` / ``unstable`` / ``undetermined: <why>`` from the criteria and the roots."""
    roots = validity.cycle_roots
    tol = 1e-9 * max(1.0, float(np.abs(roots).max())) if roots.size else 0.0
    neutral = set(validity.neutral_roots.tolist())
    live_max = max((z.real for z in validity.other_roots.tolist() if z not in neutral),
                   default=-math.inf)  # the other roots but the neutral ones
    if live_max > tol:
        live = np.setdiff1d(validity.other_roots, validity.neutral_roots)
        return f"unstable: another closed-loop root in the right half-plane ({_roots_text(live)})"
    if frozen != loeb:
        return "undetermined: the frozen-N and Loeb criteria disagree"
    if not frozen:
        return "unstable"
    if validity.neutral_roots.size:
        return "undetermined: a neutral root at s = 0 (structural: a root for every N)"
    if live_max >= -tol:
        return f"undetermined: another closed-loop root on the imaginary axis (Re = " \
               f"{live_max:.3g} 1/s)"
    return "stable"


def _locus_parameter(N: np.ndarray) -> tuple[str, np.ndarray] | None:
    """How an amplitude follows from the N it must take, if it does: ``("phase", θ)`` for a
    complex DF whose (unwrapped) phase θ is strictly monotonic in A, ``("value", N)`` for a
    real DF strictly monotonic in A; None otherwise (the polylines are intersected)."""
    if np.all(N.imag == 0):
        key, t = "value", N.real
    else:
        key, t = "phase", np.angle(N)
        if np.any(np.abs(np.diff(t)) >= np.pi):  # else unwrap leaves the phase as it is
            t = np.unwrap(t)
    step = np.diff(t)
    if np.all(step > 0) or np.all(step < 0):
        return key, t
    return None


def _amplitude_candidates(A: np.ndarray, N: np.ndarray, df: DFCallable, w: np.ndarray,
                          nyq: np.ndarray, how: tuple[str, np.ndarray]
                          ) -> list[tuple[float, float]]:
    """Starting points ``(log A, log ω)`` of ``1 + N(A)·L(jω) = 0``, solving for the amplitude
    at each frequency.

    ``N(A) = -1/L(jω)`` must hold.  With a monotonic phase θ(A) the phase of ``-1/L(jω)``
    gives the only amplitude that can solve it at ``ω`` (interpolated on the amplitude grid),
    and a cycle lies where ``log|N|`` there crosses ``log|1/L(jω)|`` between two frequencies;
    with a real, monotonic ``N`` the Nyquist curve must cross the real axis, where
    ``-1/L`` gives the amplitude.  O(len(A) + len(ω)), against O(len(A)·len(ω)) for the
    polylines.
    """
    key, t = how
    la, lw = np.log(A), np.log(w)
    order = np.argsort(t)
    t_sorted, la_sorted = t[order], la[order]
    with np.errstate(divide="ignore", invalid="ignore"):
        target = -1.0 / nyq  # the N a cycle at ω needs
    out: list[tuple[float, float]] = []
    if key == "value":  # the Nyquist curve crosses the real axis, between j and j + 1
        im = nyq.imag
        for j in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
            f = im[j] / (im[j] - im[j + 1])
            x = nyq.real[j] + f * (nyq.real[j + 1] - nyq.real[j])
            if x == 0:
                continue
            value = -1.0 / x
            if t_sorted[0] <= value <= t_sorted[-1]:
                out.append((float(np.interp(value, t_sorted, la_sorted)),
                            float(lw[j] + f * (lw[j + 1] - lw[j]))))
        return out
    lo, hi = t_sorted[0], t_sorted[-1]
    phase = np.angle(target)
    phase = phase + 2 * np.pi * np.ceil((lo - phase) / (2 * np.pi))  # into [lo, lo + 2π)
    valid = np.isfinite(phase) & (phase <= hi)
    if not valid.any():
        return out
    la_star = np.full(w.size, np.nan)
    la_star[valid] = np.interp(phase[valid], t_sorted, la_sorted)
    rho = np.full(w.size, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho[valid] = np.log(np.abs(target[valid])) - np.log(np.abs(df(np.exp(la_star[valid]))))
    both = valid[:-1] & valid[1:]
    for j in np.flatnonzero(both & (np.sign(rho[:-1]) * np.sign(rho[1:]) < 0)):
        f = rho[j] / (rho[j] - rho[j + 1])
        out.append((float(la_star[j] + f * (la_star[j + 1] - la_star[j])),
                    float(lw[j] + f * (lw[j + 1] - lw[j]))))
    for j in np.flatnonzero(valid & (rho == 0)):
        out.append((float(la_star[j]), float(lw[j])))
    return out


def find_limit_cycles(L: Any, nonlinearity: Any, amplitudes: Any, omega: Any,
                      tol: float = 1e-10, *, method: str = "auto") -> list[LimitCycle]:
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
    method : {"auto", "amplitude", "polylines"}
        How the starting points are found.  ``"amplitude"``: solve for the amplitude at each
        frequency, for a describing function whose phase (or, when real, whose value) is
        strictly monotonic in the amplitude on the grid, as the backlash's, a relay's or a
        dead zone's are: ``-1/L(jω)`` then determines the only amplitude that can answer at
        ``ω``, and a cycle lies where the magnitudes cross (linear in the grid sizes).
        ``"polylines"``: intersect the Nyquist curve with the ``-1/N`` locus, every pair of
        segments (for any describing function; quadratic in the grid sizes).
        ``"auto"`` (default): the first where it applies, else the second.  Both start the
        same refinement.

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
    >>> again = find_limit_cycles(L, CoulombNonlinearity(1.0), np.geomspace(0.01, 10, 200),
    ...                           np.geomspace(0.1, 10, 400), method="polylines")
    >>> abs(again[0].omega - cycle.omega) < 1e-12
    True
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)
    method = check_choice("method", method, ("auto", "amplitude", "polylines"))
    A = check_grid("amplitudes", amplitudes)
    w = check_grid("omega", omega, unit="rad/s")
    system = (Lss.A, Lss.B, Lss.C, Lss.D)
    return _search(system, ModalLoops.of(system), df, A, w, tol, method)


def _poles(A: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``A`` [1/s] (none for a static loop)."""
    return np.linalg.eigvals(A) if A.shape[0] else np.zeros(0, complex)


def _search(system: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], loop: ModalLoops,
            df: DFCallable, A: np.ndarray, w: np.ndarray, tol: float, method: str
            ) -> list[LimitCycle]:
    """:func:`find_limit_cycles` of the SISO loop ``system`` (``(A, B, C, D)``, its modal
    form ``loop``: :meth:`eha_lti._modal.ModalLoops.of`) on the checked grids; the
    validity's roots with ``N = 0`` are the modal form's poles.

    The grid's ``L(jω)`` is the modal form's to :data:`eha_lti._modal.GRID_RTOL` (the
    starts are refined); the refinement and the classification evaluate it to
    :data:`eha_lti._modal.MODAL_RTOL`.
    """
    N = df(A)
    alive = np.abs(N) > 0
    A, N = A[alive], N[alive]
    if A.size < 2:
        return []
    poles = loop.poles[0]
    nyq = loop.response(w, np.zeros(w.size, int), rtol=GRID_RTOL)
    how = _locus_parameter(N) if method != "polylines" else None
    if method == "amplitude" and how is None:
        raise UserInputError("method='amplitude' needs a describing function whose phase (or, "
                             "when it is real, whose value) is strictly monotonic in the "
                             "amplitude on the grid; use method='polylines' or 'auto'")
    if how is not None:
        starts = _amplitude_candidates(A, N, df, w, nyq, how)
    else:
        locus = -1.0 / N
        starts = [(math.log(A[i]) + t * math.log(A[i + 1] / A[i]),
                   math.log(w[j]) + u * math.log(w[j + 1] / w[j]))
                  for i, j, t, u in _segment_intersections(locus, nyq)]
    found: list[LimitCycle] = []

    def response(x: np.ndarray) -> np.ndarray:
        return loop.response(x, np.zeros(x.size, int))

    def known(a: float, om: float) -> bool:
        return any(abs(a - c.amplitude) <= 1e-6 * a and abs(om - c.omega) <= 1e-6 * om
                   for c in found)

    for la, lw in starts:
        cycle = None
        x = _refine_newton(loop, df, la, lw)
        if x is not None:
            if known(*x):
                continue
            cycle = _cycle_at(system, response, df, x[0], x[1], poles)
            if not (cycle.residual < tol and cycle.N != 0):
                cycle = None
        if cycle is None:
            sol = _refine(loop, df, la, lw, tol)
            if sol is None or known(sol[0], sol[1]):
                continue
            cycle = _cycle_at(system, response, df, sol[0], sol[1], poles)
        found.append(cycle)
    return sorted(found, key=lambda c: c.amplitude)


def limit_cycle_at(L: Any, nonlinearity: Any, amplitude: float, omega: float) -> LimitCycle:
    """The :class:`LimitCycle` at a solution ``(A, ω)`` of ``1 + N(A)·L(jω) = 0``: its
    residual, stability criteria, label and validity check.

    The numbers of :func:`critical_root_real_parts`, :func:`limit_cycle_stable`,
    :func:`loeb_stable` and :func:`df_validity` at the cycle, each evaluation of ``N`` and
    ``L`` and each set of roots made once.

    Examples
    --------
    >>> import math
    >>> import control
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> from eha_lti.limit_cycles import limit_cycle_at
    >>> c = limit_cycle_at(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), CoulombNonlinearity(1.0),
    ...                    2 / (3 * math.pi), math.sqrt(2))
    >>> c.stability, c.residual < 1e-12
    ('stable', True)
    """
    Lss = as_siso_ss(L)
    df = as_df(nonlinearity)
    a = check_number("amplitude", amplitude, low=0.0, low_open=True)
    om = check_number("omega", omega, low=0.0, low_open=True, unit="rad/s")
    return _cycle_at((Lss.A, Lss.B, Lss.C, Lss.D), lambda x: frequency_response(Lss, x), df,
                     a, om, _poles(Lss.A))


_FROZEN_EPS = 1e-4  # the frozen-N criterion's relative amplitude step (limit_cycle_stable)
_LOEB_H = 1e-6  # Loeb's relative central-difference step (loeb_stable)
_MAX_ORDER, _FILTER_THRESHOLD = 21, 0.2  # df_validity's defaults


def _cycle_at(system: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
              response: Callable[[np.ndarray], np.ndarray], df: DFCallable, a: float,
              om: float, gap: np.ndarray) -> LimitCycle:
    """:func:`limit_cycle_at` of the loop ``system`` whose ``L(jω)`` is ``response`` and
    whose poles are ``gap``: ``N`` at the five amplitudes and ``L`` at the thirteen
    frequencies the criteria need, in one call each, and the roots at ``N(A)`` and
    ``N(A(1 ± ε))`` in one stacked eigenvalue call (the numbers of
    :func:`critical_root_real_parts`, :func:`loeb_stable` and :func:`df_validity`)."""
    A_mat, B, C, D = system
    da, dw = _LOEB_H * a, _LOEB_H * om
    n_all = df(np.array([a, a * (1 + _FROZEN_EPS), a * (1 - _FROZEN_EPS), a + da, a - da]))
    n, n_up, n_down, n_plus, n_minus = (complex(v) for v in n_all)
    k = np.arange(3, _MAX_ORDER + 1, 2)
    h_all = response(np.concatenate([[om], k * om, [om + dw, om - dw]]))
    h = h_all[:-2]
    l0, l_plus, l_minus = complex(h_all[0]), complex(h_all[-2]), complex(h_all[-1])
    res = abs(1 + n * l0)
    # the roots of 1 + N L(s) = 0 at N(A), N(A(1+ε)), N(A(1-ε)) (closed_loop_eigenvalues)
    if A_mat.shape[0]:
        BC, d = B @ C, complex(D[0, 0])
        g = np.array([n, n_up, n_down])
        roots = np.linalg.eigvals(A_mat - g[:, None, None] * BC / (1 + g * d)[:, None, None])
    else:
        roots = np.zeros((3, 0), complex)
    cyc = roots[0]
    # critical_root_real_parts: the critical root at N(A(1 ± ε)), the other roots at N(A)
    crit = np.argmin(np.abs(roots - 1j * om), axis=1).tolist()
    re_up, re_down = float(roots[1, crit[1]].real), float(roots[2, crit[2]].real)
    rest = _without(cyc, crit[0])
    rest = rest[np.abs(rest + 1j * om) > 1e-6 * max(om, 1.0)]  # drop the conjugate
    others = float(rest.real.max()) if rest.size else -math.inf
    frozen = bool(re_up < 0 < re_down)
    # loeb_stable
    gA = ((1 + n_plus * l0) - (1 + n_minus * l0)) / (2 * da)
    gW = ((1 + n * l_plus) - (1 + n * l_minus)) / (2 * dw)
    loeb = bool(gA.real * gW.imag - gW.real * gA.imag > 0)
    validity = _validity(h, n, gap, cyc, om, _MAX_ORDER, _FILTER_THRESHOLD, crit[0])
    label = _stability_label(frozen, loeb, validity)
    return LimitCycle(amplitude=a, omega=om, frequency_hz=om / (2 * math.pi), N=n,
                      residual=res, stable=label == "stable", loeb_stable=loeb,
                      other_roots_max_real=others, stability=label, validity=validity)


_DF_STEP = 1e-7  # relative amplitude step of dN/dA in the Newton refinement
_NEWTON_ITER = 30


def _refine_newton(loop: ModalLoops, df: DFCallable, la: float, lw: float
                   ) -> tuple[float, float] | None:
    """``(A, ω)`` of ``g = 1 + N(A)·L(jω) = 0`` on ``x = (log A, log ω)`` by Newton's method:
    the 2 × 2 real system of ``∂g/∂log A = A N'(A) L`` (``N'`` by a central difference of
    relative step 1e-7) and ``∂g/∂log ω = N ω dL/dω`` (the modal form's closed-form
    derivative), from the start ``(la, lw)``.

    Until a step is below ``1e-12`` of ``max(1, |x|)``, or below ``1e-7`` of it and a
    thousandth of the step before (quadratic convergence: the error after it is of the order
    of its square); None (for :func:`_refine`) when a step leaves the box of :func:`_refine`
    (``e`` either side of the start), the system is singular or the iteration does not
    settle.  The caller checks ``|g| < tol`` at the answer.
    """
    x_a, x_w = la, lw
    prev = math.inf
    for _ in range(_NEWTON_ITER):
        amp, om = math.exp(x_a), math.exp(x_w)
        n3 = df(np.array([amp, amp * (1 + _DF_STEP), amp * (1 - _DF_STEP)]))
        l0, dl = loop.slope_at(om)
        n = complex(n3[0])
        g = 1 + n * l0
        g_a = (complex(n3[1]) - complex(n3[2])) / (2 * _DF_STEP) * l0  # dN/dlog A · L
        g_w = n * om * dl  # N · dL/dlog ω
        det = g_a.real * g_w.imag - g_w.real * g_a.imag
        if not (math.isfinite(det) and det != 0.0):
            return None
        step_a = -(g.real * g_w.imag - g_w.real * g.imag) / det
        step_w = -(g_a.real * g.imag - g.real * g_a.imag) / det
        x_a, x_w = x_a + step_a, x_w + step_w
        if not (abs(x_a - la) <= 1.0 and abs(x_w - lw) <= 1.0):
            return None
        size = max(abs(step_a) / max(1.0, abs(x_a)), abs(step_w) / max(1.0, abs(x_w)))
        if size <= 1e-12 or (size <= 1e-7 and size <= 1e-3 * prev):
            return math.exp(x_a), math.exp(x_w)
        prev = size
    return None


def _refine(loop: ModalLoops, df: DFCallable, la: float, lw: float, tol: float
            ) -> tuple[float, float, complex, float] | None:
    """``g = 1 + N(A)·L(jω) = 0`` on (log A, log ω) by scipy's bounded ``least_squares``,
    where :func:`_refine_newton` does not settle.

    The bounds (a factor ``e`` either side of the start, the intersection of the polylines)
    keep the solver on the crossing it starts from: where ``N`` flattens (a backlash far
    above its dead zone) ``g`` hardly changes with ``A``, and an unbounded step can run off
    to an amplitude at infinity.  ``L(jω)`` from the loop's modal form
    (:class:`eha_lti._modal.ModalLoops`).
    """
    from scipy.optimize import least_squares

    zero = np.zeros(1, int)
    # N(A) and L(jω) by their arguments: a finite-difference step moves one of the two
    n_of: dict[float, complex] = {}
    l_of: dict[float, complex] = {}

    def g(x: np.ndarray) -> complex:
        la, lw = float(x[0]), float(x[1])
        n = n_of.get(la)
        if n is None:
            n = n_of[la] = complex(df(np.array([math.exp(la)]))[0])
        h = l_of.get(lw)
        if h is None:
            h = l_of[lw] = complex(loop.response(np.array([math.exp(lw)]), zero)[0])
        return 1 + n * h

    def residual(x: np.ndarray) -> list[float]:
        gx = g(x)
        return [gx.real, gx.imag]

    x0 = np.array([la, lw])
    sol = least_squares(residual, x0, bounds=(x0 - 1.0, x0 + 1.0), method="trf",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale=1.0)
    a, om = math.exp(sol.x[0]), math.exp(sol.x[1])
    res = abs(g(sol.x))
    n = n_of[float(sol.x[0])]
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
    >>> m = backlash_sweep(EHAParameters(), "mil", amplitudes_over_b=[2.0, 10.0]).margins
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
    b = check_number("b", b, low=0.0, low_open=True, unit="rad")
    f = describing.backlash_df_of(b, complex_out=check_bool("complex_df", complex_df))
    return lambda A: np.asarray(f(np.asarray(A, float)), complex)


def _backlash_matrices(params: EHAParameters, config: str
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The matrices of ``open_loop(params, config, "backlash")``, bit for bit, without its
    blocks."""
    check_params(params)
    check_config(config, CONFIGS)
    if params.b <= 0:
        raise UserInputError("the backlash half-width b must be > 0 [rad] for a "
                             f"describing-function analysis (b = {params.b!r}: the "
                             "configuration has no backlash)")
    return open_loop_matrices(params, config, "backlash")


def _backlash_loop(params: EHAParameters, config: str) -> control.StateSpace:
    return control.ss(*_backlash_matrices(params, config))


def _default_grids(params: EHAParameters, poles: np.ndarray,
                   n_amplitudes: int, n_omega: int) -> tuple[np.ndarray, np.ndarray]:
    """The default grids of :func:`limit_cycles` for a loop of poles ``poles`` [1/s]
    (increasing, finite and > 0 by construction: :func:`find_limit_cycles`' checks hold)."""
    poles = np.abs(poles)
    hi = 1e2 * max(1.0, float(poles.max()))
    A = params.b * _amplitude_steps(n_amplitudes)
    w = np.logspace(-2, math.log10(hi), n_omega)
    return A, w


@functools.lru_cache(maxsize=8)
def _amplitude_steps(n_amplitudes: int) -> np.ndarray:
    """``1 + numpy.logspace(-8, 4, n_amplitudes)``: the default amplitudes over ``b``."""
    steps = 1.0 + np.logspace(-8, 4, n_amplitudes)
    steps.setflags(write=False)
    return steps


#: The signal at each cut of the nonlinearities, and its unit.
CUT_SIGNALS = {"backlash": ("theta_m", "rad"), "friction": ("xdot", "m/s"),
               "coulomb": ("omega_m", "rad/s")}


def cut_describing_function(params: EHAParameters, cut: str = "backlash",
                            complex_df: bool = True) -> DFCallable:
    """The describing function of the nonlinearity at ``cut``, amplitude -> ``N``.

    ``"backlash"``: :func:`backlash_df_callable` of ``params.b``; ``"friction"``: the
    Chinniah law of Eqs. (1)-(3) (:func:`eha_lti.describing.chinniah_df`, its negative slope
    ``a2`` included) for a sinusoidal load velocity [m/s], plus ``-B`` when the nonlinear
    model has no viscous ``B`` (``B_time_domain=False``; the linear cut keeps it);
    ``"coulomb"``: the relay ``4 TDB/(π A)`` of the motor's Coulomb torque for a sinusoidal
    motor speed [rad/s] (:func:`eha_lti.describing.coulomb_df`).

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import cut_describing_function
    >>> N = cut_describing_function(EHAParameters(), "coulomb")
    >>> round(float(N(np.array([1.0]))[0].real * np.pi / 4), 12)  # TDB [N·m]
    0.001
    """
    p = check_params(params)
    if cut == "backlash":
        return backlash_df_callable(p.b, check_bool("complex_df", complex_df))
    if cut == "friction":
        extra = (p.B if p.B_time_domain else 0.0) - p.B
        return lambda A: np.asarray(describing.chinniah_df(np.asarray(A, float), p.a1, p.a2,
                                                           p.a3) + extra, complex)
    if cut == "coulomb":
        return lambda A: np.asarray(describing.coulomb_df(np.asarray(A, float), p.TDB), complex)
    raise UserInputError(f"cut must be one of {', '.join(CUT_SIGNALS)}; got {cut!r}")


def limit_cycles(params: EHAParameters, config: str = "conventional", complex_df: bool = True,
                 amplitudes: Any = None, omega: Any = None, n_amplitudes: int = 1000,
                 n_omega: int = 2000, *, cut: str = "backlash", method: str = "auto",
                 compiled: bool = False) -> list[LimitCycle]:
    """Limit cycles of ``config`` at a nonlinearity's cut: ``1 + N(A)·L(jω) = 0``.

    At the backlash (default), ``L = -θm/θp`` (:func:`eha_lti.loops.open_loop`) and ``N``
    the backlash describing function of half-width ``params.b`` (assumed: not in the
    paper), complex (default) or the paper's real Eq. (4); the amplitude is θm [rad].  At the
    load friction (``cut="friction"``, ``L = -ẋ/F_f``) and at the motor's Coulomb torque
    (``"coulomb"``, ``L = -ωm/T_f``) ``N`` is :func:`cut_describing_function` and the
    amplitude is that of ẋ [m/s] or ωm [rad/s]; the equivalent x [m]
    (``piston_amplitude``) and θm [rad] (``theta_m_amplitude``) come from the linear loop at
    the cycle.  Default grids: at the backlash ``θm/b - 1`` from 1e-8 to 1e4 (log-spaced),
    at the friction ẋ from 1e-6 to 10 m/s, at the Coulomb torque ωm from 1e-6 to 1e4 rad/s;
    ω from 1e-2 to 100 times the largest pole of L.  The sliding friction DF assumes that
    the load slides all the time: :mod:`eha_lti.friction` has the one with its stick phases.
    ``method``: the search of :func:`find_limit_cycles` (by default the amplitude solved
    at each frequency where the describing function allows it, as the backlash's does).
    ``compiled``: at the backlash, ``L`` by the numba kernels of
    :class:`eha_lti._modal.ModalLoops` (a parameter study's route; the same cycles to the
    rounding of the sums).

    Returns
    -------
    list of LimitCycle
        With ``amplitude`` [the cut's unit], ``amplitude_over_b`` (the backlash cut),
        ``piston_amplitude`` [m], ``theta_m_amplitude`` [rad], ``omega`` [rad/s],
        ``frequency_hz``, ``N``, ``stability`` and ``validity``.

    Raises
    ------
    UserInputError
        Unknown config or cut, or a cut without its nonlinearity (``b = 0`` at the
        backlash, no static or quadratic friction at the load, ``TDB = 0`` at the motor).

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
    >>> [(c.signal, round(c.omega, 2)) for c in limit_cycles(p, "mil", cut="friction")]
    [('xdot', 48.49), ('xdot', 48.49)]
    """
    check_params(params)
    check_config(config, CONFIGS)
    if cut not in CUT_SIGNALS:
        raise UserInputError(f"cut must be one of {', '.join(CUT_SIGNALS)}; got {cut!r}")
    n_a = check_int("n_amplitudes", n_amplitudes, 2)
    n_w = check_int("n_omega", n_omega, 2)
    if cut == "backlash":
        system = _backlash_matrices(params, config)
        complex_df = check_bool("complex_df", complex_df)
        # the margins' reduction, where they were computed
        loop = ModalLoops.of(system, check_bool("compiled", compiled))
        A0, w0 = _default_grids(params, loop.poles[0], n_a, n_w)
        cycles = _search(system, loop, as_df(backlash_df_callable(params.b, complex_df)),
                         A0 if amplitudes is None else check_grid("amplitudes", amplitudes),
                         w0 if omega is None else check_grid("omega", omega, unit="rad/s"),
                         1e-10, check_choice("method", method,
                                             ("auto", "amplitude", "polylines")))
        return [dataclasses.replace(c, amplitude_over_b=c.amplitude / params.b,
                                    piston_amplitude=params.Dp / params.A * c.amplitude,
                                    theta_m_amplitude=c.amplitude, config=config,
                                    cut=cut, signal="theta_m") for c in cycles]
    if cut == "friction" and params.a3 == 0 and params.a1 == 0:
        raise UserInputError("the friction cut needs a Chinniah friction: a1 and a3 are 0")
    if cut == "coulomb" and params.TDB == 0:
        raise UserInputError("the Coulomb cut needs a Coulomb torque: TDB is 0")
    signal = CUT_SIGNALS[cut][0]
    extra = ("theta_m",) if config == "speed" else ("theta_m", "x")
    loop = open_loop(params, config, cut, outputs=extra)  # for the equivalent amplitudes
    L = open_loop(params, config, cut)
    _, w0 = _default_grids(params, _poles(L.A), n_a, n_w)
    A0 = np.geomspace(1e-6, 10.0 if cut == "friction" else 1e4, n_a)
    cycles = find_limit_cycles(L, cut_describing_function(params, cut),
                               A0 if amplitudes is None else amplitudes,
                               w0 if omega is None else omega, method=method)
    out = []
    for c in cycles:
        h = [complex(frequency_response(loop[i, 0], np.array([c.omega]))[0])
             for i in range(1 + len(extra))]  # L, θm, x per unit of the injected signal
        scale = c.amplitude / abs(h[0])  # |u| for the cut signal's amplitude
        theta = abs(h[1]) * scale
        x = abs(h[2]) * scale if len(extra) > 1 else math.nan
        out.append(dataclasses.replace(c, piston_amplitude=x, theta_m_amplitude=theta,
                                       config=config, cut=cut, signal=signal))
    return out


@dataclass(frozen=True, eq=False)
class BacklashSweep:
    """``N(θm)·L(jω)`` of a backlash loop on a grid, and its margins per amplitude.

    Attributes
    ----------
    params : EHAParameters
    config : str
    complex_df : bool
        Complex describing function, or the paper's real Eq. (4).
    amplitudes : numpy.ndarray
        θm [rad].
    omega : numpy.ndarray
        Frequencies [rad/s].
    H : numpy.ndarray
        ``N(θm)·L(jω)``, shape ``(len(amplitudes), len(omega))``.
    margins : AmplitudeMargins

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import BacklashSweep, backlash_sweep
    >>> sweep = backlash_sweep(EHAParameters(), "mil")
    >>> isinstance(sweep, BacklashSweep), sweep.H.shape, sweep.margins.gm.shape
    (True, (40, 4000), (40,))
    """

    params: EHAParameters
    config: str
    complex_df: bool
    amplitudes: np.ndarray
    omega: np.ndarray
    H: np.ndarray
    margins: AmplitudeMargins

    def plot(self) -> Any:
        """The Bode family, the Nyquist plot with the -1/N locus and the margins versus
        amplitude (:func:`eha_lti.plots.sweep_figure`); a Figure.

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import backlash_sweep
        >>> fig = backlash_sweep(EHAParameters(), "mil", amplitudes_over_b=[2.0, 5.0]).plot()
        >>> len(fig.axes)
        7
        """
        from .plots import sweep_figure

        return sweep_figure(self)

    def as_record(self) -> dict[str, Any]:
        """JSON-ready record: config, complex_df, b and one row per amplitude (the columns
        of :meth:`to_csv`; non-finite numbers as None).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import backlash_sweep
        >>> rec = backlash_sweep(EHAParameters(), "mil", [2.0, 5.0]).as_record()
        >>> rec["config"], len(rec["rows"]), sorted(rec["rows"][0])[:3]
        ('mil', 2, ['gm', 'gm_db', 'omega_gc_rad_s'])
        """
        m = self.margins
        with np.errstate(divide="ignore"):
            gm_db = np.where(np.isfinite(m.gm) & (m.gm > 0), 20 * np.log10(m.gm), np.inf)
        rows = [{"theta_m_rad": a, "theta_m_over_b": a / self.params.b, "gm": m.gm[i],
                 "gm_db": gm_db[i], "omega_pc_rad_s": m.omega_pc[i], "pm_deg": m.pm_deg[i],
                 "omega_gc_rad_s": m.omega_gc[i]} for i, a in enumerate(self.amplitudes)]
        return json_ready({"config": self.config, "complex_df": self.complex_df,
                           "b": self.params.b, "rows": rows})

    def to_csv(self, path: str | Path) -> None:
        """Write the margins per amplitude as CSV, whole or not at all.

        Columns ``theta_m_rad, theta_m_over_b, gm, gm_db, omega_pc_rad_s, pm_deg,
        omega_gc_rad_s`` (``inf``/``nan`` where there is no crossing).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.limit_cycles import backlash_sweep
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "sweep.csv"
        ...     backlash_sweep(EHAParameters(), "mil", [2.0, 5.0]).to_csv(path)
        ...     print(path.read_text().splitlines()[0])
        theta_m_rad,theta_m_over_b,gm,gm_db,omega_pc_rad_s,pm_deg,omega_gc_rad_s
        """
        from .io import write_atomic

        m = self.margins
        with np.errstate(divide="ignore"):
            gm_db = np.where(np.isfinite(m.gm) & (m.gm > 0), 20 * np.log10(m.gm), np.inf)
        lines = ["theta_m_rad,theta_m_over_b,gm,gm_db,omega_pc_rad_s,pm_deg,omega_gc_rad_s"]
        for i, a in enumerate(self.amplitudes):
            lines.append(",".join(_csv_number(v) for v in (
                a, a / self.params.b, m.gm[i], gm_db[i], m.omega_pc[i], m.pm_deg[i],
                m.omega_gc[i])))
        write_atomic(path, "\n".join(lines) + "\n")


def _csv_number(v: float) -> str:
    v = float(v)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, ".8g")


def backlash_sweep(params: EHAParameters, config: str = "conventional",
                   amplitudes_over_b: Any = None, omega: Any = None, complex_df: bool = True
                   ) -> BacklashSweep:
    """``N(θm)·L(jω)`` of the backlash loop on a grid, and the margins per amplitude.

    Default grids: 40 amplitudes ``θm/b`` from 1.01 to 100 and 4000 frequencies from 0.1
    to 1e4 rad/s (log-spaced).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import backlash_sweep
    >>> sweep = backlash_sweep(EHAParameters(), "mil")
    >>> sweep.amplitudes.shape, sweep.omega.shape, sweep.H.shape
    ((40,), (4000,), (40, 4000))
    """
    L = _backlash_loop(params, config)
    complex_df = check_bool("complex_df", complex_df)
    r = np.geomspace(1.01, 100.0, 40) if amplitudes_over_b is None else check_real_array(
        "amplitudes_over_b", amplitudes_over_b, positive=True).ravel()
    A = params.b * r
    w = np.logspace(-1, 4, 4000) if omega is None else check_grid("omega", omega,
                                                                   unit="rad/s")
    df = backlash_df_callable(params.b, complex_df)
    return BacklashSweep(params=params, config=config, complex_df=complex_df, amplitudes=A,
                         omega=w, H=sweep_response(L, df, A, w),
                         margins=margins_vs_amplitude(L, df, A, w))


def smallest_gain_with_limit_cycle(params: EHAParameters, config: str = "conventional",
                                   complex_df: bool = True, factors: Any = None
                                   ) -> float | None:
    """Smallest multiple of the position gain at which the backlash loop has a limit cycle.

    Scans ``factors`` (default 0.1 ... 20, 60 log-spaced values) of the configuration's
    position gain (:func:`eha_lti.configs.position_gain_field`: ``KposConv`` or
    ``KposMIL``; the speed loop has none) and refines the first factor with a limit cycle by
    bisection to 1e-4 relative.  Returns ``None`` when no factor in the range gives one, and
    the lowest factor itself when that one already has a cycle: the smallest gain then lies
    at or below the range (the MIL loop of Table 2 has a cycle down to 0.1 ×; pass lower
    ``factors``).  Near a fold of the cycles' branch the grids see the cycles late:
    :func:`eha_lti.continuation.continuation` locates the fold itself.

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
    >>> smallest_gain_with_limit_cycle(p, "speed")
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: config 'speed' has no position gain; it must be conventional or mil
    """
    check_params(params)
    gain = position_gain_field(config)
    base = getattr(params, gain)
    fs = (np.geomspace(0.1, 20.0, 60) if factors is None
          else check_grid("factors", factors, minimum_size=1))

    def has(f: float) -> bool:
        q = dataclasses.replace(params, **{gain: base * f})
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
