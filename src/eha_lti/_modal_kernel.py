"""Numba kernels of the modal sums: a study point's frequency responses, compiled.

:class:`eha_lti._modal.ModalLoops` built with ``compiled=True`` (a parameter study's route:
:func:`eha_lti.stability.cut_margins` and :func:`eha_lti.limit_cycles.limit_cycles` with
``compiled=True``) evaluates here what the numpy route does in array expressions: the
partial-fraction sums on the crossing search's grids (:func:`log_grid_response`,
:func:`grid_response`) and at single frequencies with their ω-derivatives
(:func:`point_sums`), each with the rounding bound's two sums and its test; the LU solves
where the bound fails (:func:`resolvent_sums`: LAPACK's ``gesv``, as numpy's); and the
crossings' Halley/Newton iterations of :func:`eha_lti.stability._crossings_of`, root by
root (:func:`crossing_roots`).  The choice of form, the grids, the brackets and everything
around them stay in :mod:`eha_lti._modal` and :mod:`eha_lti.stability`, shared by both
routes.  The routes agree to the rounding of the sums (``tests/test_modal.py``), not bit
for bit: the order of the additions differs.

Imported on first use only, so that ``eha-lti margins`` and importing
:mod:`eha_lti.stability` do not load numba.  numba compiles the kernels once per install
(15.6-21.0 s on the project's 2-core machine, most of it ``numpy.linalg.solve``) and loads them
from its cache after that (:mod:`eha_lti._numba_cache`).  Private to the package; nothing
here validates its input.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba_cache import cache_enabled

_CACHE = cache_enabled()  # before numba is imported: a writable cache folder, or none

from numba import njit  # noqa: E402

__all__ = ["crossing_roots", "grid_response", "log_grid_response", "point_sums",
           "resolvent_sums"]

_jit = njit(cache=_CACHE, error_model="numpy")


@_jit
def grid_response(w, poles, plain, deflated, m, switch, d, c_terms, c_slopes, rtol, h, bad):
    """``L(jω)`` of one loop at the frequencies ``w`` [rad/s], and where its rounding bound
    fails.

    ``L = D + Σ ρ_i/(jω - λ_i)`` with ``ρ = plain`` below ``switch`` and ``L = D + (jω)^-m
    Σ ρ_i/(jω - λ_i)`` with ``ρ = deflated`` from it.  In real arithmetic, ``1/(jω - λ) =
    (-a - jy)/(a² + y²)`` with ``λ = a + jb`` and ``y = ω - b``; poles outside, frequencies
    inside (the inner loop is vectorised).  Fills ``h`` with ``L`` and ``bad`` with where
    ``c_terms Σ|ρ_i|/|jω - λ_i| + c_slopes Σ|ρ_i|/|jω - λ_i|²`` (each times ``ω^-m`` in
    the deflated form) exceeds ``rtol |L|``: the test of
    :meth:`eha_lti._modal.ModalLoops._unreliable`, with ``c_terms = eps (1 + κ)`` and
    ``c_slopes = eps κ ‖A‖``.  Returns the number of such frequencies.
    """
    n, N = poles.size, w.size
    re, im = np.zeros(N), np.zeros(N)
    terms, slopes = np.zeros(N), np.zeros(N)
    high = np.empty(N, np.bool_)
    for j in range(N):
        high[j] = w[j] >= switch
    for i in range(n):
        ai, bi = poles[i].real, poles[i].imag
        a2 = ai * ai
        pr, pi, pa = plain[i].real, plain[i].imag, abs(plain[i])
        dr, di, da = deflated[i].real, deflated[i].imag, abs(deflated[i])
        for j in range(N):
            hj = high[j]
            rr = dr if hj else pr
            ri = di if hj else pi
            ar = da if hj else pa
            y = w[j] - bi
            inv = 1.0 / (y * y + a2)
            re[j] += (ri * y - rr * ai) * inv
            im[j] += (-rr * y - ri * ai) * inv
            terms[j] += ar * math.sqrt(inv)
            slopes[j] += ar * inv
    unit = (-1j) ** m
    count = 0
    for j in range(N):
        v = complex(re[j], im[j])
        t, sl = terms[j], slopes[j]
        if high[j] and m:  # s^-m = (-j)^m ω^-m
            p = w[j] ** -float(m)
            v = v * (unit * p)
            t *= p
            sl *= p
        v += d
        h[j] = v
        fails = not (c_terms * t + c_slopes * sl <= rtol * abs(v))
        bad[j] = fails
        count += fails
    return count


@_jit
def log_grid_response(starts, stops, sizes, poles, plain, deflated, m, switch, d, c_terms,
                      c_slopes, rtol, lw, h, bad):
    """:func:`grid_response` of each loop ``k`` on its grid ``log ω = starts[k] … stops[k]``
    in ``sizes[k]`` points (``numpy.linspace``'s numbers: ``start + j·step``, the last
    ``stop``), the grids concatenated in ``lw``, ``h`` and ``bad``; the loops' arrays
    stacked ``(K, n)``, their scalars ``(K,)``.  Returns the number of frequencies whose
    bound fails."""
    count = 0
    o = 0
    for k in range(sizes.size):
        size = sizes[k]
        step = (stops[k] - starts[k]) / (size - 1)
        for j in range(size):
            lw[o + j] = j * step + starts[k]
        lw[o + size - 1] = stops[k]
        w = np.exp(lw[o:o + size])
        count += grid_response(w, poles[k], plain[k], deflated[k], m[k], switch[k], d[k],
                               c_terms[k], c_slopes[k], rtol, h[o:o + size], bad[o:o + size])
        o += size
    return count


@_jit
def _reciprocal(z):
    """``1/z`` in real arithmetic: NaN parts at ``z = 0`` (numpy: inf and NaN; numba's
    complex division raises there), so that a zero ``L`` fails a test instead of a point."""
    inv = 1.0 / (z.real * z.real + z.imag * z.imag)
    return complex(z.real * inv, -z.imag * inv)


@_jit
def _modal_at(om, k, poles, residues, deflated, m, switch):
    """``(L - D, dL/dω, d²L/dω², Σ|ρ_i/(s - λ_i)|, Σ|ρ_i|/|s - λ_i|²)`` of loop ``k`` at
    ``s = jω`` (the bound's sums times ``|s|^-m`` in the deflated form)."""
    s = 1j * om
    high = om >= switch[k]
    S0 = 0j
    S1 = 0j
    S2 = 0j
    terms = 0.0
    slopes = 0.0
    for i in range(poles.shape[1]):
        q = _reciprocal(s - poles[k, i])
        rq = (deflated[k, i] if high else residues[k, i]) * q
        rqq = rq * q
        S0 += rq
        S1 -= rqq  # d/ds
        S2 += 2.0 * rqq * q
        t = abs(rq)
        terms += t
        slopes += t * abs(q)
    mk = m[k] if high else 0
    if mk:  # L - D = s^-m S(s): its derivatives in s, then d/dω = j d/ds
        p = (-1j) ** mk * om ** -float(mk)
        inv_s = _reciprocal(s)
        L1 = p * (S1 - mk * S0 * inv_s)
        L2 = p * (S2 - 2 * mk * S1 * inv_s + mk * (mk + 1) * S0 * (inv_s * inv_s))
        S0 = p * S0
        ap = abs(p)
        terms *= ap
        slopes *= ap
    else:
        L1, L2 = S1, S2
    return S0, 1j * L1, -L2, terms, slopes


@_jit
def point_sums(w, owner, poles, residues, deflated, m, switch, out, bounds):
    """``L - D`` and its first two ω-derivatives at the frequencies ``w`` [rad/s], loop
    ``owner[j]`` at ``w[j]``, with the two sums of the rounding bound.

    ``poles``, ``residues`` and ``deflated`` are ``(K, n)``: the deflated form ``s^-m Σ
    r_i λ_i^m/(s - λ_i)`` where ``w >= switch[k]``.  Fills ``out`` ``(3, w.size)`` (complex)
    with ``L - D``, ``dL/dω`` and ``d²L/dω²``, and ``bounds`` ``(2, w.size)`` with
    ``Σ|ρ_i/(s - λ_i)|`` and ``Σ|ρ_i|/|s - λ_i|²``, each times ``|s|^-m``: the numbers of
    :meth:`eha_lti._modal.ModalLoops.derivatives` before the bound's test.
    """
    for j in range(w.size):
        out[0, j], out[1, j], out[2, j], bounds[0, j], bounds[1, j] = _modal_at(
            w[j], owner[j], poles, residues, deflated, m, switch)


@_jit
def _lu_powers(minus_A, b, c, om, M, x, out):
    """``out[t - 1] = c·R^t·b`` for ``t = 1 … out.size``, ``R = (jωI - A)⁻¹``
    (``minus_A = -A``, complex), by LAPACK's ``gesv`` (``numpy.linalg.solve`` in numba: the
    LU factorisation with partial pivoting of the numpy route, one solve per power);
    ``M`` and ``x`` are work arrays.  A hand-written elimination without fused
    multiply-adds compiles faster but misses LAPACK's accuracy by up to 15x at single
    frequencies where ``jωI - A`` is nearly singular (the MIL inner cut's lowest, against
    40 digits): within the conditioning, but not as accurate as the numpy route."""
    n = minus_A.shape[0]
    for r in range(n):
        for q in range(n):
            M[r, q] = minus_A[r, q]
        M[r, r] += 1j * om
    for q in range(n):
        x[q] = b[q]
    for t in range(out.size):
        x[:] = np.linalg.solve(M, x)
        acc = 0j
        for q in range(n):
            acc += x[q] * c[q]
        out[t] = acc


@_jit
def resolvent_sums(minus_A, b, c, w, out):
    """``c·R^t·b`` for ``t = 1 … out.shape[0]`` with ``R = (jωI - A)⁻¹`` at each frequency
    ``w[j]`` [rad/s] (``minus_A = -A``, complex), by :func:`_lu_powers`; fills
    ``out[t - 1, j]``."""
    n = minus_A.shape[0]
    M = np.empty((n, n), np.complex128)
    x = np.empty(n, np.complex128)
    col = np.empty(out.shape[0], np.complex128)
    for j in range(w.size):
        _lu_powers(minus_A, b, c, w[j], M, x, col)
        for t in range(out.shape[0]):
            out[t, j] = col[t]


@_jit
def crossing_roots(kind, owner, lo, hi, x, f_lo, tol, flat, poles, residues, deflated, m,
                   switch, d, c_terms, c_slopes, rtol, minus_A, b, c, max_iter, last):
    """The roots of the crossing functions in ``log ω``: :func:`eha_lti.stability._newton`
    on the ``fun`` of :func:`eha_lti.stability._crossings_of`, root by root, compiled.

    ``kind`` 0: ``log|L|`` (a gain crossing), 1: ``sin ∠L`` (a phase crossing), 2:
    ``d|1 + L|²/d log ω`` (the stability margin, Newton's step; 0 and 1 Halley's), of loop
    ``owner``.  ``L`` and its derivatives by :func:`_modal_at`, by :func:`_lu_powers`
    where ``c_terms[k] Σ|ρ/(s - λ)| + c_slopes[k] Σ|ρ|/|s - λ|²`` exceeds ``rtol |L|`` (the
    test of :meth:`eha_lti._modal.ModalLoops._unreliable`).  Brackets ``[lo, hi]``, start
    ``x``, ``f``'s sign at ``lo`` and the tolerances as :func:`~eha_lti.stability._newton`,
    whose steps and stopping rules these are.  Fills ``last`` ``(4, roots)`` with ``x``,
    ``L``, ``dL/dx`` and ``d²L/dx²`` of each root's last evaluation; returns the roots.
    """
    n = minus_A.shape[1]
    M = np.empty((n, n), np.complex128)
    work = np.empty(n, np.complex128)
    lu = np.empty(3, np.complex128)
    out = x.copy()
    for j in range(x.size):
        k = owner[j]
        xj, lo_j, hi_j = x[j], lo[j], hi[j]
        quad = min(math.sqrt(tol[j]), 1e-7)
        first = min(tol[j], 1e-10)
        prev = np.inf
        for _ in range(max_iter):
            om = math.exp(xj)
            L, dL, d2L, terms, slopes = _modal_at(om, k, poles, residues, deflated, m, switch)
            L += d[k]
            if not c_terms[k] * terms + c_slopes[k] * slopes <= rtol * abs(L):
                _lu_powers(minus_A[k], b[k], c[k], om, M, work, lu)
                L, dL, d2L = lu[0] + d[k], -1j * lu[1], -2.0 * lu[2]
            Lx = om * dL  # dL/d log ω
            Lxx = Lx + om * om * d2L
            last[0, j], last[1, j], last[2, j], last[3, j] = xj, L, Lx, Lxx
            absL = abs(L)
            inv_L = _reciprocal(L)
            u = Lx * inv_L  # d log L / d log ω
            du = Lxx * inv_L - u * u  # d²log L/d(log ω)²
            if kind[j] == 0:
                f, fp, fpp = math.log(absL), u.real, du.real
            elif kind[j] == 1:
                sin, cos = L.imag / absL, L.real / absL
                f, fp = sin, cos * u.imag
                fpp = cos * du.imag - sin * u.imag * u.imag
            else:
                z = 1.0 + L
                f = 2.0 * (z.conjugate() * Lx).real  # d|1 + L|²/d log ω
                if abs(f) <= 1e-14 * (z.real * z.real + z.imag * z.imag):  # flat
                    f = 0.0
                fp = 2.0 * (abs(Lx) ** 2 + (z.conjugate() * Lxx).real)
                fpp = np.nan
            sign = 1.0 if f > 0 else -1.0 if f < 0 else 0.0 if f == 0 else np.nan
            if sign == f_lo[j]:
                lo_j = xj
            else:
                hi_j = xj
            newton = f / fp
            halley = newton / (1.0 - 0.5 * newton * fpp / fp)
            cubic = np.isfinite(halley)
            step = 0.0 if f == 0 else halley if cubic else newton
            size = max(1.0, abs(xj))
            a_step = abs(step)
            done = (a_step <= first * size) or (hi_j - lo_j <= tol[j] * size) or (
                a_step <= quad * size and (cubic or flat[j] or a_step <= 1e-3 * prev))
            xn = xj - step
            if xn < lo_j:
                xn = lo_j
            elif xn > hi_j:
                xn = hi_j
            bad = not done and (not np.isfinite(xn) or xn == lo_j or xn == hi_j)
            xj = 0.5 * (lo_j + hi_j) if bad else xn
            prev = np.inf if bad else a_step
            if done:
                break
        out[j] = xj
    return out
