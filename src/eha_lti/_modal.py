"""Frequency responses of SISO loops from one reduction per loop: their modal form.

``L(s) = D + C (sI - A)⁻¹ B`` is reduced once: ``A`` is balanced (a diagonal similarity by
powers of 2, exact in floating point), diagonalised (``numpy.linalg.eig``) and written as
``L(s) = D + Σ r_i/(s - λ_i)``, with residues ``r_i = (C V)_i (V⁻¹ B)_i``.  Each frequency
then costs ``n`` complex divisions, and the derivatives in ω come in closed form, so that
the crossings of ``L(jω)`` are refined by Newton's method on the same cheap evaluation.
Several loops of one order (the cuts of a configuration) are reduced and evaluated together,
as stacked arrays (:class:`ModalLoops`).

The partial-fraction sum cancels where ``|s|`` is far above the poles and ``L`` falls
faster than ``1/s`` (a relative degree ``m + 1 > 1``: the loops of the actuator fall as
``s⁻²`` to ``s⁻⁵``): the terms are ``~ r/s`` while their sum is ``~ s^-(m+1)``.  The leading
Markov parameters ``C A^k B`` (``k < m``) that vanish there are known exactly: they are
structurally zero (every product in them has a zero factor, so the computed ones are exact
zeros).  With them dropped, the identity ``1/(s - λ) = Σ_{k<m} λ^k/s^(k+1) + λ^m/(s^m (s -
λ))`` gives the same ``L`` without the cancellation, ``L(s) = D + s^-m Σ r_i λ_i^m/(s -
λ_i)``, which in turn cancels at low ``|s|``.  The deflated form is taken above the
frequency where the two forms' rounding bounds (``Σ|r_i/(s - λ_i)|`` against
``|s|^-m Σ|r_i λ_i^m/(s - λ_i)|``) meet far above the poles, one switch per loop.

Every evaluation carries a rounding bound, ``eps·[(1 + κ) Σ|r_i/(s - λ_i)| + κ ‖A‖
Σ|r_i|/|s - λ_i|²]`` (``κ`` the condition number of the eigenvector matrix: the residues'
and the sum's rounding, and the poles' ``|δλ| <= κ eps ‖A‖``); where it exceeds a relative
tolerance of ``|L|`` (:data:`MODAL_RTOL`; a sum that cancels, as near a zero of ``L``, or a
frequency close to a pole at the origin) the frequency is evaluated by an LU solve of
``(jωI - A)`` instead, and so is a whole loop whose eigenvector
matrix is ill-conditioned (a nearly defective ``A``, :data:`MAX_EIGENVECTOR_CONDITION`).
Against 40-digit evaluations on every loop cut of the package the result is as accurate as
the stacked LU solve of :func:`eha_lti.stability.frequency_response` (both within 1e-8,
where the low-frequency pole-zero pairs of the MIL loops make ``L`` itself ill-conditioned;
mostly 1e-11 or better).

The reductions of the last loops reduced together can be kept (:meth:`ModalLoops.remember`)
and found again by their matrices (:meth:`ModalLoops.of`): a study point reduces its cuts
for the margins and searches the limit cycles on its backlash cut.  A loop found so carries
the arrays of a reduction of that loop alone, bit for bit (the reduction works matrix by
matrix on the stacked arrays; the tests hold it), so no result depends on what was computed
before.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["GRID_RTOL", "MAX_EIGENVECTOR_CONDITION", "MODAL_RTOL", "ModalLoops", "balancing"]

#: Largest condition number (1-norm) of the balanced eigenvector matrix for the modal form:
#: the residues lose about ``κ·eps`` of their accuracy.
MAX_EIGENVECTOR_CONDITION = 1e8
#: Largest relative rounding bound of a modal evaluation [-] (module docstring); beyond it
#: the frequency is evaluated by an LU solve.
MODAL_RTOL = 1e-10
#: The same bound for a grid on which only the signs of ``log|L|`` and ``Im L`` are read.
GRID_RTOL = 1e-6
_EPS = float(np.finfo(float).eps)
_GATHER = 1024  # up to this many frequencies, all the loops in one pass of (N, n) arrays
_REMEMBERED: dict[tuple, tuple[ModalLoops, int]] = {}  # ModalLoops.remember: (loops, k)
_MAX_REMEMBERED = 16

System = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _system_key(system: System) -> tuple:
    """A loop's matrices as a dictionary key: their shapes, types and bytes."""
    return tuple((m.shape, m.dtype.str, m.tobytes()) for m in map(np.asarray, system))


def balancing(A: np.ndarray, sweeps: int = 2) -> np.ndarray:
    """Powers of 2, ``d``, that balance the off-diagonal row and column sums of
    ``diag(d)⁻¹ A diag(d)`` (damped simultaneous sweeps of Parlett and Reinsch's scaling);
    ``A`` may be a stack of matrices ``(..., n, n)``.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti._modal import balancing
    >>> A = np.array([[0.0, 1e6], [1e-6, 0.0]])
    >>> d = balancing(A, sweeps=20)
    >>> A2 = A * (d[None, :] / d[:, None])
    >>> bool(np.all(np.log2(d) == np.round(np.log2(d)))), bool(abs(A2[0, 1] / A2[1, 0]) < 4)
    (True, True)
    """
    n = A.shape[-1]
    M = np.abs(A)
    M[..., np.arange(n), np.arange(n)] = 0.0
    e = np.zeros(A.shape[:-1])
    for sweep in range(sweeps):
        if sweep:
            d = np.exp2(e)
            S = M * (d[..., None, :] / d[..., :, None])
        else:  # d = 1: the scaled sums are M's own
            S = M
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.round(0.35 * np.log2(S.sum(-1) / S.sum(-2)))
        step[~np.isfinite(step)] = 0.0
        if not step.any():
            break
        e += step
    return np.exp2(e)


_UNIT_POWERS = (-1j) ** np.arange(64)  # (-j)^m, as numpy's power gives it


def _unit_powers(m: np.ndarray) -> np.ndarray:
    """``(-1j) ** m`` for integers ``0 <= m``, the same numbers from a table."""
    return _UNIT_POWERS[m] if m.size and int(m.max()) < _UNIT_POWERS.size else (-1j) ** m


def _zero_markov_counts(A: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Per loop, the number ``m`` of leading Markov parameters ``c A^k b`` that are exactly
    zero by structure (``|c| |A|^k |b| = 0``), at most ``n - 1``; ``A`` stacked ``(K, n, n)``.
    """
    K, n = b.shape
    absA, v, absc = np.abs(A), np.abs(b), np.abs(c)
    m = np.full(K, n - 1)
    found = np.zeros(K, bool)
    for k in range(n - 1):
        nonzero = ~found & ((absc * v).sum(1) != 0.0)
        m[nonzero] = k
        found |= nonzero
        if found.all():
            break
        v = np.einsum("kij,kj->ki", absA, v)
    return m


class ModalLoops:
    """``L_k(jω)`` and its ω-derivatives for SISO loops ``k`` from their modal forms.

    Parameters
    ----------
    systems : sequence of (A, B, C, D)
        SISO state spaces (2-D arrays), all of the same order ``n``.
    compiled : bool
        Evaluate the modal sums by the numba kernels of :mod:`eha_lti._modal_kernel` (numba
        loaded on first use; a parameter study's points) instead of numpy array expressions:
        the same sums, bound and LU solves, the additions in another order.

    Attributes
    ----------
    poles : numpy.ndarray
        Eigenvalues of each ``A`` [1/s], shape ``(K, n)``.
    residues : numpy.ndarray
        ``r_i`` of ``L(s) = D + Σ r_i/(s - λ_i)``, shape ``(K, n)``.
    m : numpy.ndarray
        Leading Markov parameters that vanish structurally (relative degree ``m + 1``).
    d : numpy.ndarray
        The feedthroughs ``D``.
    switch : numpy.ndarray
        Frequency [rad/s] from which the deflated form is used (``inf``: never).
    condition : numpy.ndarray
        Condition numbers (1-norm) of the balanced eigenvector matrices (``inf`` where the
        loop is evaluated by LU solves throughout).

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti._modal import ModalLoops
    >>> A = np.array([[0.0, 1.0], [-2.0, -3.0]])  # 1/((s + 1)(s + 2)) and twice it
    >>> B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    >>> loops = ModalLoops([(A, B, C, D), (A, B, 2 * C, D)])
    >>> h = loops.response(np.array([1.0, 1.0]), np.array([0, 1]))
    >>> bool(np.allclose(h, np.array([1, 2]) / ((1j + 1) * (1j + 2)))), loops.m.tolist()
    (True, [1, 1])
    """

    def __init__(self, systems: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray]], compiled: bool = False) -> None:
        self.K = len(systems)
        self.compiled = bool(compiled)
        self.n = n = systems[0][0].shape[0]
        if any(s[0].shape[0] != n for s in systems):
            raise ValueError("the loops of one ModalLoops must share their order")
        self._systems = systems
        self._lists: dict[int, tuple[list[complex], list[complex], list[complex]]] = {}
        self._kernel: tuple[np.ndarray, ...] | None = None  # compiled_arrays, made once
        self.d = np.array([float(s[3][0, 0]) for s in systems])
        if n == 0:
            self.poles = self.residues = self.deflated = np.zeros((self.K, 0), complex)
            self.m = np.zeros(self.K, int)
            self.switch = np.full(self.K, math.inf)
            self.condition = np.ones(self.K)
            self.norm = np.zeros(self.K)
            self._lu = {}
            return
        A = np.stack([s[0] for s in systems])
        b = np.stack([s[1][:, 0] for s in systems])
        c = np.stack([s[2][0] for s in systems])
        scale = balancing(A)
        A = A * (scale[:, None, :] / scale[:, :, None])
        b, c = b / scale, c * scale
        lam, V = np.linalg.eig(A)
        lam = lam.astype(complex)  # eig returns real arrays when every pole is real
        try:
            Vinv = np.linalg.inv(V)
        except np.linalg.LinAlgError:  # a defective A: every loop by LU solves
            Vinv = np.full(V.shape, np.nan, complex)
        self.condition = (np.abs(V).sum(-2).max(-1) * np.abs(Vinv).sum(-2).max(-1))
        self.norm = np.abs(A).sum(-2).max(-1)  # ‖A‖₁ of the balanced matrices
        self.condition[~np.isfinite(self.condition)] = math.inf
        self.poles = lam
        self.residues = np.einsum("kn,knj->kj", c.astype(complex), V) * np.einsum(
            "kjn,kn->kj", Vinv, b.astype(complex))
        self.m = _zero_markov_counts(A, b, c)
        self.deflated = self.residues * lam ** self.m[:, None]
        self.switch = self._switch_frequencies()
        # loops without a usable modal form: LU solves at every frequency
        self._lu = {k: _Resolvent(*systems[k], compiled=compiled) for k in range(self.K)
                    if not self.condition[k] <= MAX_EIGENVECTOR_CONDITION}
        for k in self._lu:
            self.condition[k] = math.inf
            self.poles[k] = self._lu[k].poles

    def remember(self) -> None:
        """Keep these loops for :meth:`of` (the last 16 loops remembered)."""
        for k, system in enumerate(self._systems):
            key = _system_key(system)
            _REMEMBERED.pop(key, None)
            _REMEMBERED[key] = (self, k)
        while len(_REMEMBERED) > _MAX_REMEMBERED:
            del _REMEMBERED[next(iter(_REMEMBERED))]

    @classmethod
    def of(cls, system: System, compiled: bool = False) -> ModalLoops:
        """``ModalLoops([system], compiled)``: a remembered loop of these matrices
        (:meth:`remember`, :meth:`loop`) or a new reduction, the same arrays either way.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti._modal import ModalLoops
        >>> A = np.array([[0.0, 1.0], [-2.0, -3.0]])
        >>> B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
        >>> both = ModalLoops([(A, B, C, D), (A, B, 2 * C, D)])
        >>> both.remember()
        >>> again = ModalLoops.of((A, B, 2 * C, D))
        >>> bool(np.array_equal(again.residues, ModalLoops([(A, B, 2 * C, D)]).residues))
        True
        """
        hit = _REMEMBERED.get(_system_key(system))
        return cls([system], compiled) if hit is None else hit[0].loop(hit[1], compiled)

    def loop(self, k: int, compiled: bool | None = None) -> ModalLoops:
        """Loop ``k`` alone: ``ModalLoops([systems[k]], compiled)`` from these arrays (not
        reduced again; ``compiled`` None: as these loops)."""
        out = ModalLoops.__new__(ModalLoops)
        out.K, out.n, out._systems = 1, self.n, [self._systems[k]]
        out.compiled = self.compiled if compiled is None else bool(compiled)
        out.d, out.poles, out.residues = self.d[k:k + 1], self.poles[k:k + 1], \
            self.residues[k:k + 1]
        out.deflated, out.m, out.switch = self.deflated[k:k + 1], self.m[k:k + 1], \
            self.switch[k:k + 1]
        out.condition, out.norm = self.condition[k:k + 1], self.norm[k:k + 1]
        out._lu = {0: self._lu[k] if self._lu[k].compiled == out.compiled else
                   _Resolvent(*self._systems[k], compiled=out.compiled)} if k in self._lu else {}
        out._lists = {}
        out._kernel = None
        return out

    def _switch_frequencies(self) -> np.ndarray:
        """Per loop, the frequency where the two rounding bounds meet far above the poles,
        ``Σ|r_i|/ω = Σ|r_i λ_i^m|/ω^(m+1)``: ``ω = (Σ|r_i λ_i^m|/Σ|r_i|)^(1/m)`` (``inf``
        for ``m = 0``)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.abs(self.deflated).sum(1) / np.abs(self.residues).sum(1)
            out = ratio ** (1.0 / np.maximum(self.m, 1))
        out[(self.m == 0) | ~np.isfinite(out)] = math.inf
        return out

    def _lu_loop(self, k: int) -> _Resolvent:
        if k not in self._lu:
            self._lu[k] = _Resolvent(*self._systems[k], compiled=self.compiled)
        return self._lu[k]

    def _terms(self, w: np.ndarray, which: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(s, q = 1/(s - λ), the weights r, s^-m)`` per frequency, the form chosen."""
        s = 1j * w
        if self.K == 1:  # one loop: its arrays broadcast, not gathered
            poles, plain, deflated, m_k = (self.poles[0], self.residues[0], self.deflated[0],
                                           self.m[0])
            switch = self.switch[0]
        else:
            poles, plain, deflated, m_k = (self.poles[which], self.residues[which],
                                           self.deflated[which], self.m[which])
            switch = self.switch[which]
        q = 1.0 / (s[:, None] - poles)
        high = w >= switch
        if not high.any():  # the partial fractions throughout
            return s, q, np.broadcast_to(plain, q.shape), np.ones(w.size)
        r = np.where(high[:, None], deflated, plain)
        m = np.where(high, m_k, 0)
        p = _unit_powers(m) * w ** -m.astype(float)  # s^-m = (-j)^m ω^-m
        return s, q, r, p

    def _unreliable(self, L: np.ndarray, terms: np.ndarray, slopes: np.ndarray,
                    which: np.ndarray | int, rtol: float) -> np.ndarray:
        """Where the rounding bound of the sum exceeds ``rtol`` of ``|L|`` (``L`` with its
        ``D``): ``eps`` times ``(1 + κ) Σ|ρ_i/(s - λ_i)|`` (the residues' and the sum's
        rounding) plus ``κ ‖A‖ Σ|ρ_i|/|s - λ_i|²`` (the poles', ``|δλ| <= κ eps ‖A‖``: the
        larger near a pole at the origin), ``terms`` and ``slopes`` the two sums, which it
        overwrites (the bound is formed in place: the long grids' sums are large)."""
        kappa = self.condition[which]
        with np.errstate(invalid="ignore"):  # κ = inf (no modal form) on zero sums: NaN, LU
            terms *= 1.0 + kappa
            slopes *= kappa * self.norm[which]
            terms += slopes
            terms *= _EPS
        size = np.abs(L)
        size *= rtol
        return ~(terms <= size)

    def _basis(self, k: int, w: np.ndarray) -> np.ndarray:
        """``[y/|s - λ_i|², 1/|s - λ_i|², 1/|s - λ_i|]`` of loop ``k`` at ``s = jω``, with
        ``y = ω - Im λ_i``: shape ``(3n, len(w))``, the poles along the rows of each third
        (:meth:`_sum`)."""
        lam = self.poles[k]
        n = lam.size
        X = np.empty((3, n, w.size))
        y = np.subtract(w[None, :], lam.imag[:, None], out=X[0])
        inv = np.multiply(y, y, out=X[1])
        inv += (lam.real * lam.real)[:, None]
        np.divide(1.0, inv, out=inv)
        np.sqrt(inv, out=X[2])
        y *= inv
        return X.reshape(3 * n, w.size)

    def _sum(self, k: int, X: np.ndarray, w: np.ndarray, weights: np.ndarray, m: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s^-m Σ ρ_i/(s - λ_i)`` at ``s = jω`` for the weights ``ρ`` of loop ``k``, and
        the two sums of its rounding bound (:meth:`_unreliable`), from the columns ``X`` of
        :meth:`_basis` at ``w``.

        In real arithmetic, ``1/(s - λ) = (-a - jy)/(a² + y²)`` with ``λ = a + jb`` and
        ``y = ω - b``, and the four sums over the poles (real and imaginary parts of the
        value, the two bound sums) as one matrix product."""
        a = self.poles[k].real
        n = a.size
        W = np.zeros((4, 3, n))
        wr, wi, aw = weights.real, weights.imag, np.abs(weights)
        W[0, 0], W[0, 1] = wi, -wr * a  # Re ρ/(s - λ)
        W[1, 0], W[1, 1] = -wr, -wi * a  # Im ρ/(s - λ)
        W[2, 1] = aw  # Σ|ρ|/|s - λ|²
        W[3, 2] = aw  # Σ|ρ|/|s - λ|
        R = W.reshape(4, 3 * n) @ X
        value, terms, slopes = R[0] + 1j * R[1], R[3], R[2]
        if m:
            p = w ** -float(m)
            value *= (-1j) ** m * p  # s^-m = (-j)^m ω^-m
            terms *= p
            slopes *= p
        return value, terms, slopes

    def _loop_response(self, k: int, w: np.ndarray, rtol: float) -> np.ndarray:
        if k in self._lu and self.condition[k] == math.inf:
            return self._lu[k].response(w)
        if self.compiled:
            h, bad = self._kernel_response(k, w, rtol)
        else:
            h, bad = self._array_response(k, w, rtol)
        if bad.size:
            h[bad] = self._lu_loop(k).response(w[bad])
        return h

    def _array_response(self, k: int, w: np.ndarray, rtol: float
                        ) -> tuple[np.ndarray, np.ndarray]:
        """``L_k`` on the grid ``w`` by numpy (:meth:`_basis`, :meth:`_sum`) and the
        indices where its rounding bound fails."""
        h = np.empty(w.size, complex)
        terms, slopes = np.empty(w.size), np.empty(w.size)
        high = w >= self.switch[k]
        i = w.size - int(np.count_nonzero(high))  # a rising grid: the deflated form from i
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if high[i:].all():
                X = self._basis(k, w)
                parts = ((slice(0, i), self.residues[k], 0),
                         (slice(i, w.size), self.deflated[k], int(self.m[k])))
                for sl, weights, m in parts:
                    if sl.start < sl.stop:
                        h[sl], terms[sl], slopes[sl] = self._sum(k, X[:, sl], w[sl], weights, m)
            else:
                for part, weights, m in ((~high, self.residues[k], 0),
                                         (high, self.deflated[k], int(self.m[k]))):
                    if part.any():
                        wp = w[part]
                        h[part], terms[part], slopes[part] = self._sum(
                            k, self._basis(k, wp), wp, weights, m)
        h += self.d[k]
        return h, np.flatnonzero(self._unreliable(h, terms, slopes, k, rtol))

    def _kernel_response(self, k: int, w: np.ndarray, rtol: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_array_response` by :func:`eha_lti._modal_kernel.grid_response`."""
        from ._modal_kernel import grid_response

        h, bad = np.empty(w.size, complex), np.empty(w.size, np.bool_)
        poles, plain, deflated, m, switch, d, c_terms, c_slopes, *_ = self.compiled_arrays()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            count = grid_response(np.ascontiguousarray(w, float), poles[k], plain[k],
                                  deflated[k], m[k], switch[k], d[k], c_terms[k],
                                  c_slopes[k], float(rtol), h, bad)
        return h, np.flatnonzero(bad) if count else np.zeros(0, int)

    def response(self, omega: np.ndarray, which: np.ndarray, rtol: float = MODAL_RTOL
                 ) -> np.ndarray:
        """``L_k(jω)`` at the frequencies ``omega`` [rad/s] (1-D, > 0) of the loops
        ``which`` (indices, one per frequency).

        Where the modal sum's rounding bound exceeds ``rtol`` of ``|L|``, the frequency is
        evaluated by an LU solve instead.
        """
        w = np.asarray(omega, float)
        which = np.asarray(which, int)
        if self.n == 0:
            return self.d[which].astype(complex)
        if w.size > _GATHER:  # long grids: loop by loop
            if self.K == 1:
                return self._loop_response(0, w, rtol)
            h = np.empty(w.size, complex)
            for k in np.unique(which):
                sel = np.flatnonzero(which == k)
                h[sel] = self._loop_response(int(k), w[sel], rtol)
            return h
        if self.compiled:
            out, bounds = self._point_sums(w, which)
            value, terms, slopes = out[0], bounds[0], bounds[1]
        else:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                _, q, r, p = self._terms(w, which)
                value = (r * q).sum(1) * p
                aq, ap = np.abs(q), np.abs(p)
                arq = np.abs(r) * aq
                terms, slopes = arq.sum(1) * ap, (arq * aq).sum(1) * ap
        h = value + self.d[which]
        bad = self._unreliable(h, terms, slopes, which, rtol)
        if bad.any():
            for k in np.unique(which[bad]):
                sel = np.flatnonzero(bad & (which == k))
                h[sel] = self._lu_loop(int(k)).response(w[sel])
        return h

    def segments(self, grids: Sequence[np.ndarray], rtol: float = MODAL_RTOL
                 ) -> list[np.ndarray]:
        """``L_k(jω)`` on one grid [rad/s] per loop (``grids[k]`` for loop ``k``)."""
        if self.n == 0:
            return [np.full(g.shape, complex(self.d[k])) for k, g in enumerate(grids)]
        return [self._loop_response(k, np.asarray(g, float), rtol)
                for k, g in enumerate(grids)]

    def log_segments(self, starts: Sequence[float], stops: Sequence[float],
                     sizes: Sequence[int], rtol: float = MODAL_RTOL
                     ) -> tuple[np.ndarray, np.ndarray]:
        """``(log ω, L)`` on one log-spaced grid per loop, concatenated: loop ``k``'s
        ``numpy.linspace(starts[k], stops[k], sizes[k])`` in ``log ω`` (sizes >= 2), as
        :meth:`segments` on ``exp`` of it; compiled, in one call of
        :func:`eha_lti._modal_kernel.log_grid_response`."""
        if not self.compiled or self.n == 0:
            lw = np.concatenate([np.linspace(a, b, n)
                                 for a, b, n in zip(starts, stops, sizes, strict=True)])
            bounds = np.cumsum([0, *sizes])
            w = np.exp(lw)
            return lw, np.concatenate(self.segments(
                [w[bounds[k]:bounds[k + 1]] for k in range(self.K)], rtol))
        from ._modal_kernel import log_grid_response as kernel

        log_grid_response: Any = kernel  # a numba dispatcher
        sizes_a = np.asarray(sizes, np.int64)
        total = int(sizes_a.sum())
        lw, h, bad = np.empty(total), np.empty(total, complex), np.empty(total, np.bool_)
        *modal, _, _, _ = self.compiled_arrays()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            count = log_grid_response(np.asarray(starts, float), np.asarray(stops, float),
                                      sizes_a, *modal, float(rtol), lw, h, bad)
        if count:
            which = np.repeat(np.arange(self.K), sizes_a)
            for k in np.unique(which[bad]):
                sel = np.flatnonzero(bad & (which == k))
                h[sel] = self._lu_loop(int(k)).response(np.exp(lw[sel]))
        return lw, h

    def slope_at(self, omega: float, k: int = 0) -> tuple[complex, complex]:
        """``(L, dL/dω)`` of loop ``k`` at one frequency ``omega`` [rad/s] (> 0): the
        numbers of :meth:`derivatives`, in scalar arithmetic (no arrays for one frequency).

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti._modal import ModalLoops
        >>> A = np.array([[0.0, 1.0], [-2.0, -3.0]])  # 1/((s + 1)(s + 2))
        >>> B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
        >>> loop = ModalLoops([(A, B, C, D)])
        >>> L, dL = loop.slope_at(2.0)
        >>> h, dh, _ = loop.derivatives(np.array([2.0]), np.array([0]))
        >>> bool(np.isclose(L, h[0], rtol=1e-14)), bool(np.isclose(dL, dh[0], rtol=1e-14))
        (True, True)
        """
        if self.n == 0:
            return complex(self.d[k]), 0j
        if k in self._lu and self.condition[k] == math.inf:
            h, dh, _ = self._lu[k].derivatives(np.array([omega]))
            return complex(h[0]), complex(dh[0])
        lists = self._lists.get(k)
        if lists is None:
            lists = self._lists[k] = (self.poles[k].tolist(), self.residues[k].tolist(),
                                      self.deflated[k].tolist())
        poles, plain, deflated = lists
        high = omega >= self.switch[k]
        m = int(self.m[k]) if high else 0
        s = 1j * omega
        S0 = S1 = 0j
        terms = slopes = 0.0
        for lam, r in zip(poles, deflated if high else plain, strict=True):
            q = 1.0 / (s - lam)
            rq = r * q
            S0 += rq
            S1 -= rq * q  # d/ds
            t = abs(rq)
            terms += t
            slopes += t * abs(q)
        if m:  # L - D = s^-m S(s)
            p = (-1j) ** m * omega ** -float(m)
            S0, S1 = p * S0, p * (S1 - m * S0 / s)
            terms, slopes = terms * abs(p), slopes * abs(p)
        bound = (1.0 + self.condition[k]) * terms + self.condition[k] * self.norm[k] * slopes
        if not _EPS * bound <= MODAL_RTOL * abs(S0 + self.d[k]):  # _unreliable, on floats
            h, dh, _ = self._lu_loop(k).derivatives(np.array([omega]))
            return complex(h[0]), complex(dh[0])
        return S0 + float(self.d[k]), 1j * S1

    def derivatives(self, omega: np.ndarray, which: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(L, dL/dω, d²L/dω²)`` at ``omega`` [rad/s] of the loops ``which`` (small 1-D
        arrays); LU solves where the modal sum is unreliable (:data:`MODAL_RTOL`)."""
        w = np.asarray(omega, float)
        which = np.asarray(which, int)
        if self.n == 0:
            z = np.zeros(w.shape, complex)
            return z + self.d[which], z, z
        if self.compiled:
            sums, bounds = self._point_sums(w, which)
            out = (sums[0] + self.d[which], sums[1], sums[2])
            terms, slopes = bounds[0], bounds[1]
        else:
            out, terms, slopes = self._derivative_sums(w, which)
        bad = self._unreliable(out[0], terms, slopes, which, MODAL_RTOL)
        if bad.any():
            for k in np.unique(which[bad]):
                sel = np.flatnonzero(bad & (which == k))
                for o, f in zip(out, self._lu_loop(int(k)).derivatives(w[sel]), strict=True):
                    o[sel] = f
        return out

    def compiled_arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays of the compiled kernels (:mod:`eha_lti._modal_kernel`): ``(poles,
        residues, deflated, m, switch, d, c_terms, c_slopes, -A, B, C)``, the bound's
        factors ``c_terms = eps (1 + κ)`` and ``c_slopes = eps κ ‖A‖`` (:meth:`_unreliable`)
        and the loops' matrices for the LU solves, stacked (complex); made once."""
        if self._kernel is None:
            with np.errstate(invalid="ignore"):  # κ = inf and ‖A‖ = 0: NaN, an LU solve
                c_terms = _EPS * (1.0 + self.condition)
                c_slopes = _EPS * self.condition * self.norm
            n, systems = self.n, self._systems
            minus_A = np.array([-s[0] for s in systems], complex).reshape(self.K, n, n)
            b = np.array([s[1][:, 0] for s in systems], complex).reshape(self.K, n)
            c = np.array([s[2][0] for s in systems], complex).reshape(self.K, n)
            self._kernel = (self.poles, self.residues, self.deflated, self.m, self.switch,
                            self.d, c_terms, c_slopes, minus_A, b, c)
        return self._kernel

    def _point_sums(self, w: np.ndarray, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(L - D, dL/dω, d²L/dω²)`` and the bound's two sums by the compiled kernel."""
        from ._modal_kernel import point_sums

        out, bounds = np.empty((3, w.size), complex), np.empty((2, w.size))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            point_sums(w, which, self.poles, self.residues, self.deflated, self.m,
                       self.switch, out, bounds)
        return out, bounds

    def _derivative_sums(self, w: np.ndarray, which: np.ndarray
                         ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray,
                                    np.ndarray]:
        """``(L, dL/dω, d²L/dω²)`` and the bound's two sums in numpy arrays."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = 1j * w
            q = 1.0 / (s[:, None] - self.poles[which])
            high = w >= self.switch[which]
            deflated = bool(high.any())
            r = np.where(high[:, None], self.deflated[which], self.residues[which]) \
                if deflated else self.residues[which]
            rq = r * q
            S0 = rq.sum(1)
            rqq = rq * q
            S1 = -rqq.sum(1)  # d/ds
            S2 = 2.0 * (rqq * q).sum(1)
            aq = np.abs(q)
            arq = np.abs(r) * aq
            terms, slopes = arq.sum(1), (arq * aq).sum(1)
            if deflated:
                m = np.where(high, self.m[which], 0)
                p = _unit_powers(m) * w ** -m.astype(float)  # s^-m = (-j)^m ω^-m
                # L - D = s^-m S(s): its derivatives in s, then d/dω = j d/ds
                L1 = p * (S1 - m * S0 / s)
                L2 = p * (S2 - 2 * m * S1 / s + m * (m + 1) * S0 / (s * s))
                value = p * S0
                ap = np.abs(p)
                terms *= ap
                slopes *= ap
            else:
                L1, L2, value = S1, S2, S0
        return (value + self.d[which], 1j * L1, -L2), terms, slopes


class _Resolvent:
    """``L(jω)`` and its ω-derivatives by LU solves of ``(jωI - A)``."""

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                 compiled: bool = False) -> None:
        self.compiled = compiled  # the solves by :func:`eha_lti._modal_kernel.resolvent_sums`
        self.A, self.b, self.c = A, B[:, 0].astype(complex), C[0].astype(complex)
        self.d = float(D[0, 0])
        self.n = A.shape[0]
        self._poles: np.ndarray | None = None
        self._minus_A = (-A).astype(complex)
        self._diagonal = np.arange(self.n)

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [1/s] (computed when first asked for)."""
        if self._poles is None:
            self._poles = np.linalg.eigvals(self.A) if self.n else np.zeros(0, complex)
        return self._poles

    def _solves(self, w: np.ndarray, k: int) -> list[np.ndarray]:
        if self.compiled:
            from ._modal_kernel import resolvent_sums

            powers = np.empty((k, w.size), complex)
            resolvent_sums(self._minus_A, self.b, self.c, np.ascontiguousarray(w, float),
                           powers)
            return list(powers)
        M = np.repeat(self._minus_A[None], w.size, axis=0)  # jωI - A
        M[:, self._diagonal, self._diagonal] += 1j * w[:, None]
        x = np.broadcast_to(self.b, (w.size, self.n))
        out = []
        for _ in range(k):
            x = np.linalg.solve(M, x[..., None])[..., 0]
            out.append(np.einsum("ij,j->i", x, self.c))  # einsum: no BLAS threads
        return out

    def response(self, w: np.ndarray) -> np.ndarray:
        return self._solves(w, 1)[0] + self.d

    def derivatives(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h1, h2, h3 = self._solves(w, 3)  # C R^k B, R = (jωI - A)⁻¹, dR/dω = -j R²
        return h1 + self.d, -1j * h2, -2.0 * h3
