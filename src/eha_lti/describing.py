"""Describing functions of the actuator's nonlinearities: backlash, Coulomb torque, friction.

Pure functions of explicit float arguments (no parameter object), vectorised over any
array of amplitudes, plus classes that python-control's own describing-function tools
accept (:func:`control.describing_function`, :func:`control.describing_function_response`).
One concern in one module, as python-control's ``descfcn.py``: its length is the numerical
care of the closed forms (no cancellation at either end of the backlash DF) and the
numerical describing function for stateful elements.

Backlash width convention
-------------------------
Everywhere in this module ``b`` is the backlash **half-width** [rad], as in Eq. (4) of
[1] and in [2]: the total free play between the motor angle θm and the pump angle θp is
``2 b``, and the pump angle lies in ``[θm - b, θm + b]``.  python-control's
:class:`control.friction_backlash_nonlinearity` takes the **total** width ``2 b``;
:func:`to_control_backlash` does the conversion.  In [1] ``b`` is not given: it is an
assumption of this package (``EHAParameters.b``).

Contents
--------
- :func:`Gb` -- Eq. (4) of [1], the real part of the backlash describing function.
- :func:`backlash_df` -- the complex backlash describing function of [2], §5.3.
- :func:`to_control_backlash` -- the same backlash as a python-control object.
- :func:`coulomb_df` -- relay ``T sign(ω)`` (the motor dead-band torque TDB of Eq. (16)).
- :func:`chinniah_df` -- Chinniah load friction, Eqs. (1)-(3) of [1].
- :func:`numerical_df` -- first-harmonic projection of any static or stateful
  nonlinearity, vectorised over the amplitudes.
- :class:`PlayOperator` -- vectorised stateful backlash (play operator) for
  :func:`numerical_df`.
- :class:`BacklashNonlinearity`, :class:`CoulombNonlinearity`,
  :class:`ChinniahFriction` -- :class:`control.DescribingFunctionNonlinearity`
  subclasses.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME Dynamic Systems and Control Conference,
   DSCC2009-2586, Hollywood CA, 2009.
.. [2] J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991,
   §5.3 (describing functions of common nonlinearities: relay, backlash).
.. [3] A. Gelb and W. E. Vander Velde, *Multiple-Input Describing Functions and
   Nonlinear System Design*, McGraw-Hill, 1968 (python-control's backlash, entry 48).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol, cast, runtime_checkable

import control
import numpy as np
import numpy.typing as npt

from ._validation import (
    UserInputError,
    check_bool,
    check_int,
    check_number,
    check_real_array,
)

__all__ = [
    "Gb",
    "backlash_df",
    "backlash_df_of",
    "to_control_backlash",
    "coulomb_df",
    "chinniah_df",
    "numerical_df",
    "StatefulNonlinearity",
    "PlayOperator",
    "BacklashNonlinearity",
    "CoulombNonlinearity",
    "ChinniahFriction",
]

RealResult = np.float64 | npt.NDArray[np.float64]
ComplexResult = np.complex128 | npt.NDArray[np.complex128]

_TWO_PI = 2.0 * math.pi


def _out(arr: np.ndarray) -> Any:
    """0-d arrays become numpy scalars; other shapes are returned as they are."""
    return arr[()] if arr.ndim == 0 else arr


# --------------------------------------------------------------------------------------
# Backlash
# --------------------------------------------------------------------------------------
# Taylor series of psi - sin(psi) = psi^3/3! - psi^5/5! + ... to psi^25/25! (Horner, the
# divisors (2j)(2j+1) from 24·25 down to 4·5), used for psi < _SERIES_LIMIT.  At psi = 2 the
# first omitted term is psi^27/27! ~ 1.2e-20 of the result and the alternating terms cancel by
# less than 20 %.  Above the limit psi - sin(psi) >= 2 - sin 2 = 1.09 and the few-ulp error of
# the algebraic sin(psi) (below) stays a few ulp of the result; just above psi = 1 it would not
# (psi - sin psi = 0.16 there: measured 2e-15 relative with the limit at 1, 9e-16 at 2).
_SERIES_DIVISORS = (600.0, 506.0, 420.0, 342.0, 272.0, 210.0, 156.0, 110.0, 72.0, 42.0, 20.0)
_SERIES_LIMIT = 2.0
# Amplitudes evaluated per block: five scratch arrays of 2**16 floats (2.5 MB) are reused from
# block to block instead of allocating full-length temporaries (benchmarks/run.py, case 1).
_BLOCK = 1 << 16
# Up to this many amplitudes, one at a time on floats (:func:`_backlash_one`): the arrays'
# fixed cost exceeds the arithmetic.
_FEW = 8


def _psi_minus_sin_series(psi: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``psi - sin(psi)`` for ``0 <= psi <= 2`` from its Taylor series (no cancellation)."""
    p2 = psi * psi
    series: float | npt.NDArray[np.float64] = 1.0
    for d in _SERIES_DIVISORS:
        series = 1.0 - p2 / d * series
    return psi * p2 / 6.0 * series


def _backlash_into(theta: npt.NDArray[np.float64], b: float, k: float,
                   real: npt.NDArray[np.float64],
                   imag: npt.NDArray[np.float64] | None) -> None:
    """Real (and, unless ``imag`` is None, imaginary) part of the backlash DF into the 1-D
    arrays ``real``/``imag`` (validated inputs: flat ``theta`` > 0, half-width ``b``).

    Evaluated in blocks of ``_BLOCK`` amplitudes with reused scratch arrays.  With
    ``u = 2b/t - 1 = cos(phi)``, ``phi = 2 atan(sqrt((t - b)/b))`` in [0, pi] and
    ``psi = 2 phi``, Eq. (4) reads ``Gb = k (psi - sin psi) / (2 pi)``: no clipping of the
    asin argument is needed and there is no cancellation at either end.  With
    ``s = tan(phi/2) = sqrt((t - b)/b)``, ``sin psi`` is the exact identity
    ``4 s (1 - s**2)/(1 + s**2)**2 = 4 (2b - t) sqrt(b (t - b)) / t**2``, evaluated as
    ``4 ((2b - t)/t)(b s/t)`` (no overflow for large t); below ``psi = 2`` the Taylor series
    of ``psi - sin psi`` replaces it.  ``t - b`` is exact near the dead zone (Sterbenz).
    """
    n = theta.size
    if b == 0.0:
        real[...] = k  # no backlash: N = k exactly
        if imag is not None:
            imag[...] = 0.0
        return
    c_imag = 4.0 * k / math.pi
    if n <= _FEW:  # a refinement's few amplitudes: the same operations on floats
        for i, t in enumerate(theta.tolist()):
            real[i], im = _backlash_one(t, b, k, c_imag)
            if imag is not None:
                imag[i] = im
        return
    m = min(n, _BLOCK)
    scratch = np.empty((5, m))
    for start in range(0, n, _BLOCK):
        stop = min(start + _BLOCK, n)
        tt, gap, psi, x, y = (row[: stop - start] for row in scratch)
        # theta <= b: dead zone, N = 0 exactly.  Clamping t to b there keeps every quantity
        # below finite and makes them exactly 0 (gap = 0, psi = 0): no masks, no warnings.
        np.maximum(theta[start:stop], b, out=tt)
        np.subtract(tt, b, out=gap)  # >= 0, exact when t is close to b (Sterbenz)
        if imag is not None:
            # (4 k b / (pi t)) (b/t - 1) = (4 k / pi) (b/t) ((b - t)/t): no overflow for large
            # t, and +0 in the dead zone.
            np.divide(b, tt, out=x)
            x *= c_imag
            np.subtract(b, tt, out=y)
            y /= tt
            np.multiply(x, y, out=imag[start:stop])
        rg = gap
        rg /= b  # (t - b)/b; gap is not needed any more
        np.sqrt(rg, out=rg)  # tan(psi/4)
        np.arctan(rg, out=psi)
        psi *= 4.0
        np.subtract(2.0 * b, tt, out=x)
        x /= tt
        np.multiply(rg, b, out=y)  # sqrt(b (t - b))
        y /= tt
        x *= y
        x *= 4.0  # sin(psi), by the identity
        np.subtract(psi, x, out=x)  # psi - sin(psi); exactly 0 in the dead zone
        small = np.flatnonzero((psi < _SERIES_LIMIT) & (psi > 0.0))
        if small.size:
            x[small] = _psi_minus_sin_series(psi[small])
        x /= _TWO_PI
        x *= k
        # min(., k): Gb <= k holds exactly in theory; this keeps it so after rounding.
        np.minimum(x, k, out=real[start:stop])  # Eq. (4)


def _backlash_one(theta: float, b: float, k: float, c_imag: float) -> tuple[float, float]:
    """:func:`_backlash_into` of one amplitude, operation for operation on floats (the
    arctangent by numpy's, as the arrays'): the same bits without the arrays' overhead."""
    t = max(theta, b)
    x = b / t * c_imag
    imag = x * ((b - t) / t)
    rg = math.sqrt((t - b) / b)  # tan(psi/4)
    psi = float(np.arctan(rg)) * 4.0
    x = (2.0 * b - t) / t * (rg * b / t) * 4.0  # sin(psi), by the identity
    x = psi - x
    if 0.0 < psi < _SERIES_LIMIT:
        x = float(_psi_minus_sin_series(np.array([psi]))[0])
    return min(x / _TWO_PI * k, k), imag  # Eq. (4)


def _backlash(theta: npt.NDArray[np.float64], b: float, k: float, complex_out: bool) -> Any:
    """Gb (real) or N (complex) of the validated amplitudes ``theta``, same shape."""
    flat = theta.reshape(-1)
    if complex_out:
        n_out = np.empty(flat.size, dtype=np.complex128)
        parts = n_out.view(np.float64).reshape(flat.size, 2)
        _backlash_into(flat, b, k, parts[:, 0], parts[:, 1])
        return _out(n_out.reshape(theta.shape))
    g_out = np.empty(flat.size)
    _backlash_into(flat, b, k, g_out, None)
    return _out(g_out.reshape(theta.shape))


def Gb(theta_m: npt.ArrayLike, b: float, k: float = 1.0) -> RealResult:
    """Backlash describing function of Eq. (4) of [1] (real part only).

    Parameters
    ----------
    theta_m : array_like
        Amplitude of the sinusoidal motor angle θm entering the backlash [rad];
        any shape, every entry finite and > 0.
    b : float
        Backlash half-width [rad] (total free play ``2 b``: module docstring), finite and
        >= 0.  Not given in [1]: an assumption of this package.
    k : float, optional
        Slope of the backlash characteristic in contact [-] (1 in [1]).  Finite and > 0.

    Returns
    -------
    numpy.float64 or numpy.ndarray
        Gb(θm) [-], the same shape as `theta_m` (a numpy scalar for scalar input).
        0 for θm <= b (inside the dead zone, exactly 0 at θm = b), increasing to `k`
        as θm / b → ∞; exactly `k` for ``b = 0``.

    Raises
    ------
    ValueError
        If `theta_m` is empty, non-finite or <= 0, `b` is non-finite or < 0, or `k` is
        non-finite or <= 0.

    See Also
    --------
    backlash_df : the complex describing function, whose real part this is.

    Notes
    -----
    Eq. (4) of [1] (also [2], §5.3), for half-width ``b`` and θm > b:

    .. math::

        G_b(\\theta_m) = \\frac{k}{\\pi}\\left[\\frac{\\pi}{2}
        - \\arcsin\\left(\\frac{2b}{\\theta_m} - 1\\right)
        - \\left(\\frac{2b}{\\theta_m} - 1\\right)
        \\sqrt{1 - \\left(\\frac{2b}{\\theta_m} - 1\\right)^2}\\right],

    and 0 for θm <= b.  It is evaluated in the equivalent form
    ``Gb = k (ψ - sin ψ) / (2π)`` with ``ψ = 4 atan(√((θm - b)/b))`` (substituting
    ``2b/θm - 1 = cos(ψ/2)``), with the exact ``sin ψ = 4 (2b - θm) √(b (θm - b)) / θm²``
    (no trigonometric call), a Taylor series for ``ψ - sin ψ`` below ψ = 2, and
    capped at `k` against rounding; in blocks of 2**16 amplitudes.  This keeps full
    relative precision just above the dead zone, where the printed form cancels to noise
    (it can even turn negative), and tends smoothly to `k` for large θm / b, so no
    clipping of the arcsin argument is needed: against the printed form in 50-digit
    arithmetic, at most 9e-16 relative (measured) from 1e-14 above the dead zone to
    1e12 b.  [1] keeps only this real part: the phase lag of the backlash
    (:func:`backlash_df`) is dropped.


    Examples
    --------
    >>> from eha_lti.describing import Gb
    >>> float(Gb(0.01, 0.01)), round(float(Gb(0.02, 0.01)), 12), float(Gb(1.0, 0.0))
    (0.0, 0.5, 1.0)
    """
    theta = check_real_array("theta_m", theta_m, unit="rad", positive=True)
    b_ = check_number("b", b, low=0.0, unit="rad")
    k_ = check_number("k", k, low=0.0, low_open=True)
    return _backlash(theta, b_, k_, complex_out=False)


def _backlash_df(theta_m: npt.ArrayLike, b: float, k: float, name: str) -> ComplexResult:
    theta = check_real_array(name, theta_m, unit="rad", positive=True)
    b_ = check_number("b", b, low=0.0, unit="rad")
    k_ = check_number("k", k, low=0.0, low_open=True)
    return _backlash(theta, b_, k_, complex_out=True)


def backlash_df(theta_m: npt.ArrayLike, b: float, k: float = 1.0) -> ComplexResult:
    """Complex describing function of a backlash of half-width `b` ([2], §5.3).

    Parameters
    ----------
    theta_m : array_like
        Amplitude of the sinusoidal input (motor angle θm) [rad]; any shape, every
        entry finite and > 0.
    b : float
        Backlash half-width [rad] (total free play ``2 b``: module docstring), finite and
        >= 0.
    k : float, optional
        Slope of the backlash characteristic in contact [-].  Finite and > 0.

    Returns
    -------
    numpy.complex128 or numpy.ndarray
        N(θm) [-], complex, the same shape as `theta_m`.  ``N = 0`` for θm <= b;
        ``Re N = Gb`` (Eq. (4) of [1]); ``Im N <= 0`` (phase lag); ``|N| <= k`` and
        ``N → k`` as θm / b → ∞; ``N = k`` exactly for ``b = 0``.

    Raises
    ------
    ValueError
        If `theta_m` is empty, non-finite or <= 0, `b` is non-finite or < 0, or `k` is
        non-finite or <= 0.

    Notes
    -----
    For θm > b ([2], §5.3, with half-width b):

    .. math::

        N(\\theta_m) = G_b(\\theta_m)
        + j\\,\\frac{4 k b}{\\pi \\theta_m}\\left(\\frac{b}{\\theta_m} - 1\\right),

    with Gb the real part, Eq. (4) of [1] (see :func:`Gb`).  The imaginary part is
    evaluated as ``-(4k/π)(b/θm)((θm - b)/θm)``.  In the frequency analysis of [1]
    (Figs. 3-5) the pump speed is ``ωp ≈ N(θm) ωm``.  This equals python-control's
    ``friction_backlash_nonlinearity(2 b).describing_function(θm)`` for ``k = 1`` (the
    formula of [3]), which however loses accuracy just above the dead zone.


    Examples
    --------
    >>> from eha_lti.describing import backlash_df
    >>> N = backlash_df([0.005, 0.02], b=0.01)
    >>> N.shape, complex(N[0]), bool(N[1].imag < 0)
    ((2,), 0j, True)
    """
    return _backlash_df(theta_m, b, k, "theta_m")


def backlash_df_of(b: float, k: float = 1.0, complex_out: bool = True
                   ) -> Callable[[npt.ArrayLike], Any]:
    """The backlash describing function of half-width `b` as a function of the amplitude
    alone: :func:`backlash_df` (``complex_out=False``: :func:`Gb`), `b` and `k` checked
    here once, the amplitudes at every call.

    Parameters
    ----------
    b : float
        Backlash half-width [rad], finite and >= 0.
    k : float, optional
        Slope of the characteristic in contact [-], finite and > 0.
    complex_out : bool, optional
        The complex describing function (default) or its real part, Eq. (4) of [1].

    Returns
    -------
    callable
        ``θm -> N(θm)`` [-], as :func:`backlash_df` (or :func:`Gb`) of ``(θm, b, k)``.

    Examples
    --------
    >>> from eha_lti.describing import backlash_df, backlash_df_of
    >>> N = backlash_df_of(0.01)
    >>> complex(N(0.05)) == complex(backlash_df(0.05, 0.01))
    True
    >>> float(backlash_df_of(0.01, complex_out=False)(0.02).round(12))
    0.5
    """
    b_ = check_number("b", b, low=0.0, unit="rad")
    k_ = check_number("k", k, low=0.0, low_open=True)
    complex_out = check_bool("complex_out", complex_out)

    def N(theta_m: npt.ArrayLike) -> Any:
        theta = check_real_array("theta_m", theta_m, unit="rad", positive=True)
        return _backlash(theta, b_, k_, complex_out=complex_out)

    return N


def to_control_backlash(b: float) -> control.friction_backlash_nonlinearity:
    """The backlash of half-width `b` as python-control's backlash object.

    Parameters
    ----------
    b : float
        Backlash **half-width** [rad] (this package's convention: total free play
        ``2 b``).  Finite and >= 0.

    Returns
    -------
    control.friction_backlash_nonlinearity
        ``control.friction_backlash_nonlinearity(2 * b)``: python-control takes the
        **total** width, so the conversion is ``width = 2 b``.  Its
        ``describing_function(A)`` equals :func:`backlash_df` ``(A, b)`` (``k = 1``).

    Raises
    ------
    ValueError
        If `b` is non-finite or < 0.

    Notes
    -----
    The returned object keeps its state (the backlash centre) between calls; it must not
    be placed inside ``control.nlsys``/``interconnect`` (the output function is evaluated
    several times per step), and python-control's ``describing_function_response``
    fails for amplitudes ``A <= b`` (``N = 0``; see :class:`BacklashNonlinearity`).


    Examples
    --------
    >>> import control
    >>> from eha_lti.describing import backlash_df, to_control_backlash
    >>> backlash = to_control_backlash(0.01)
    >>> isinstance(backlash, control.friction_backlash_nonlinearity), backlash.b  # width 2 b
    (True, 0.02)
    >>> bool(abs(backlash.describing_function(0.05) - backlash_df(0.05, 0.01)) < 1e-12)
    True
    """
    b_ = check_number("b", b, low=0.0, unit="rad")
    return control.friction_backlash_nonlinearity(2.0 * b_)  # total width = 2 b


# --------------------------------------------------------------------------------------
# Coulomb torque and Chinniah friction
# --------------------------------------------------------------------------------------
def _coulomb_df(amplitude: npt.ArrayLike, T: float, name: str) -> RealResult:
    A = check_real_array(name, amplitude, unit="rad/s", positive=True)
    T_ = check_number("T", T, low=0.0, unit="N·m")
    return _out(4.0 * T_ / (math.pi * A))


def coulomb_df(amplitude: npt.ArrayLike, T: float) -> RealResult:
    """Describing function of the Coulomb (relay) torque ``T sign(ω)``.

    Parameters
    ----------
    amplitude : array_like
        Amplitude A of the sinusoidal speed ω = A sin(θ) [rad/s]; any shape, every
        entry finite and > 0.
    T : float
        Coulomb torque [N·m], e.g. the motor dead-band torque TDB of Eq. (16) of [1].
        Finite and >= 0.

    Returns
    -------
    numpy.float64 or numpy.ndarray
        N(A) = 4 T / (π A) [N·m·s/rad], real, the same shape as `amplitude`.

    Raises
    ------
    ValueError
        If `amplitude` is empty, non-finite or <= 0, or `T` is non-finite or < 0.

    Notes
    -----
    In the nonlinear model of [1] the dead-band torque of Eq. (16) acts as
    ``TDB sign(ωm)``.  Its first harmonic on ω = A sin θ is
    ``b1 = (1/π) ∫ T sign(sin θ) sin θ dθ = 4T/π`` (over one period) and ``a1 = 0``,
    so ``N = b1 / A = 4T/(πA)`` ([2], §5.3, the ideal relay).  Stiction at ω = 0 is a
    set of measure zero for a sinusoid and does not enter the describing function.


    Examples
    --------
    >>> import math
    >>> from eha_lti.describing import coulomb_df
    >>> float(coulomb_df(2.0, math.pi))  # 4 T/(π A)
    2.0
    >>> coulomb_df([1.0, 2.0], math.pi).tolist()
    [4.0, 2.0]
    """
    return _coulomb_df(amplitude, T, "amplitude")


def _chinniah_df(
    amplitude: npt.ArrayLike, a1: float, a2: float, a3: float, name: str
) -> RealResult:
    A = check_real_array(name, amplitude, unit="m/s", positive=True)
    a1_ = check_number("a1", a1, unit="N·s²/m²")
    a2_ = check_number("a2", a2, unit="N·s/m")
    a3_ = check_number("a3", a3, unit="N")
    return _out(a2_ + 4.0 * a3_ / (math.pi * A) + 8.0 * a1_ * A / (3.0 * math.pi))  # Eqs. (1)-(3)


def chinniah_df(amplitude: npt.ArrayLike, a1: float, a2: float, a3: float) -> RealResult:
    """Describing function of the Chinniah load friction, Eqs. (1)-(3) of [1].

    Parameters
    ----------
    amplitude : array_like
        Amplitude A of the sinusoidal load speed ẋ = A sin(θ) [m/s]; any shape, every
        entry finite and > 0.
    a1 : float
        Quadratic friction coefficient [N·s²/m²] (2.1e4 in [1]).  Finite.
    a2 : float
        Linear (viscous) friction coefficient [N·s/m] (-1450 in [1]).  Finite.
    a3 : float
        Static (Coulomb) friction [N] (46 in [1]).  Finite.

    Returns
    -------
    numpy.float64 or numpy.ndarray
        N(A) = a2 + 4 a3 / (π A) + 8 a1 A / (3π) [N·s/m], real, the same shape as
        `amplitude`.

    Raises
    ------
    ValueError
        If `amplitude` is empty, non-finite or <= 0, or a coefficient is non-finite.

    Notes
    -----
    Eqs. (1)-(3) of [1] read ``F(v) = sign(v)(a1 v² + a3) + a2 v`` (the quadratic term
    changes sign with v: the print of Eq. (3) lost that minus sign).  F is odd and
    static, so on ``v = A sin θ`` its first harmonic has no cosine term (N is real) and

    .. math::

        N(A) = \\frac{1}{\\pi A}\\int_0^{2\\pi} F(A\\sin\\theta)\\sin\\theta\\,d\\theta.

    Term by term, with ``∫|sin θ| dθ = 4``, ``∫sin² θ dθ = π`` and
    ``∫|sin θ|³ dθ = 2·(4/3) = 8/3`` over one period:

    - ``a2 v``: ``a2 A π / (π A) = a2``;
    - ``a3 sign(v)``: ``a3 · 4 / (π A)`` (the relay of :func:`coulomb_df`);
    - ``a1 sign(v) v²``: ``a1 A² (8/3) / (π A) = 8 a1 A / (3π)``.

    With the paper's a2 < 0 the friction has a falling (Stribeck-like) branch at low
    speed; N(A) is smallest at ``A = √(3 a3 / (2 a1))``.


    Examples
    --------
    >>> import math
    >>> from eha_lti.describing import chinniah_df
    >>> round(float(chinniah_df(0.1, 2.1e4, -1450.0, 46.0)), 2)  # [N·s/m] at 0.1 m/s
    918.23
    >>> A_min = math.sqrt(3 * 46.0 / (2 * 2.1e4))  # where N(A) is smallest
    >>> round(float(chinniah_df(A_min, 2.1e4, -1450.0, 46.0)), 2)
    593.54
    """
    return _chinniah_df(amplitude, a1, a2, a3, "amplitude")


# --------------------------------------------------------------------------------------
# Numerical describing function
# --------------------------------------------------------------------------------------
@runtime_checkable
class StatefulNonlinearity(Protocol):
    """Protocol of a stateful (hysteretic) nonlinearity for :func:`numerical_df`.

    Both methods operate on arrays: one independent copy of the element per amplitude.

    Optional fast path (not part of the protocol check): a method
    ``harmonic_sums(amplitudes, sin_theta, cos_theta, warmup_periods) -> (S, C)``, given
    the flat amplitudes and the sample vectors of :func:`numerical_df`, returns the sums
    ``S_i = Σ_j y_ij sin_theta[j]`` and ``C_i = Σ_j y_ij cos_theta[j]`` over the analysed
    period, where ``y_ij`` is the output that ``initial_state``/``step`` would give for the
    input ``amplitudes[i]·sin_theta[j]`` after ``warmup_periods`` whole periods; or
    ``NotImplemented`` to decline (then the step loop runs).  :class:`PlayOperator` and
    :class:`BacklashNonlinearity` implement it with a compiled (numba) kernel.

    Examples
    --------
    >>> from eha_lti.describing import PlayOperator, StatefulNonlinearity
    >>> isinstance(PlayOperator(0.01), StatefulNonlinearity)
    True
    >>> isinstance(abs, StatefulNonlinearity)  # a static function
    False
    """

    def initial_state(self, shape: tuple[int, ...]) -> Any:
        """State of ``shape`` independent elements before the first sample.

        Examples
        --------
        >>> from eha_lti.describing import PlayOperator
        >>> PlayOperator(0.01).initial_state((3,)).tolist()  # one θp per element
        [0.0, 0.0, 0.0]
        """
        ...

    def step(self, u: npt.NDArray[np.float64], state: Any) -> tuple[npt.ArrayLike, Any]:
        """Output for input samples `u` (shape ``shape``) and the updated state.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import PlayOperator
        >>> op = PlayOperator(0.01)
        >>> y, state = op.step(np.array([0.005, 0.02, -0.04]), op.initial_state((3,)))
        >>> y.tolist(), state.tolist()
        ([0.0, 0.01, -0.03], [0.0, 0.01, -0.03])
        """
        ...


def numerical_df(
    nonlinearity: Callable[[npt.NDArray[np.float64]], npt.ArrayLike] | StatefulNonlinearity,
    amplitudes: npt.ArrayLike,
    n_points: int = 256,
    warmup_periods: int = 1,
    compiled: bool = True,
) -> ComplexResult:
    """Describing function by first-harmonic projection, vectorised over amplitudes.

    Parameters
    ----------
    nonlinearity : callable or StatefulNonlinearity
        Either a static, vectorised function ``f(u) -> y`` (numpy in, same-shape numpy
        out), or a stateful element with methods ``initial_state(shape)`` and
        ``step(u, state) -> (y, new_state)`` working on flat arrays of shape
        ``(amplitudes.size,)``, one element per amplitude (e.g. :class:`PlayOperator`,
        :class:`BacklashNonlinearity`).
        Objects with both methods are treated as stateful.  A scalar stateful callable
        (``_isstatic()`` False, no ``step``), such as python-control's backlash, is
        refused: it cannot be evaluated on an array of amplitudes at once.
    amplitudes : array_like
        Input amplitudes A [unit of the input u]; any shape, every entry finite and > 0.
    n_points : int, optional
        Samples per period, >= 4 (default 256).  Multiples of 4 keep the samples
        symmetric about the quarter periods.
    warmup_periods : int, optional
        Full periods run before the analysed one, for stateful elements only (ignored
        for static ones), >= 0 (default 1).  One period is enough for a play operator:
        it is periodic once the input has passed one maximum and one minimum.
    compiled : bool, optional
        Use the element's compiled ``harmonic_sums`` where it has one (default); ``False``
        runs the generic ``initial_state``/``step`` loop (the same samples, for checks).

    Returns
    -------
    numpy.complex128 or numpy.ndarray
        N(A) = (b1 + j a1) / A [unit of y / unit of u], the same shape as `amplitudes`.

    Raises
    ------
    UserInputError
        If `amplitudes` is empty, non-finite or <= 0, `n_points` < 4 or
        `warmup_periods` < 0, or the output of `nonlinearity` has the wrong shape.
    TypeError
        If `nonlinearity` is neither callable nor stateful with ``initial_state`` and
        ``step``, or is a scalar stateful callable.

    Notes
    -----
    The input is ``u = A sin θ`` at the midpoints ``θ_j = 2π (j + 1/2) / n``,
    ``j = 0 … n-1`` (the samples are offset by half a step, so no sample falls on a zero
    crossing ``θ = 0, π``, where a relay switches).  Stateful elements are stepped
    through ``warmup_periods`` full periods, then the next period is projected:

    .. math::

        b_1 = \\frac{2}{n}\\sum_j y_j \\sin\\theta_j, \\quad
        a_1 = \\frac{2}{n}\\sum_j y_j \\cos\\theta_j, \\quad
        N = \\frac{b_1 + j a_1}{A}.

    This is the rectangle (equivalently trapezoidal) rule on a periodic integrand, so
    the accuracy depends on the smoothness of ``y(θ)``:

    - smooth ``f``: exact to rounding for polynomials of degree < n - 1, spectral
      (exponential) convergence otherwise;
    - kinks (saturation, dead zone, play operator): error O(1/n²).  For the play
      operator the half-step offset also misses the input's peak (sampled maximum
      ``A cos(π/n)``), which costs ``|ΔN| ≈ 2π/n²`` just above the dead zone, where
      ``Im N`` is steepest.  Measured against :func:`backlash_df` over
      ``1.001 b <= A <= 1e4 b``: max ``|ΔN|`` = 9.6e-5 at n = 256, 3.7e-7 at n = 4096
      (sampling at ``θ_j = 2πj/n`` instead would give 3.0e-5 and 1.2e-7);
    - jumps (relays): O(1/n) in general, when a jump falls at an arbitrary phase; for an
      odd relay switching at the zero crossings, the half-step offset puts each jump
      exactly between two samples and the error is ``(π/n)/sin(π/n) - 1 ≈ π²/(6n²)``
      relative (2.5e-5 at n = 256, 1e-7 at n = 4096), with no spurious imaginary part.
      (Sampling on the zero crossing, as python-control does, evaluates ``sign`` at
      ``sin(π) ≈ 1.2e-16 > 0`` and gives a spurious ``Im N = 2T/(nA)``.)

    The only Python loop is over the time samples of a stateful element
    (``n · (warmup_periods + 1)`` steps); static elements are evaluated in one call on
    an ``(amplitudes.size, n)`` array.  An element with the optional ``harmonic_sums``
    method (see :class:`StatefulNonlinearity`; :class:`PlayOperator`,
    :class:`BacklashNonlinearity`) computes the projection sums itself, compiled: the same
    samples and result (to rounding of the sums, about 1e-16), without the Python loop
    (``python benchmarks/run.py``, case 2).  Unlike python-control's
    :func:`control.describing_function`, every amplitude has its own state, warmed up
    from ``initial_state``, so the result does not depend on the order of the amplitudes.


    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti.describing import PlayOperator, backlash_df, numerical_df
    >>> A = np.array([0.015, 0.05, 0.5])
    >>> N = numerical_df(PlayOperator(0.01), A, n_points=4096)
    >>> bool(np.allclose(N, backlash_df(A, 0.01), rtol=0, atol=1e-6))
    True
    """
    A = check_real_array("amplitudes", amplitudes, unit="unit of the input", positive=True)
    n = check_int("n_points", n_points, 4)
    warmup = check_int("warmup_periods", warmup_periods, 0)
    flat = A.reshape(-1)
    theta = _TWO_PI * (np.arange(n) + 0.5) / n  # midpoints: no sample on a zero crossing
    sin_theta, cos_theta = np.sin(theta), np.cos(theta)

    stateful = hasattr(nonlinearity, "initial_state") and hasattr(nonlinearity, "step")
    hook = (getattr(nonlinearity, "harmonic_sums", None)
            if stateful and check_bool("compiled", compiled) else None)
    sums = hook(flat, sin_theta, cos_theta, warmup) if callable(hook) else NotImplemented
    if sums is not NotImplemented:  # compiled fast path of the element (same samples)
        s_sum, c_sum = sums
        b1 = (2.0 / n) * _shaped(s_sum, flat.shape)
        a1 = (2.0 / n) * _shaped(c_sum, flat.shape)
        return _out(((b1 + 1j * a1) / flat).reshape(A.shape))
    if stateful:
        y = np.empty((flat.size, n))
        state = cast(StatefulNonlinearity, nonlinearity).initial_state(flat.shape)
        for period in range(warmup + 1):
            for j in range(n):  # the only loop: over time samples, never over amplitudes
                y_j, state = cast(StatefulNonlinearity, nonlinearity).step(
                    flat * sin_theta[j], state)
                if period == warmup:
                    y[:, j] = _shaped(y_j, flat.shape)
    else:
        if not callable(nonlinearity):
            raise TypeError(
                "nonlinearity must be a vectorised callable f(u) -> y or have "
                f"initial_state(shape) and step(u, state) methods; got {nonlinearity!r}"
            )
        is_static = getattr(nonlinearity, "_isstatic", None)
        if is_static is not None and not is_static():
            raise TypeError(
                "nonlinearity is stateful (_isstatic() is False) but has no vectorised "
                "initial_state/step methods; use e.g. PlayOperator or BacklashNonlinearity"
            )
        u = flat[:, None] * sin_theta[None, :]
        y = _shaped(nonlinearity(u), u.shape)

    b1 = (2.0 / n) * (y @ sin_theta)
    a1 = (2.0 / n) * (y @ cos_theta)
    return _out(((b1 + 1j * a1) / flat).reshape(A.shape))


def _shaped(y: Any, shape: tuple[int, ...]) -> npt.NDArray[np.float64]:
    """Output of a nonlinearity as a real float array of ``shape``, else ValueError."""
    arr = check_real_array("the output of nonlinearity", y, nonempty=False)
    try:
        return np.broadcast_to(arr, shape)
    except ValueError as err:
        raise UserInputError(
            f"the output of nonlinearity must have the shape of its input {shape}; got {arr.shape}"
        ) from err


def _play_harmonic_sums(amplitudes: Any, sin_theta: Any, cos_theta: Any, b: float, k: float,
                        warmup_periods: int) -> tuple[np.ndarray, np.ndarray]:
    """The compiled play-operator sums (numba is imported on the first call only)."""
    from . import _df_kernel

    return cast(tuple[np.ndarray, np.ndarray], _df_kernel.play_harmonics(
        np.ascontiguousarray(amplitudes, dtype=np.float64).reshape(-1),
        np.ascontiguousarray(sin_theta, dtype=np.float64),
        np.ascontiguousarray(cos_theta, dtype=np.float64),
        float(b), float(k), check_int("warmup_periods", warmup_periods, 0)))


class PlayOperator:
    """Backlash of half-width `b` as a vectorised play operator (stateful).

    The output θp follows the input θm only when in contact:
    ``θp[k] = clip(θp[k-1], θm[k] - b, θm[k] + b)``, so ``|θm - θp| <= b`` always.
    Implements the :class:`StatefulNonlinearity` protocol of :func:`numerical_df`;
    ``numerical_df(PlayOperator(b), A)`` reproduces :func:`backlash_df` ``(A, b)``.

    Parameters
    ----------
    b : float
        Backlash half-width [rad] (total free play ``2 b``: module docstring), finite and
        >= 0.

    Notes
    -----
    The initial state is θp = 0 (the play centred on θm = 0).  This is a discrete-time
    element driven sample by sample; it is not for use inside an ODE right-hand side,
    where the backlash must be a state of the model (see ``STYLE.md``, known traps).


    Examples
    --------
    >>> from eha_lti.describing import PlayOperator, backlash_df, numerical_df
    >>> op = PlayOperator(0.01)
    >>> op
    PlayOperator(b=0.01)
    >>> N = numerical_df(op, 0.05, n_points=4096)
    >>> bool(abs(N - backlash_df(0.05, 0.01)) < 1e-6)
    True
    """

    def __init__(self, b: float) -> None:
        self.b = check_number("b", b, low=0.0, unit="rad")

    def __repr__(self) -> str:
        return f"PlayOperator(b={self.b!r})"

    def initial_state(self, shape: tuple[int, ...]) -> npt.NDArray[np.float64]:
        """Pump angle θp = 0 [rad] for every element.

        Examples
        --------
        >>> from eha_lti.describing import PlayOperator
        >>> PlayOperator(0.01).initial_state((2, 2)).shape
        (2, 2)
        """
        return np.zeros(shape)

    def step(
        self, u: npt.NDArray[np.float64], state: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Advance one sample: input θm = `u` [rad]; returns (θp, new state θp) [rad].

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import PlayOperator
        >>> op = PlayOperator(0.01)
        >>> state = op.initial_state((1,))
        >>> for theta_m in (0.005, 0.02, 0.015, -0.01):  # θp moves only in contact
        ...     theta_p, state = op.step(np.array([theta_m]), state)
        ...     print(float(theta_p[0]))
        0.0
        0.01
        0.01
        0.0
        """
        theta_p = np.clip(state, u - self.b, u + self.b)
        return theta_p, theta_p

    def harmonic_sums(
        self, amplitudes: npt.NDArray[np.float64], sin_theta: npt.NDArray[np.float64],
        cos_theta: npt.NDArray[np.float64], warmup_periods: int,
    ) -> Any:
        """Fast path of :func:`numerical_df` (see :class:`StatefulNonlinearity`), compiled.

        Returns ``(S, C)``, the sums of ``θp_j sin θ_j`` and ``θp_j cos θ_j`` over the
        analysed period for each amplitude, exactly the play of :meth:`step` from
        :meth:`initial_state`; ``NotImplemented`` in a subclass that overrides either.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import PlayOperator
        >>> theta = 2 * np.pi * (np.arange(8) + 0.5) / 8
        >>> S, C = PlayOperator(0.01).harmonic_sums(np.array([0.005, 0.5]), np.sin(theta),
        ...                                         np.cos(theta), 1)
        >>> float(S[0]), bool(S[1] > 0), bool(C[1] < 0)  # dead zone; lag of the play
        (0.0, True, True)
        """
        if (type(self).step is not PlayOperator.step
                or type(self).initial_state is not PlayOperator.initial_state):
            return NotImplemented
        return _play_harmonic_sums(amplitudes, sin_theta, cos_theta, self.b, 1.0,
                                   warmup_periods)


# --------------------------------------------------------------------------------------
# python-control nonlinearity classes
# --------------------------------------------------------------------------------------
class BacklashNonlinearity(control.DescribingFunctionNonlinearity):
    """Backlash of half-width `b` and slope `k` for python-control's DF tools.

    Calling the object with a scalar θm advances a play operator (stateful, like
    python-control's own backlash) and returns ``k θp``; :meth:`describing_function` is
    :func:`backlash_df`.  It also has the vectorised ``initial_state``/``step`` methods
    of :class:`PlayOperator`, so :func:`numerical_df` accepts it.

    Parameters
    ----------
    b : float
        Backlash half-width [rad] (total free play ``2 b``: module docstring), finite and
        >= 0.
    k : float, optional
        Slope in contact [-].  Finite and > 0.

    Attributes
    ----------
    theta_p : float
        Current play-operator position [rad] (state of ``__call__``); see :meth:`reset`.

    Notes
    -----
    Works with ``control.describing_function(obj, A)`` and
    ``control.describing_function_response(H, obj, A, omega)``.  The latter computes
    ``-1/N(A)`` and fails when the amplitude grid reaches the dead zone ``A <= b``
    (N = 0): numpy warns "divide by zero" (an error under ``filterwarnings = error``);
    with warnings ignored, ``-1/N`` is ``-inf + nan j`` and the returned intersections
    then come out as ``(nan, nan)`` pairs; refining one calls :meth:`describing_function`
    with ``A = nan``, which raises ValueError (python-control's own
    ``friction_backlash_nonlinearity`` returns the NaN pairs silently instead).  Use
    amplitudes ``A > b`` only.  This is python-control's behaviour (0.10.2) and is not
    patched here.  Also, python-control
    warms a stateful element up only at ``min(A)`` and carries the state from one
    amplitude to the next when ``try_method=False``.  Never place the object inside
    ``control.nlsys``/``interconnect`` (its state would be corrupted by repeated
    evaluations).


    Examples
    --------
    >>> import control
    >>> from eha_lti.describing import BacklashNonlinearity, backlash_df
    >>> backlash = BacklashNonlinearity(0.01)
    >>> backlash
    BacklashNonlinearity(b=0.01, k=1.0)
    >>> complex(control.describing_function(backlash, 0.05)) == complex(backlash_df(0.05, 0.01))
    True
    """

    def __init__(self, b: float, k: float = 1.0) -> None:
        super().__init__()
        self.b = check_number("b", b, low=0.0, unit="rad")
        self.k = check_number("k", k, low=0.0, low_open=True)
        self._play = PlayOperator(self.b)
        self.theta_p = 0.0

    def __repr__(self) -> str:
        return f"BacklashNonlinearity(b={self.b!r}, k={self.k!r})"

    def reset(self) -> None:
        """Re-centre the play: θp = 0 [rad].

        Examples
        --------
        >>> from eha_lti.describing import BacklashNonlinearity
        >>> backlash = BacklashNonlinearity(0.01)
        >>> backlash(0.02), backlash.theta_p
        (0.01, 0.01)
        >>> backlash.reset()
        >>> backlash.theta_p
        0.0
        """
        self.theta_p = 0.0

    def __call__(self, x: float) -> float:
        """Advance with the scalar input θm = `x` [rad]; return ``k θp`` [rad].

        Examples
        --------
        >>> from eha_lti.describing import BacklashNonlinearity
        >>> backlash = BacklashNonlinearity(0.01, k=2.0)
        >>> [backlash(theta_m) for theta_m in (0.005, 0.02, 0.015, -0.01)]
        [0.0, 0.02, 0.02, 0.0]
        """
        x_ = np.asarray(x, dtype=float)
        if x_.size != 1:
            raise UserInputError(f"x must be a scalar input [rad]; got shape {x_.shape}")
        x_f = x_.item()
        self.theta_p = min(max(self.theta_p, x_f - self.b), x_f + self.b)
        return self.k * self.theta_p

    def _isstatic(self) -> bool:
        return False

    def initial_state(self, shape: tuple[int, ...]) -> npt.NDArray[np.float64]:
        """θp = 0 [rad] for every element (vectorised protocol of :func:`numerical_df`).

        Examples
        --------
        >>> from eha_lti.describing import BacklashNonlinearity
        >>> BacklashNonlinearity(0.01).initial_state((2,)).tolist()
        [0.0, 0.0]
        """
        return self._play.initial_state(shape)

    def step(
        self, u: npt.NDArray[np.float64], state: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Vectorised step: returns (``k θp`` [rad], new θp [rad]); no instance state.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import BacklashNonlinearity
        >>> backlash = BacklashNonlinearity(0.01, k=2.0)
        >>> y, theta_p = backlash.step(np.array([0.02, -0.005]), backlash.initial_state((2,)))
        >>> y.tolist(), theta_p.tolist(), backlash.theta_p
        ([0.02, 0.0], [0.01, 0.0], 0.0)
        """
        theta_p, _ = self._play.step(u, state)
        return self.k * theta_p, theta_p

    def harmonic_sums(
        self, amplitudes: npt.NDArray[np.float64], sin_theta: npt.NDArray[np.float64],
        cos_theta: npt.NDArray[np.float64], warmup_periods: int,
    ) -> Any:
        """Fast path of :func:`numerical_df`: sums of ``k θp_j sin θ_j``, ``k θp_j cos θ_j``.

        As :meth:`PlayOperator.harmonic_sums`, with the slope `k`; ``NotImplemented`` in a
        subclass that overrides :meth:`step` or :meth:`initial_state`.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import BacklashNonlinearity, PlayOperator
        >>> theta = 2 * np.pi * (np.arange(8) + 0.5) / 8
        >>> A, s, c = np.array([0.05]), np.sin(theta), np.cos(theta)
        >>> S2, _ = BacklashNonlinearity(0.01, k=2.0).harmonic_sums(A, s, c, 1)
        >>> S1, _ = PlayOperator(0.01).harmonic_sums(A, s, c, 1)
        >>> bool(S2[0] == 2 * S1[0])
        True
        """
        if (type(self).step is not BacklashNonlinearity.step
                or type(self).initial_state is not BacklashNonlinearity.initial_state):
            return NotImplemented
        return _play_harmonic_sums(amplitudes, sin_theta, cos_theta, self._play.b, self.k,
                                   warmup_periods)

    def describing_function(self, A: npt.ArrayLike) -> ComplexResult:
        """:func:`backlash_df` ``(A, b, k)``: amplitude `A` [rad] > 0, scalar or array.

        Examples
        --------
        >>> from eha_lti.describing import BacklashNonlinearity
        >>> N = BacklashNonlinearity(0.01).describing_function([0.005, 0.05])
        >>> complex(N[0]), round(float(N[1].real), 4), round(float(N[1].imag), 4)
        (0j, 0.8576, -0.2037)
        """
        return _backlash_df(A, self.b, self.k, "A")


class CoulombNonlinearity(control.DescribingFunctionNonlinearity):
    """Coulomb (relay) torque ``T sign(ω)`` for python-control's DF tools (static).

    Parameters
    ----------
    T : float
        Coulomb torque [N·m], e.g. the motor dead-band torque TDB of Eq. (16) of [1].
        Finite and >= 0.

    Notes
    -----
    ``__call__`` is vectorised (``T sign(ω)``, 0 at ω = 0); :meth:`describing_function`
    is :func:`coulomb_df`, ``4T/(πA)``.


    Examples
    --------
    >>> import math
    >>> import control
    >>> from eha_lti.describing import CoulombNonlinearity
    >>> relay = CoulombNonlinearity(0.001)
    >>> relay
    CoulombNonlinearity(T=0.001)
    >>> N = complex(control.describing_function(relay, 2.0))
    >>> math.isclose(N.real, 4 * 0.001 / (math.pi * 2.0)), N.imag
    (True, 0.0)
    """

    def __init__(self, T: float) -> None:
        super().__init__()
        self.T = check_number("T", T, low=0.0, unit="N·m")

    def __repr__(self) -> str:
        return f"CoulombNonlinearity(T={self.T!r})"

    def __call__(self, x: npt.ArrayLike) -> Any:
        """Torque ``T sign(ω)`` [N·m] at the speed ω = `x` [rad/s].

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import CoulombNonlinearity
        >>> CoulombNonlinearity(0.001)(np.array([-2.0, 0.0, 3.0])).tolist()
        [-0.001, 0.0, 0.001]
        """
        return self.T * np.sign(x)  # Eq. (16): TDB sign(omega_m)

    def _isstatic(self) -> bool:
        return True

    def describing_function(self, A: npt.ArrayLike) -> RealResult:
        """:func:`coulomb_df` ``(A, T)`` [N·m·s/rad]: `A` [rad/s] > 0, scalar or array.

        Examples
        --------
        >>> import math
        >>> from eha_lti.describing import CoulombNonlinearity
        >>> float(CoulombNonlinearity(math.pi).describing_function(2.0))  # 4 T/(π A)
        2.0
        """
        return _coulomb_df(A, self.T, "A")


class ChinniahFriction(control.DescribingFunctionNonlinearity):
    """Chinniah load friction, Eqs. (1)-(3) of [1], for python-control's DF tools (static).

    ``F(v) = sign(v)(a1 v² + a3) + a2 v`` [N] at the load speed v [m/s].

    Parameters
    ----------
    a1 : float
        Quadratic coefficient [N·s²/m²] (``EHAParameters.a1``, 2.1e4 in [1]).
    a2 : float
        Linear coefficient [N·s/m] (``EHAParameters.a2``, -1450 in [1]).
    a3 : float
        Static friction [N] (``EHAParameters.a3``, 46 in [1]).

    Notes
    -----
    ``__call__`` is vectorised and gives 0 at v = 0 (no stick model: that belongs to
    the time-domain simulation); :meth:`describing_function` is :func:`chinniah_df`.


    Examples
    --------
    >>> import control
    >>> from eha_lti.describing import ChinniahFriction
    >>> friction = ChinniahFriction(2.1e4, -1450.0, 46.0)
    >>> friction
    ChinniahFriction(a1=21000.0, a2=-1450.0, a3=46.0)
    >>> round(complex(control.describing_function(friction, 0.1)).real, 2)
    918.23
    """

    def __init__(self, a1: float, a2: float, a3: float) -> None:
        super().__init__()
        self.a1 = check_number("a1", a1, unit="N·s²/m²")
        self.a2 = check_number("a2", a2, unit="N·s/m")
        self.a3 = check_number("a3", a3, unit="N")

    def __repr__(self) -> str:
        return f"ChinniahFriction(a1={self.a1!r}, a2={self.a2!r}, a3={self.a3!r})"

    def __call__(self, v: npt.ArrayLike) -> Any:
        """Friction force [N] at the load speed `v` [m/s].

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.describing import ChinniahFriction
        >>> friction = ChinniahFriction(2.1e4, -1450.0, 46.0)
        >>> [round(float(f), 6) for f in friction(np.array([-0.01, 0.0, 0.01]))]
        [-33.6, 0.0, 33.6]
        """
        v_ = np.asarray(v, dtype=float)
        return np.sign(v_) * (self.a1 * v_**2 + self.a3) + self.a2 * v_  # Eqs. (1)-(3)

    def _isstatic(self) -> bool:
        return True

    def describing_function(self, A: npt.ArrayLike) -> RealResult:
        """:func:`chinniah_df` ``(A, a1, a2, a3)`` [N·s/m]: `A` [m/s] > 0, scalar or array.

        Examples
        --------
        >>> from eha_lti.describing import ChinniahFriction
        >>> friction = ChinniahFriction(2.1e4, -1450.0, 46.0)
        >>> friction.describing_function([0.05, 0.1]).round(2).tolist()
        [612.65, 918.23]
        """
        return _chinniah_df(A, self.a1, self.a2, self.a3, "A")
