"""Continuation of limit-cycle branches in any numeric parameter.

One concern, one module: the three methods share one corrector (pseudo-arclength with step
control), one event locator and one result (:class:`Branch`); the describing-function and
harmonic-balance problems are small classes of the corrector's interface (residual,
Jacobian, stability) that a split would have to export.  Most of the length is the notes
below and the documented fields of the results.

:func:`continuation` follows one limit cycle of the actuator as a numeric field of
:class:`~eha_lti.parameters.EHAParameters` moves from ``start`` to ``stop``: where it is
born, how its amplitude and frequency change, where it folds or changes stability, and
(for exact orbits) where its mode sequence changes.  Three methods:

``"df"``
    The describing-function equation ``1 + N(A)·L(jω; p) = 0`` at a nonlinearity's cut
    (:func:`eha_lti.limit_cycles.limit_cycles`), unknowns ``u = (log(A/b - 1), log ω)`` at
    the backlash (``(log A, log ω)`` at the other cuts).  Stability at every point from
    :func:`eha_lti.limit_cycles.limit_cycle_at` (frozen-root criterion, Loeb's criterion,
    the other roots and the validity check).
``"hb"``
    The exact harmonic balance of the backlash loop (:mod:`eha_lti.harmonic_balance`) at a
    fixed number of odd harmonics, the one at which the balance has converged at the start
    (its own continuation in the count); unknowns ω and the Fourier coefficients of θm.
    The count is re-checked at a few points: the balance at ``n + max(2, n // 2)``
    harmonics solved from the point, and ω compared.
``"exact"``
    The exact periodic orbits of the nonlinear actuator (:mod:`eha_lti.periodic`), their
    Floquet multipliers and mode sequences (below).

:func:`loop_continuation` follows a describing-function cycle of any SISO loop in its gain.

The corrector
-------------
The branch is the curve ``H(u, t) = 0`` in the unknowns ``u`` and the scaled parameter
``t``: ``t = log(p/start)/log(stop/start)`` when both ends are positive and span more than
a decade, ``t = (p - start)/(stop - start)`` otherwise, so that the range is
``0 <= t <= 1`` whatever the field's unit.  Pseudo-arclength continuation [2]: the tangent
``τ`` is the null vector of ``[H_u  H_t]`` (oriented as the previous one, the first
towards ``stop``), the predictor ``y + Δs·τ``, and Newton's method corrects it on the
hyperplane ``τ·(y - y_pred) = 0``, so that the branch is followed through folds, where
``t`` turns back.  Step control: a step is refused (and halved) when the corrector does not
converge within 8 iterations, lands farther than half a step from the predictor, or turns
the tangent by more than 25°; it grows by half after a quick convergence (at most two
iterations).  The step in ``t`` is at most ``max_step`` (``1/(points - 1)``; a corrected
point farther than that is refused and the step shortened), the step along the curve at
most 0.5 (``u`` is scaled: logarithms, coefficients relative to the first harmonic); below
``1e-9`` the branch ends ("stopped converging").  Jacobians are central differences
(forward differences for the harmonic balance's play operator).

Exact orbits
------------
The corrector works on the multiple-shooting equations of the orbit
(:class:`eha_lti.periodic.ShootingEquations`): ``y = (w·x, t)`` with ``x`` the nodes' free
coordinates, the period and the drifts, weighted so that a change of the orbit's shape, of
its period and of ``t`` weigh alike (the nodes' coordinates by ``1/√(their number)``, the
period by the first one's).  The equations outnumber the unknowns by one per exact
symmetry and are consistent: the corrector and the tangent solve them by least squares.
``∂H/∂x`` comes with ``H`` from one integration of the period (the exact Jacobians of the
affine modes; forward differences with the Chinniah friction or variable volumes),
``∂H/∂t`` by a forward difference of ``1e-6`` in ``t``, taken once per correction and fresh
for every tangent.  So the branch is followed through folds and along unstable orbits.
Along it the nodes are placed again on the current orbit when a switching has come within
a quarter of the distance from a node it was placed at, or the mode sequence has changed
(the tangent carried over by its period and parameter components).  Steps are refused
below ``1e-2`` (weighted), the corrector allowed 5 iterations; where the corrector fails
(a switching moves across a node within a step) or the branch stalls (6 points within 5 %
of the largest step of ``t``: for one, an orbit approaching one of infinite period), the
next point is solved afresh by
:func:`eha_lti.periodic.periodic_orbit` from the orbit's section state one largest step on
(half of it if that fails), and the continuation goes on from there; a ``"mode"`` event
says so, and :attr:`Branch.notes` counts those steps.  A start is found by
``periodic_orbit`` from ``orbit_start`` (default: the describing function's cycle, then a
simulation from rest).

Events
------
``"fold"``
    The ``t`` component of the tangent changes sign between two points: located by Brent's
    method on that component along the corrector's path, with the stability on either
    side (the describing function's cycles exchange stability there: Loeb's determinant is
    ``det H_u``, which vanishes at the fold).
``"birth"``
    The amplitude runs to a limit of the describing function: at the backlash ``θm → ∞``
    (``N → 1``) or ``θm → b`` (the dead-zone edge, ``N → 0``).  The branch ends on the
    linear stability boundary of the loop with the backlash gain ``Gb = 1`` or ``Gb = 0``,
    located by Brent's method on the largest real part of the roots of
    ``1 + Gb·L(s) = 0`` (the roots at the origin left out, as
    :func:`eha_lti.studies.stable_band` does), reported with the side the branch lies on.
``"stability"``
    The stability label changes between two points with no fold between: located by
    bisection on the label (to ``1e-9`` of the step for the describing function; two
    halvings for exact orbits, each halving an orbit, the event at the middle of the
    bracket), for exact orbits with what crosses the unit circle: a real multiplier through
    +1 with no fold (a branch point, where other orbits branch off), through -1 (period
    doubling) or a complex pair (a torus).
``"mode"``
    The number of impacts or the set of modes of an exact orbit changes between two points
    (an impact or a stuck phase appears or disappears), bracketed by two halvings of the
    step; or the branch stalls and continues from an orbit solved afresh.

The branch ends at the end of the range (a last point exactly at ``stop``), where it turns
back past ``start``, at a birth, when the corrector stops converging, or after
``max_points`` points; :attr:`Branch.reason` says which.  A start without a cycle is an
answer (``found=False``), not an error.

Speed: rebuilding :func:`eha_lti.loops.open_loop` costs milliseconds (python-control
blocks), so the corrector evaluates ``L(jω; p)`` from closed forms whose polynomial
coefficients are lambdified once per configuration, cut and reading of Ginner (about 1.5 s
of sympy the first time in a process).  At the backlash the closed form is the closed-loop
characteristic polynomial of :func:`eha_lti.symbolic.characteristic_polynomial`, affine in
the backlash gain, ``d(s) + Gb·n(s)``: ``L = n/d`` uncancelled, so that a balanced
companion realisation of it has the roots of ``open_loop``'s loop, the structural root at
``s = 0`` of the MIL loop included, and labels each point (:func:`~eha_lti.limit_cycles.
limit_cycle_at`).  At the other cuts the corrector uses
:func:`eha_lti.symbolic.open_loop_tf` and the labels ``open_loop`` itself.  The tests hold
every point and label against ``open_loop``'s loop.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
.. [2] H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue
   problems", in *Applications of Bifurcation Theory*, Academic Press, 1977, 359-384
   (pseudo-arclength continuation); E. L. Allgower and K. Georg, *Introduction to
   Numerical Continuation Methods*, SIAM, 2003 (step control, turning points).
.. [3] J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991, §5.4
   (describing-function limit cycles and their stability).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, cast

import numpy as np

from ._validation import (
    UserInputError,
    check_bool,
    check_choice,
    check_int,
    check_number,
    json_ready,
)
from .configs import (
    CONFIGS,
    CONTROLLER_FIELDS,
    NONLINEARITY_CUTS,
    SIMULATED_CONFIGS,
    check_config,
    check_cut,
    position_gain,
)
from .harmonic_balance import balance_residual, harmonic_balance, play_period
from .limit_cycles import (
    CUT_SIGNALS,
    as_df,
    cut_describing_function,
    limit_cycle_at,
    limit_cycles,
)
from .loops import open_loop
from .parameters import EHAParameters, check_params, parameter_field
from .stability import as_siso_ss, closed_loop_eigenvalues, frequency_response
from .transfer import hydraulic_compliance

__all__ = ["METHODS", "Branch", "BranchEvent", "BranchPoint", "continuation",
           "loop_continuation", "plot_branches"]

#: The continuation methods.
METHODS = ("df", "hb", "exact")
_METHOD_NAMES = {"df": "describing function", "hb": "harmonic balance",
                 "exact": "exact periodic orbits"}
_EVENT_KINDS = ("fold", "birth", "stability", "mode")

# corrector and step control (module docstring)
_MAX_ITERATIONS = 8
_MAX_TURN = math.cos(math.radians(25.0))
_DS_MAX = 0.5
_DS_MIN = 1e-9
_FD_STEP = 1e-6
# the describing function's amplitude limits at the backlash: θm/b - 1 in [1e-6, 1e5]
_EDGE, _FAR = 1e-6, 1e5
_OMEGA_LIMITS = (1e-3, 1e7)  # [rad/s]


# =========================================================================== results
@dataclass(frozen=True)
class BranchPoint:
    """One point of a branch.

    Attributes
    ----------
    value : float
        The field's value [its unit].
    omega : float
        Frequency of the cycle [rad/s].
    amplitude_first_harmonic : float
        First-harmonic amplitude of θm [rad]: the describing function's amplitude at the
        backlash, the linear loop's θm for the cycle at the other cuts, ``|c_1|`` of the
        harmonic balance, the first Fourier coefficient of an exact orbit's θm.
    amplitude_half_ptp : float or None
        Half the peak-to-peak excursion of θm [rad]; ``None`` for the describing function,
        which assumes a sinusoid and does not define it.
    residual : float
        ``|1 + N·L|`` on :func:`eha_lti.loops.open_loop`'s loop (describing function),
        ``max |R_k|/|c_1|`` of :func:`eha_lti.harmonic_balance.balance_residual` (harmonic
        balance), the orbit's shooting residual (exact) [-].
    stable : bool or None
        ``True`` stable, ``False`` unstable, ``None`` undetermined or not assessed.
    stability : str
        The label: :attr:`eha_lti.limit_cycles.LimitCycle.stability`, the harmonic
        balance's count check, or the orbit's multipliers.
    extra : dict
        Method-specific numbers: ``amplitude`` (the cut signal's), ``N``, ``loeb_stable``,
        ``other_roots_max_real``, ``df_applies`` (describing function); ``n_harmonics``,
        ``count_check`` (harmonic balance); ``multipliers``, ``modes`` (exact).

    Examples
    --------
    >>> from eha_lti.continuation import BranchPoint
    >>> pt = BranchPoint(2.3e5, 35.39, 0.02317, None, 1e-15, None, "undetermined")
    >>> pt.period_s > 0, pt.as_record()["amplitude_half_ptp"] is None
    (True, True)
    """

    value: float
    omega: float
    amplitude_first_harmonic: float
    amplitude_half_ptp: float | None
    residual: float
    stable: bool | None
    stability: str
    extra: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def period_s(self) -> float:
        """The period ``2π/ω`` [s].

        Examples
        --------
        >>> import math
        >>> from eha_lti.continuation import BranchPoint
        >>> BranchPoint(1.0, 2 * math.pi, 0.1, None, 0.0, True, "stable").period_s
        1.0
        """
        return 2 * math.pi / self.omega

    def as_record(self) -> dict[str, Any]:
        """JSON-ready.

        Examples
        --------
        >>> from eha_lti.continuation import BranchPoint
        >>> sorted(BranchPoint(1.0, 2.0, 0.1, None, 0.0, True, "stable").as_record())
        ... # doctest: +NORMALIZE_WHITESPACE
        ['amplitude_first_harmonic', 'amplitude_half_ptp', 'extra', 'omega', 'residual',
         'stability', 'stable', 'value']
        """
        return json_ready({"value": self.value, "omega": self.omega,
                           "amplitude_first_harmonic": self.amplitude_first_harmonic,
                           "amplitude_half_ptp": self.amplitude_half_ptp,
                           "residual": self.residual, "stable": self.stable,
                           "stability": self.stability, "extra": self.extra})


@dataclass(frozen=True)
class BranchEvent:
    """A located event of a branch (module docstring).

    Attributes
    ----------
    kind : {"fold", "birth", "stability", "mode"}
    value : float
        The field's value there [its unit].
    omega : float
        Frequency there [rad/s] (at a birth: ``|Im|`` of the root crossing the axis).
    amplitude_first_harmonic : float
        θm first harmonic there [rad] (``inf`` at a birth at infinite amplitude, ``b`` at
        the dead-zone edge).
    description : str
        One line.
    before, after : str
        The stability labels (or mode sequences) on either side.
    side : str
        At a birth: ``"below"`` or ``"above"``, the side of ``value`` the branch lies on.

    Examples
    --------
    >>> from eha_lti.continuation import BranchEvent
    >>> e = BranchEvent("fold", 3.0e5, 193.0, 0.17, "fold", "unstable", "stable")
    >>> e.as_record()["kind"], e.as_record()["before"]
    ('fold', 'unstable')
    """

    kind: str
    value: float
    omega: float
    amplitude_first_harmonic: float
    description: str
    before: str = ""
    after: str = ""
    side: str = ""

    def as_record(self) -> dict[str, Any]:
        """JSON-ready.

        Examples
        --------
        >>> from eha_lti.continuation import BranchEvent
        >>> e = BranchEvent("birth", 1.0, 2.0, float("inf"), "born")
        >>> e.as_record()["amplitude_first_harmonic"] is None  # infinite: null in JSON
        True
        """
        return json_ready(dataclasses.asdict(self))


@dataclass(frozen=True, eq=False)
class Branch:
    """A limit-cycle branch in one field, with its events and why it ends.

    Attributes
    ----------
    method : {"df", "hb", "exact"}
    config : str
    field, unit : str
        The varied field of :class:`~eha_lti.parameters.EHAParameters` and its unit.
    start, stop : float
        The range [unit]; the branch starts at ``start``.
    log_scale : bool
        Whether the corrector's parameter was ``log p`` (module docstring).
    cut : str
        The nonlinearity's cut (describing function; ``"backlash"`` for the harmonic
        balance; ``""`` for exact orbits).
    nonlinearities : str
        The exact orbits' nonlinearities (comma-separated), or ``""``.
    found : bool
        Whether there was a cycle at the start to follow.
    points : tuple of BranchPoint
        In the order followed (the field's value may go back and forth past folds).
    events : tuple of BranchEvent
        In the order met.
    reason : str
        Why the branch ends (or why there is none).
    parameters : EHAParameters or None
        The parameters at the start (``None`` for :func:`loop_continuation`).
    n_harmonics : int or None
        The harmonic balance's count.
    wall_time : float
        Time taken [s].
    notes : tuple of str
        How the start was found, and anything doubtful.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.continuation import continuation
    >>> branch = continuation(EHAParameters(), "mil", "KposMIL", 1e5, 3e5, points=20)
    >>> branch.found, len(branch.points) >= 20, branch.reason
    (True, True, 'reached the end of the range at KposMIL = 300000')
    >>> first = branch.points[0]
    >>> round(first.amplitude_first_harmonic / 0.01, 3), round(first.omega, 2)
    (3.482, 21.86)
    """

    method: str
    config: str
    field: str
    unit: str
    start: float
    stop: float
    log_scale: bool
    cut: str
    nonlinearities: str
    found: bool
    points: tuple[BranchPoint, ...]
    events: tuple[BranchEvent, ...]
    reason: str
    parameters: EHAParameters | None = dataclasses.field(repr=False)
    n_harmonics: int | None = None
    wall_time: float = math.nan
    notes: tuple[str, ...] = ()

    @property
    def values(self) -> np.ndarray:
        """The field's values of the points [unit].

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> b = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3)
        >>> b.values[[0, -1]].tolist()
        [200000.0, 220000.0]
        """
        return np.array([pt.value for pt in self.points])

    @property
    def omegas(self) -> np.ndarray:
        """ω of the points [rad/s].

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> b = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3)
        >>> bool(all(b.omegas > 30))
        True
        """
        return np.array([pt.omega for pt in self.points])

    @property
    def amplitudes(self) -> np.ndarray:
        """θm first-harmonic amplitudes of the points [rad].

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> b = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3)
        >>> bool(all(b.amplitudes > 0.01))
        True
        """
        return np.array([pt.amplitude_first_harmonic for pt in self.points])

    def events_of(self, kind: str) -> tuple[BranchEvent, ...]:
        """The events of one kind.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3).events_of("fold")
        ()
        """
        check_choice("kind", kind, _EVENT_KINDS)
        return tuple(e for e in self.events if e.kind == kind)

    def value_range(self) -> tuple[float, float]:
        """The smallest and largest value of the field on the branch (points and events)
        [unit]; ``(nan, nan)`` for no branch.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3).value_range()
        (200000.0, 220000.0)
        """
        v = [pt.value for pt in self.points] + [e.value for e in self.events
                                                 if e.kind != "birth"]
        return (float(min(v)), float(max(v))) if v else (math.nan, math.nan)

    def as_record(self) -> dict[str, Any]:
        """JSON-ready: the branch's description, its points and events.

        Examples
        --------
        >>> import json
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> rec = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3).as_record()
        >>> rec["method"], rec["field"], len(rec["points"]) == rec["n_points"]
        ('df', 'KposMIL', True)
        >>> bool(json.dumps(rec))
        True
        """
        return json_ready({
            "method": self.method, "config": self.config, "field": self.field,
            "unit": self.unit, "start": self.start, "stop": self.stop,
            "log_scale": self.log_scale, "cut": self.cut,
            "nonlinearities": self.nonlinearities, "found": self.found,
            "reason": self.reason, "n_harmonics": self.n_harmonics,
            "n_points": len(self.points), "wall_time": self.wall_time,
            "notes": list(self.notes),
            "parameters": None if self.parameters is None else dataclasses.asdict(
                self.parameters),
            "events": [e.as_record() for e in self.events],
            "points": [pt.as_record() for pt in self.points]})

    def to_csv(self, path: str | Path) -> None:
        """Write the points as CSV, whole or not at all.

        Columns ``<field>, omega_rad_s, frequency_hz, theta_m_first_harmonic_rad,
        theta_m_half_ptp_rad, residual, stable, stability`` (``-`` where a number is not
        defined; ``stable`` is ``1``, ``0`` or ``-``).  The events are in :meth:`as_record`.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> b = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3)
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "branch.csv"
        ...     b.to_csv(path)
        ...     lines = path.read_text().splitlines()
        >>> lines[0]
        'KposMIL,omega_rad_s,frequency_hz,theta_m_first_harmonic_rad,theta_m_half_ptp_rad,residual,stable,stability'
        >>> len(lines) == len(b.points) + 1
        True
        """
        import csv
        import io

        from .io import write_atomic

        def num(v: float | None) -> str:
            return "-" if v is None or not math.isfinite(v) else repr(float(v))

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([self.field, "omega_rad_s", "frequency_hz", "theta_m_first_harmonic_rad",
                    "theta_m_half_ptp_rad", "residual", "stable", "stability"])
        for pt in self.points:
            w.writerow([num(pt.value), num(pt.omega), num(pt.omega / (2 * math.pi)),
                        num(pt.amplitude_first_harmonic), num(pt.amplitude_half_ptp),
                        num(pt.residual), "-" if pt.stable is None else int(pt.stable),
                        pt.stability])
        write_atomic(path, buf.getvalue())

    def plot(self, ax: Any = None) -> Any:
        """θm's first-harmonic amplitude and ω against the field, stable parts solid,
        unstable dashed, undetermined dotted, events marked (:func:`plot_branches`).

        Parameters
        ----------
        ax : (Axes, Axes), optional
            Axes for the amplitude and for ω; a new figure when omitted.

        Returns
        -------
        matplotlib.figure.Figure

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.continuation import continuation
        >>> fig = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3).plot()
        >>> [a.get_ylabel() for a in fig.axes]
        ['θm first harmonic [rad]', 'ω [rad/s]']
        """
        return plot_branches([self], ax=ax)


_STYLE = {True: "-", False: "--", None: ":"}
_COLOR = {"df": "C0", "hb": "C1", "exact": "C2"}
_MARK = {"fold": "o", "birth": "*", "stability": "s", "mode": "D"}


def plot_branches(branches: Any, ax: Any = None) -> Any:
    """Overlay branches (describing function, harmonic balance, exact orbits): θm's first
    harmonic and ω against the field; stable solid, unstable dashed, undetermined or not
    assessed dotted; events marked (fold ○, birth ★ with a vertical line, stability change
    □, mode change ◇).

    Parameters
    ----------
    branches : Branch or sequence of Branch
        In the same field.
    ax : (Axes, Axes), optional
        Axes for the amplitude and for ω; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.continuation import continuation, plot_branches
    >>> a = continuation(EHAParameters(), "mil", "KposMIL", 2e5, 2.2e5, points=3)
    >>> fig = plot_branches([a, a])
    >>> len(fig.axes), fig.axes[1].get_xlabel()
    (2, 'KposMIL [(rad/s)/m]')
    """
    items = [branches] if isinstance(branches, Branch) else list(branches)
    if not items or not all(isinstance(b, Branch) for b in items):
        raise UserInputError("branches must be a Branch or a non-empty sequence of Branch")
    if len({b.field for b in items}) > 1:
        raise UserInputError(f"branches must vary the same field; got "
                             f"{', '.join(sorted({b.field for b in items}))}")
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8.0, 6.0), layout="constrained")
        amp_ax, w_ax = fig.subplots(2, 1, sharex=True)
    else:
        amp_ax, w_ax = ax
        fig = amp_ax.figure
    labelled: set[str] = set()
    for br in items:
        color = _COLOR.get(br.method, "k")
        x, w, a = br.values, br.omegas, br.amplitudes
        cls = [pt.stable for pt in br.points]
        i = 0
        while i < len(cls) - 1:
            j = i + 1
            while j < len(cls) - 1 and cls[j] == cls[i]:
                j += 1
            seg = slice(i, j + 1)
            label = None
            if br.method not in labelled:
                label = _METHOD_NAMES.get(br.method, br.method)
                labelled.add(br.method)
            amp_ax.plot(x[seg], a[seg], _STYLE[cls[i]], color=color, label=label)
            w_ax.plot(x[seg], w[seg], _STYLE[cls[i]], color=color)
            i = j
        if len(cls) == 1:
            amp_ax.plot(x, a, "o", color=color, mfc="none")
            w_ax.plot(x, w, "o", color=color, mfc="none")
        for e in br.events:
            m = _MARK[e.kind]
            if e.kind == "birth":
                for axis in (amp_ax, w_ax):
                    axis.axvline(e.value, color=color, ls=":", lw=0.8)
                w_ax.plot([e.value], [e.omega], m, color=color, ms=10)
                continue
            amp_ax.plot([e.value], [e.amplitude_first_harmonic], m, color=color, mfc="none")
            w_ax.plot([e.value], [e.omega], m, color=color, mfc="none")
    br0 = items[0]
    if br0.log_scale:
        w_ax.set_xscale("log")
    amps = np.concatenate([b.amplitudes for b in items]) if items else np.zeros(0)
    amps = amps[np.isfinite(amps) & (amps > 0)]
    if amps.size and amps.max() / amps.min() > 20:
        amp_ax.set_yscale("log")
    amp_ax.set_ylabel("θm first harmonic [rad]")
    w_ax.set_ylabel("ω [rad/s]")
    w_ax.set_xlabel(f"{br0.field} [{br0.unit}]")
    amp_ax.set_title(f"{br0.config}: limit-cycle branches in {br0.field} (solid stable, "
                     "dashed unstable, dotted undetermined)", fontsize=10)
    for axis in (amp_ax, w_ax):
        axis.grid(True, alpha=0.3)
    if labelled:
        amp_ax.legend(fontsize=8)
    return fig


# =========================================================================== the parameter
@dataclass(frozen=True)
class _Axis:
    """The varied field and its scaled coordinate ``t`` (module docstring)."""

    field: str
    unit: str
    start: float
    stop: float
    log: bool

    def value(self, t: float) -> float:
        if self.log:
            return self.start * (self.stop / self.start) ** t
        return self.start + t * (self.stop - self.start)

    def t_of(self, value: float) -> float:
        if self.log:
            return math.log(value / self.start) / math.log(self.stop / self.start)
        return (value - self.start) / (self.stop - self.start)

    def params(self, base: EHAParameters, t: float) -> EHAParameters:
        return dataclasses.replace(base, **cast(dict[str, Any], {self.field: self.value(t)}))

    def text(self, value: float) -> str:
        return f"{self.field} = {value:.6g}"


def _check_axis(base: EHAParameters, field_name: Any, start: Any, stop: Any) -> _Axis:
    meta = parameter_field(field_name, "field", numeric=True).metadata
    unit = str(meta["unit"])
    lo = check_number("start", start, unit=unit)
    hi = check_number("stop", stop, unit=unit)
    if lo == hi:
        raise UserInputError(f"start and stop must differ (a range of zero length); got "
                             f"{field_name} = {lo:g} [{unit}] for both")
    for name, v in (("start", lo), ("stop", hi)):
        try:
            dataclasses.replace(base, **cast(dict[str, Any], {field_name: v}))
        except UserInputError as err:
            raise UserInputError(f"{name}: {err}") from None
    log = lo > 0 and hi > 0 and abs(math.log10(hi / lo)) > 1.0
    return _Axis(str(field_name), unit, lo, hi, log)


# =========================================================================== the cheap loop
_SYMBOL_FIELDS = ("B", "M", "A", "x0", "L", "beta_e", "xi", "Dp", "Rc", "Lc", "Kc", "Kw",
                  "Kpvisc", "Kfric", "Jpm", "Kp", "KI", "Kinner", "Pinner", "KB")


def _symbol_values(q: EHAParameters, config: str) -> dict[str, float]:
    """The numbers :func:`eha_lti.symbolic.substitutions` gives, as floats (the tests hold
    the two equal)."""
    values = {n: float(getattr(q, n)) for n in _SYMBOL_FIELDS}
    values.update(Kpos=position_gain(q, config), Gb=1.0, C=hydraulic_compliance(q),
                  sigma=float(q.inner_sign))
    return values


@lru_cache(maxsize=32)
def _loop_coefficients(config: str, cut: str, ginner: str
                       ) -> tuple[tuple[str, ...], Callable[..., Any], Callable[..., Any]]:
    """Numerator and denominator coefficients of ``L(s)`` at ``cut`` as functions of the
    symbols' values (highest power first).

    At the backlash, from the closed-loop characteristic polynomial
    (:func:`eha_lti.symbolic.characteristic_polynomial`), affine in the backlash gain:
    ``det D(s) = d(s) + Gb·n(s)``, so ``L = n/d`` uncancelled, with the structural root at
    ``s = 0`` that :func:`eha_lti.loops.open_loop`'s loop keeps (the roots of
    ``1 + N·L = 0`` are those of ``d + N·n``).  At the other cuts, from
    :func:`eha_lti.symbolic.open_loop_tf`.
    """
    import sympy as sp

    from . import symbolic

    if cut == "backlash":
        cp = symbolic.characteristic_polynomial(config, ginner)
        gb = symbolic.SYMBOLS["Gb"]
        num, den = sp.expand(sp.diff(cp, gb)), sp.expand(cp.subs(gb, 0))
    else:
        num, den = sp.fraction(sp.together(symbolic.open_loop_tf(config, cut, ginner)))
    names = tuple(symbolic.SYMBOLS)
    syms = [symbolic.SYMBOLS[n] for n in names]
    cn = sp.Poly(sp.expand(num), symbolic.s).all_coeffs()
    cd = sp.Poly(sp.expand(den), symbolic.s).all_coeffs()
    return names, sp.lambdify(syms, cn, "math"), sp.lambdify(syms, cd, "math")


class _CheapLoop:
    """``L(s; p)`` of a loop cut from its closed form: coefficients per parameter set."""

    def __init__(self, config: str, cut: str, ginner: str):
        self.config = config
        self.names, self.fn, self.fd = _loop_coefficients(config, cut, ginner)

    def coefficients(self, q: EHAParameters) -> tuple[np.ndarray, np.ndarray]:
        v = _symbol_values(q, self.config)
        args = [v[n] for n in self.names]
        num, den = np.array(self.fn(*args), float), np.array(self.fd(*args), float)
        return num / den[0], den / den[0]

    def state_space(self, q: EHAParameters) -> Any:
        """A balanced companion realisation of ``n/d`` (``control.StateSpace``)."""
        import control
        from scipy.linalg import matrix_balance

        num, den = self.coefficients(q)
        m = den.size - 1
        num = np.concatenate([np.zeros(m + 1 - num.size), num])
        A = np.zeros((m, m))
        A[0, :] = -den[1:]
        A[1:, :-1] = np.eye(m - 1)
        B = np.zeros((m, 1))
        B[0, 0] = 1.0
        C = (num[1:] - num[0] * den[1:]).reshape(1, m)
        Ab, T = matrix_balance(A, permute=False)
        d = np.diag(T)
        return control.ss(Ab, B / d[:, None], C * d[None, :], [[num[0]]])


def _poly(c: np.ndarray, s: Any) -> Any:
    """Horner's rule (scalar or array ``s``)."""
    out = c[0] + 0 * s
    for ck in c[1:]:
        out = out * s + ck
    return out


# =========================================================================== problems
class _Problem:
    """``H(y) = 0`` with ``y = (u, t)``; subclasses give the residual and the points."""

    n: int = 0
    tol: float = 1e-12
    axis: _Axis
    method: str = ""
    #: halvings that locate a stability or mode change, and Brent's tolerance on a fold
    #: (relative to the step): every evaluation is a corrected point
    bisections: int = 30
    fold_xtol: float = 1e-12
    #: whether a change is only bracketed by its few halvings (the middle of the bracket
    #: reported), not located to the tolerance
    brackets: bool = False
    #: the shortest step along the curve before the corrector gives up there, and the
    #: corrector's iterations
    ds_min: float = _DS_MIN
    max_iterations: int = _MAX_ITERATIONS

    def residual(self, y: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """``[H_u  H_t]`` by central differences."""
        J = np.empty((self.n, self.n + 1))
        for i in range(self.n + 1):
            e = np.zeros(self.n + 1)
            e[i] = _FD_STEP
            J[:, i] = (self.residual(y + e) - self.residual(y - e)) / (2 * _FD_STEP)
        return J

    def fresh_jacobian(self, y: np.ndarray) -> np.ndarray:
        """:meth:`jacobian` with nothing reused (for tangents and event searches)."""
        return self.jacobian(y)

    def begin_correction(self) -> None:
        """A new correction starts (what :meth:`jacobian` may reuse within one is
        dropped)."""

    def norm(self, r: np.ndarray) -> float:
        return float(np.max(np.abs(r)))

    def end(self, y: np.ndarray) -> str | None:
        """A reason to end the branch at ``y`` (an amplitude or frequency limit)."""
        return None

    def point(self, y: np.ndarray) -> BranchPoint:  # pragma: no cover - abstract
        raise NotImplementedError

    def birth(self, y: np.ndarray, why: str, direction: float) -> BranchEvent | None:
        return None

    def mode_key(self, pt: BranchPoint) -> str | None:
        """The character of a point whose change is a ``"mode"`` event (exact orbits)."""
        return None

    def crossing(self, before: BranchPoint, after: BranchPoint) -> str:
        """What crosses the unit circle at a stability change (exact orbits), or ``""``."""
        return ""

    def restart(self, y: np.ndarray, tau: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, BranchPoint] | None:
        """Where the corrector fails: the next point solved afresh, with its tangent and
        its point (exact orbits), or None."""
        return None

    def stall(self, y: np.ndarray) -> str | None:
        """Why the branch stalls at the accepted point ``y`` (exact orbits), or None."""
        return None

    def rebase(self, y: np.ndarray, tau: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray] | None:
        """The last point and tangent in new unknowns, when the problem changes them (the
        exact orbits' nodes placed again), else None."""
        return None


def _stable_of(label: str) -> bool | None:
    if label == "stable":
        return True
    if label.startswith("unstable"):
        return False
    return None


# The fields the describing function of each cut depends on (beside the amplitude).
_DF_FIELDS = {"backlash": ("b",), "friction": ("a1", "a2", "a3", "B"), "coulomb": ("TDB",)}


class _DFProblem(_Problem):
    """``1 + N(A)·L(jω; p) = 0``, ``u = (log(A/b - 1), log ω)`` at the backlash."""

    method = "df"

    def __init__(self, base: EHAParameters, config: str, cut: str, axis: _Axis,
                 complex_df: bool):
        self.n, self.tol = 2, 1e-12
        self.base, self.config, self.cut, self.axis = base, config, cut, axis
        self.complex_df = complex_df
        self.backlash = cut == "backlash"
        self.cheap = _CheapLoop(config, cut, base.ginner)
        self.n_depends = axis.field in _DF_FIELDS[cut]
        self._cache: dict[float, tuple[EHAParameters, np.ndarray, np.ndarray, Any]] = {}
        self.u0_limits = (math.log(_EDGE), math.log(_FAR))
        self.outputs: tuple[str, ...] = () if self.backlash else (
            ("theta_m",) if config == "speed" else ("theta_m", "x"))

    def at(self, t: float) -> tuple[EHAParameters, np.ndarray, np.ndarray, Any]:
        hit = self._cache.get(t)
        if hit is None:
            q = self.axis.params(self.base, t)
            num, den = self.cheap.coefficients(q)
            hit = (q, num, den, cut_describing_function(q, self.cut, self.complex_df))
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[t] = hit
        return hit

    def amplitude(self, u0: float, q: EHAParameters) -> float:
        return q.b * (1.0 + math.exp(u0)) if self.backlash else math.exp(u0)

    def u0_of(self, amplitude: float, q: EHAParameters) -> float:
        return math.log(amplitude / q.b - 1.0) if self.backlash else math.log(amplitude)

    def _loop(self, t: float, log_omega: float) -> complex:
        _, num, den, _ = self.at(t)
        s = 1j * math.exp(log_omega)
        return complex(_poly(num, s) / _poly(den, s))

    def residual(self, y: np.ndarray) -> np.ndarray:
        q, _, _, N = self.at(float(y[2]))
        a = self.amplitude(float(y[0]), q)
        g = 1 + complex(N(np.array([a]))[0]) * self._loop(float(y[2]), float(y[1]))
        return np.array([g.real, g.imag])

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """``∂H/∂u0 = N'·L``, ``∂H/∂u1 = N·∂L``, ``∂H/∂t`` (central differences)."""
        u0, u1, t = (float(v) for v in y)
        q, _, _, N = self.at(t)
        h = _FD_STEP
        nv = N(np.array([self.amplitude(u0 + h, q), self.amplitude(u0 - h, q),
                         self.amplitude(u0, q)]))
        L = self._loop(t, u1)
        cols = [(nv[0] - nv[1]) / (2 * h) * L,
                nv[2] * (self._loop(t, u1 + h) - self._loop(t, u1 - h)) / (2 * h)]
        if self.n_depends:  # the describing function moves with the field too
            e = np.array([0.0, 0.0, h])
            d = (self.residual(y + e) - self.residual(y - e)) / (2 * h)
            cols.append(complex(d[0], d[1]))
        else:
            cols.append(nv[2] * (self._loop(t + h, u1) - self._loop(t - h, u1)) / (2 * h))
        return np.array([[complex(c).real for c in cols], [complex(c).imag for c in cols]])

    def end(self, y: np.ndarray) -> str | None:
        w = math.exp(float(y[1]))
        if not _OMEGA_LIMITS[0] <= w <= _OMEGA_LIMITS[1]:
            return "omega"
        if y[0] > self.u0_limits[1]:
            return "infinity"
        if y[0] < self.u0_limits[0]:
            return "edge"
        return None

    def loop(self, q: EHAParameters) -> tuple[Any, Any]:
        """The loop for the labels: the closed form's realisation at the backlash,
        :func:`eha_lti.loops.open_loop` with θm (and x) at the other cuts."""
        if self.backlash:
            return self.cheap.state_space(q), None
        loop = open_loop(q, self.config, self.cut, outputs=self.outputs)
        return loop[0, 0], loop

    def point(self, y: np.ndarray) -> BranchPoint:
        t = float(y[2])
        q = self.axis.params(self.base, t)
        N = cut_describing_function(q, self.cut, self.complex_df)
        L, loop = self.loop(q)
        a, w = self.amplitude(float(y[0]), q), math.exp(float(y[1]))
        lc = limit_cycle_at(L, N, a, w)
        theta = a
        if loop is not None:  # θm of the linear loop for the cycle at the cut
            resp = [complex(frequency_response(loop[i, 0], np.array([w]))[0])
                    for i in range(loop.noutputs)]
            theta = abs(resp[1]) * a / abs(resp[0])
        v = lc.validity
        extra = {"amplitude": a, "signal": CUT_SIGNALS[self.cut][0], "N": lc.N,
                 "loeb_stable": lc.loeb_stable, "other_roots_max_real": lc.other_roots_max_real,
                 "df_applies": None if v is None else v.applies}
        if self.backlash:
            extra["amplitude_over_b"] = a / q.b
        return BranchPoint(value=self.axis.value(t), omega=w, amplitude_first_harmonic=theta,
                           amplitude_half_ptp=None, residual=lc.residual,
                           stable=_stable_of(lc.stability), stability=lc.stability,
                           extra=extra)

    def birth(self, y: np.ndarray, why: str, direction: float) -> BranchEvent | None:
        return _birth(self, y, why, direction)


_BIRTH_GAINS = {("backlash", "infinity"): 1.0, ("backlash", "edge"): 0.0,
                ("coulomb", "infinity"): 0.0}


def _birth(problem: Any, y: np.ndarray, why: str, direction: float) -> BranchEvent | None:
    """The birth at the linear stability boundary where the amplitude ran to a limit of the
    describing function (``problem``: ``axis``, ``base``, ``cut``, ``loop(q)``)."""
    gain = _BIRTH_GAINS.get((problem.cut, why))
    if gain is None:
        return None
    t_last = float(y[-1])
    found = _linear_boundary(problem, t_last, gain, direction)
    if found is None:
        return None
    t_star, w_star = found
    axis = problem.axis
    value, last = axis.value(t_star), axis.value(t_last)
    side = "below" if last < value else "above"
    q = axis.params(problem.base, t_star)
    backlash = problem.cut == "backlash"
    amp = math.inf if why == "infinity" else q.b
    what = ("θm → ∞, N → 1" if why == "infinity" and backlash else
            "θm → b, the dead-zone edge, N → 0" if backlash else "the amplitude → ∞, N → 0")
    return BranchEvent(
        kind="birth", value=value, omega=w_star, amplitude_first_harmonic=amp,
        description=(f"born at the linear stability boundary with Gb = {gain:g} ({what}) at "
                     f"{axis.text(value)}, ω = {w_star:.5g} rad/s; the branch lies {side} "
                     "it"), side=side)


def _linear_boundary(problem: Any, t_last: float, gain: float, direction: float
                     ) -> tuple[float, float] | None:
    """Where ``1 + gain·L(s; p)`` has a root crossing the imaginary axis near ``t_last``
    (the roots at the origin left out): ``(t*, |Im root|)`` by Brent's method."""
    from scipy.optimize import brentq

    def roots(t: float) -> np.ndarray:
        q = problem.axis.params(problem.base, t)
        r = closed_loop_eigenvalues(problem.loop(q)[0], gain)
        scale = max(1.0, float(np.max(np.abs(r)))) if r.size else 1.0
        return r[np.abs(r) > 1e-9 * scale]

    def g(t: float) -> float:
        r = roots(t)
        return float(r.real.max()) if r.size else -math.inf

    g0 = g(t_last)
    bracket = None
    for k in range(-7, 1):
        for sign in (direction, -direction):
            t1 = t_last + sign * 10.0 ** k
            try:
                g1 = g(t1)
            except UserInputError:
                continue
            if math.isfinite(g1) and math.isfinite(g0) and (g0 < 0) != (g1 < 0):
                bracket = (t_last, t1)
                break
        if bracket is not None:
            break
    if bracket is None:
        return None
    lo, hi = sorted(bracket)
    t_star = brentq(g, lo, hi, xtol=1e-13, rtol=4 * np.finfo(float).eps)
    r = roots(t_star)
    return t_star, float(abs(r[np.argmax(r.real)].imag))


class _LoopProblem(_Problem):
    """``1 + N(A)·K·L(jω) = 0`` for a user's loop ``L``, ``u = (log A, log ω)``, the
    parameter the gain ``K``."""

    method = "df"

    def __init__(self, L: Any, N: Any, axis: _Axis, a0: float):
        self.n, self.tol = 2, 1e-12
        self.L, self.N, self.axis = L, N, axis
        self.u0_limits = (math.log(a0) - math.log(1e6), math.log(a0) + math.log(1e6))

    def residual(self, y: np.ndarray) -> np.ndarray:
        a, w, k = math.exp(float(y[0])), math.exp(float(y[1])), self.axis.value(float(y[2]))
        h = complex(frequency_response(self.L, np.array([w]))[0])
        g = 1 + complex(self.N(np.array([a]))[0]) * k * h
        return np.array([g.real, g.imag])

    def end(self, y: np.ndarray) -> str | None:
        w = math.exp(float(y[1]))
        if not _OMEGA_LIMITS[0] <= w <= _OMEGA_LIMITS[1]:
            return "omega"
        if not self.u0_limits[0] <= y[0] <= self.u0_limits[1]:
            return "amplitude"
        return None

    def point(self, y: np.ndarray) -> BranchPoint:
        a, w, k = math.exp(float(y[0])), math.exp(float(y[1])), self.axis.value(float(y[2]))
        lc = limit_cycle_at(self.L * k, self.N, a, w)
        v = lc.validity
        return BranchPoint(value=k, omega=w, amplitude_first_harmonic=a,
                           amplitude_half_ptp=None, residual=lc.residual,
                           stable=_stable_of(lc.stability), stability=lc.stability,
                           extra={"N": lc.N, "loeb_stable": lc.loeb_stable,
                                  "other_roots_max_real": lc.other_roots_max_real,
                                  "df_applies": None if v is None else v.applies})


class _HBProblem(_Problem):
    """The exact harmonic balance of the backlash loop at a fixed count of odd harmonics:
    ``R_k = c_k + L(jkω; p)·P_k(c) = 0``, with ``c_1 = a`` real and ``c_k = a·d_k``;
    ``u = (log ω, log(a/b - 1), Re d_k, Im d_k)`` (``k >= 3``), equations ``R_k/a``."""

    method = "hb"
    cut = "backlash"

    def __init__(self, base: EHAParameters, config: str, axis: _Axis, orders: np.ndarray,
                 tol: float, check_count: int):
        self.base, self.config, self.axis = base, config, axis
        self.orders = orders
        self.k = orders.size
        self.i1 = int(np.flatnonzero(orders == 1)[0])
        self.rest = np.flatnonzero(orders != 1)
        self.n = 2 * self.k
        self.tol = tol
        self.check_count = check_count
        self.cheap = _CheapLoop(config, "backlash", base.ginner)
        self._cache: dict[float, tuple[EHAParameters, np.ndarray, np.ndarray]] = {}
        self.checks = 0
        self.u_limits = (math.log(_EDGE), math.log(_FAR))

    def at(self, t: float) -> tuple[EHAParameters, np.ndarray, np.ndarray]:
        hit = self._cache.get(t)
        if hit is None:
            q = self.axis.params(self.base, t)
            hit = (q, *self.cheap.coefficients(q))
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[t] = hit
        return hit

    def pack(self, omega: float, c: np.ndarray, t: float) -> np.ndarray:
        q = self.at(t)[0]
        c = np.asarray(c, complex)
        a = float(c[self.i1].real)
        d = c[self.rest] / a
        return np.concatenate([[math.log(omega), math.log(a / q.b - 1.0)], d.real, d.imag,
                               [t]])

    def unpack(self, y: np.ndarray) -> tuple[float, np.ndarray, float, float]:
        t = float(y[-1])
        q = self.at(t)[0]
        a = q.b * (1.0 + math.exp(float(y[1])))
        m = self.rest.size
        c = np.empty(self.k, complex)
        c[self.i1] = 1.0
        c[self.rest] = y[2:2 + m] + 1j * y[2 + m:2 + 2 * m]
        return math.exp(float(y[0])), a * c, t, a

    def loop(self, q: EHAParameters) -> tuple[Any, Any]:
        return self.cheap.state_space(q), None

    def _L(self, t: float, omega: float) -> np.ndarray:
        _, num, den = self.at(t)
        s = 1j * self.orders * omega
        return _poly(num, s) / _poly(den, s)

    def _play(self, c: np.ndarray, t: float) -> np.ndarray:
        return play_period(c, self.at(t)[0].b, self.orders).fourier(self.orders)

    @staticmethod
    def _real(R: np.ndarray) -> np.ndarray:
        return np.concatenate([R.real, R.imag])

    def residual(self, y: np.ndarray) -> np.ndarray:
        omega, c, t, a = self.unpack(y)
        return self._real((c + self._L(t, omega) * self._play(c, t)) / a)

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """Columns by differences: ω and t through ``L`` alone (the play operator is
        rate-independent and, unless the field is ``b``, does not see the parameter);
        the coefficients through forward differences of the play operator."""
        omega, c, t, a = self.unpack(y)
        h = _FD_STEP
        P = self._play(c, t)
        base = self.residual(y)
        cols = [self._real((self._L(t, omega * math.exp(h)) - self._L(t, omega * math.exp(-h)))
                           / (2 * h) * P / a)]
        for i in range(1, self.n):  # a, then the shape coefficients
            e = np.zeros(self.n + 1)
            e[i] = h
            cols.append((self.residual(y + e) - base) / h)
        if self.axis.field == "b":  # the play operator moves with the parameter
            e = np.zeros(self.n + 1)
            e[-1] = h
            cols.append((self.residual(y + e) - self.residual(y - e)) / (2 * h))
        else:
            cols.append(self._real((self._L(t + h, omega) - self._L(t - h, omega)) / (2 * h)
                                   * P / a))
        return np.column_stack(cols)

    def end(self, y: np.ndarray) -> str | None:
        w = math.exp(float(y[0]))
        if not _OMEGA_LIMITS[0] <= w <= _OMEGA_LIMITS[1]:
            return "omega"
        if y[1] > self.u_limits[1]:
            return "infinity"
        if y[1] < self.u_limits[0]:
            return "edge"
        return None

    def point(self, y: np.ndarray) -> BranchPoint:
        omega, c, t, a = self.unpack(y)
        q = self.axis.params(self.base, t)
        L = open_loop(q, self.config, "backlash")
        r = balance_residual(L, q.b, omega, c, self.orders)
        pp = play_period(c, q.b, self.orders)
        ext = pp.extrema
        half = float(np.ptp(pp.theta_m(ext)) / 2) if ext.size else 0.0
        extra: dict[str, Any] = {"n_harmonics": self.k, "harmonics": self.orders,
                                 "coefficients": list(c)}
        label = f"not assessed: harmonic balance at {self.k} odd harmonics"
        if self.checks % self.check_count == 0:
            label, extra["count_check"] = self.count_check(L, q, omega, c)
        self.checks += 1
        return BranchPoint(value=self.axis.value(t), omega=omega, amplitude_first_harmonic=a,
                           amplitude_half_ptp=half, residual=float(np.max(np.abs(r))) / a,
                           stable=None, stability=label, extra=extra)

    def count_check(self, L: Any, q: EHAParameters, omega: float, c: np.ndarray
                    ) -> tuple[str, dict[str, Any]]:
        """Solve the balance at a higher count from the point, compare ω."""
        n = self.k
        n2 = n + max(2, n // 2)
        series = np.zeros(int(self.orders.max()) + 1, complex)
        series[self.orders] = c
        hb = harmonic_balance(L, q.b, omega, start=series, min_harmonics=n2, n_harmonics=n2)
        if not hb.solved:
            return (f"not assessed: no balance at {n2} harmonics from the point "
                    f"({hb.reason})"), {"n": n2, "omega": None, "omega_change": None}
        change = abs(hb.omega / omega - 1.0)
        verdict = "converged" if change < 1e-3 else "not converged"
        return (f"not assessed: {verdict} in the harmonics (ω moves {100 * change:.2g} % "
                f"from {n} to {n2})"), {"n": n2, "omega": hb.omega, "omega_change": change}

    def birth(self, y: np.ndarray, why: str, direction: float) -> BranchEvent | None:
        return _birth(self, y, why, direction)


# =========================================================================== the corrector
@dataclass
class _Step:
    ok: bool
    y: np.ndarray
    iterations: int
    J: np.ndarray | None = None


def _correct(problem: _Problem, y_pred: np.ndarray, tau: np.ndarray | None,
             fixed_t: bool = False) -> _Step:
    """Newton's method on ``H(y) = 0`` with ``τ·(y - y_pred) = 0`` (or ``t`` fixed)."""
    y = y_pred.copy()
    n = problem.n
    problem.begin_correction()
    try:
        r = problem.residual(y)
        r0 = problem.norm(r)
        for it in range(1, problem.max_iterations + 1):
            J = problem.jacobian(y)
            if fixed_t:
                du = _solve(J[:, :n], -r)
                dy = np.concatenate([du, [0.0]])
            else:
                assert tau is not None
                A = np.vstack([J, tau])
                rhs = np.concatenate([-r, [-float(tau @ (y - y_pred))]])
                dy = _solve(A, rhs)
            y = y + dy
            if not np.all(np.isfinite(y)):
                return _Step(False, y, it)
            r = problem.residual(y)
            nr = problem.norm(r)
            if not math.isfinite(nr) or nr > 1e6 * max(r0, problem.tol):
                return _Step(False, y, it)
            if nr <= problem.tol:
                return _Step(True, y, it, J)
    except (UserInputError, np.linalg.LinAlgError, FloatingPointError, ValueError,
            ZeroDivisionError, OverflowError):
        return _Step(False, y, problem.max_iterations)
    return _Step(False, y, problem.max_iterations)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A x = b``: LU for a square ``A``; least squares for the consistent overdetermined
    equations of exact orbits with symmetries (one equation per symmetry too many)."""
    if A.shape[0] == A.shape[1]:
        return np.linalg.solve(A, b)
    return np.linalg.lstsq(A, b, rcond=None)[0]


def _tangent(J: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit null vector of ``J`` (n × n+1, or more rows of rank n), oriented as
    ``previous`` (or ``t`` growing)."""
    if previous is None:
        v = np.linalg.svd(J)[2][-1]
        return v if v[-1] >= 0 else -v
    A = np.vstack([J, previous])
    rhs = np.zeros(J.shape[0] + 1)
    rhs[-1] = 1.0
    v = _solve(A, rhs)
    v = v / np.linalg.norm(v)
    return v if float(v @ previous) >= 0 else -v


# =========================================================================== the tracer
@dataclass
class _Trace:
    points: list[BranchPoint]
    events: list[BranchEvent]
    reason: str


class _Tracer:
    def __init__(self, problem: _Problem, h: float, max_points: int,
                 progress: Callable[[int, float], None] | None):
        self.p = problem
        self.h = h
        self.max_points = max_points
        self.progress = progress

    def text(self, y: np.ndarray) -> str:
        return self.p.axis.text(self.p.axis.value(float(y[-1])))

    def run(self, y0: np.ndarray) -> _Trace:
        p = self.p
        ax = p.axis
        J0 = p.fresh_jacobian(y0)
        tau = _tangent(J0, None)
        ys, taus = [y0], [tau]
        points = [p.point(y0)]
        events: list[BranchEvent] = []
        self._progress(len(points), points[-1].value)
        ds = self.h
        reason = ""
        while True:
            if len(points) >= self.max_points:
                reason = (f"the maximum of {self.max_points} points was reached at "
                          f"{self.text(ys[-1])}")
                break
            y, tau = ys[-1], taus[-1]
            ds_try = min(ds, _DS_MAX, self.h / max(abs(float(tau[-1])), 1e-300))
            step = _correct(p, y + ds_try * tau, tau)
            y_new, tau_new = step.y, tau
            ok = step.ok and step.J is not None
            if ok:
                assert step.J is not None
                try:
                    tau_new = _tangent(p.fresh_jacobian(y_new), tau)
                except (np.linalg.LinAlgError, _SegmentFailedError):
                    ok = False
            if ok:
                moved = float(np.linalg.norm(y_new - (y + ds_try * tau)))
                ok = moved <= 0.5 * ds_try + 1e-12 and float(tau_new @ tau) >= _MAX_TURN
            dt = abs(float(y_new[-1] - y[-1]))
            if ok and dt > self.h * (1 + 1e-9):  # the corrector went further in t: shorter
                ds = 0.99 * ds_try * self.h / dt
                continue
            if not ok:
                ds = ds_try / 2
                if ds < p.ds_min:
                    if self._restart(ys, taus, points, events):
                        ds = self.h
                        continue
                    reason = (f"the corrector stopped converging at {self.text(y)} (the step "
                              f"fell below {p.ds_min:g})")
                    break
                continue
            t_new = float(y_new[-1])
            if t_new > 1.0 or t_new < 0.0:  # past an end of the range: the point on it
                edge = 1.0 if t_new > 1.0 else 0.0
                frac = (edge - float(y[-1])) / (t_new - float(y[-1]))
                guess = y + frac * (y_new - y)
                guess[-1] = edge
                end = _correct(p, guess, None, fixed_t=True)
                if not end.ok:
                    ds = ds_try / 2
                    if ds < p.ds_min:
                        reason = (f"the corrector stopped converging at {self.text(y)} "
                                  f"near the end of the range")
                        break
                    continue
                y_end = end.y
                try:
                    tau_end = _tangent(p.fresh_jacobian(y_end), tau)
                    pt_end = p.point(y_end)
                except _POINT_FAILURES:
                    ds = ds_try / 2
                    if ds < p.ds_min:
                        reason = (f"the corrector stopped converging at {self.text(y)} "
                                  f"near the end of the range")
                        break
                    continue
                self._accept(ys, taus, points, events, y_end, tau_end, pt_end, float(
                    np.linalg.norm(y_end - y)))
                reason = (f"reached the end of the range at {ax.text(ax.stop)}" if edge == 1.0
                          else f"turned back and left the range at its start, "
                               f"{ax.text(ax.start)}")
                break
            try:
                pt_new = p.point(y_new)
            except _POINT_FAILURES:  # a solution whose orbit cannot be finished: shorter
                ds = ds_try / 2
                if ds < p.ds_min:
                    if self._restart(ys, taus, points, events):
                        ds = self.h
                        continue
                    reason = (f"the corrector stopped converging at {self.text(y)} (the step "
                              f"fell below {p.ds_min:g})")
                    break
                continue
            self._accept(ys, taus, points, events, y_new, tau_new, pt_new, ds_try)
            rebased = p.rebase(ys[-1], taus[-1])
            if rebased is not None:
                ys[-1], taus[-1] = rebased
            stalled = p.stall(ys[-1])
            if stalled is not None:
                if self._restart(ys, taus, points, events, stalled):
                    ds = self.h
                    continue
                reason = f"{stalled}; no orbit solved afresh beyond it"
                break
            why = p.end(ys[-1])
            if why is not None:
                event = p.birth(y_new, why, float(np.sign(tau_new[-1]) or 1.0))
                if event is not None:
                    events.append(event)
                reason = self._end_reason(why, y_new, event)
                break
            ds = min(ds_try * 1.5, _DS_MAX) if step.iterations <= 2 else ds_try
        return _Trace(points, events, reason)

    def _end_reason(self, why: str, y: np.ndarray, event: BranchEvent | None) -> str:
        at = self.text(y)
        if why == "omega":
            return (f"ω left {_OMEGA_LIMITS[0]:g} ... {_OMEGA_LIMITS[1]:g} rad/s at {at}")
        if why == "amplitude":
            return f"the amplitude left 1e-6 ... 1e6 times its start value at {at}"
        if why not in ("infinity", "edge"):  # the problem's own sentence
            return why
        what = {"infinity": "the amplitude grew without bound",
                "edge": "the amplitude fell to the dead-zone edge (θm → b)"}[why]
        if event is None:
            return f"{what} at {at}; no linear stability boundary found near it"
        return (f"{what}: the branch ends at the linear stability boundary, "
                f"{self.p.axis.text(event.value)}")

    def _restart(self, ys: list[np.ndarray], taus: list[np.ndarray],
                 points: list[BranchPoint], events: list[BranchEvent],
                 stalled: str | None = None) -> bool:
        """A step solved afresh where the corrector fails or the branch stalls
        (:meth:`_Problem.restart`), its changes bracketed by the two points, not located."""
        got = self.p.restart(ys[-1], taus[-1])
        if got is None:
            return False
        y_r, tau_r, pt = got
        prev = points[-1]
        key0, key1 = self.p.mode_key(prev), self.p.mode_key(pt)
        f = self.p.axis.field
        value, omega, amp, where = self._bracket(prev, pt)
        where += " (a step solved afresh: not located)"
        changes = []
        if stalled is not None:
            changes.append(("mode", f"{stalled}; the branch continues from the orbit solved "
                                    f"afresh at {f} = {pt.value:.6g}: {key0} → {key1}, ω "
                                    f"{prev.omega:.5g} → {pt.omega:.5g} rad/s",
                            str(key0), str(key1)))
            key1 = key0  # said already
        if prev.stable != pt.stable:
            changes.append(("stability", f"stability changes {where}: {_brief(prev)} → "
                                         f"{_brief(pt)}", prev.stability, pt.stability))
        if key0 != key1:
            changes.append(("mode", f"the mode sequence changes {where}: {key0} → {key1}",
                            str(key0), str(key1)))
        for kind, text, before, after in changes:
            events.append(BranchEvent(kind=kind, value=value, omega=omega,
                                      amplitude_first_harmonic=amp, description=text,
                                      before=before, after=after))
        ys.append(y_r)
        taus.append(tau_r)
        points.append(pt)
        self._progress(len(points), pt.value)
        return True

    def _progress(self, n: int, value: float) -> None:
        if self.progress is not None:
            self.progress(n, value)

    def _accept(self, ys: list[np.ndarray], taus: list[np.ndarray], points: list[BranchPoint],
                events: list[BranchEvent], y_new: np.ndarray, tau_new: np.ndarray,
                pt: BranchPoint, ds: float) -> None:
        y, tau = ys[-1], taus[-1]
        prev = points[-1]
        fold = None
        if np.sign(tau[-1]) != np.sign(tau_new[-1]) and tau[-1] != 0 and tau_new[-1] != 0:
            fold = self._fold(y, tau, ds, prev, pt)
            if fold is not None:
                events.append(fold)
        if fold is None and prev.stable != pt.stable:
            ev = self._stability_change(y, tau, ds, prev, pt)
            if ev is not None:
                events.append(ev)
        key = self.p.mode_key(prev)
        if key is not None and key != self.p.mode_key(pt):
            ev = self._mode_change(y, tau, ds, prev, pt)
            if ev is not None:
                events.append(ev)
        ys.append(y_new)
        taus.append(tau_new)
        points.append(pt)
        self._progress(len(points), pt.value)

    def _along(self, y: np.ndarray, tau: np.ndarray, s: float) -> np.ndarray | None:
        if s <= 0:
            return y
        step = _correct(self.p, y + s * tau, tau)
        return step.y if step.ok else None

    def _fold(self, y: np.ndarray, tau: np.ndarray, ds: float, before: BranchPoint,
              after: BranchPoint) -> BranchEvent | None:
        from scipy.optimize import brentq

        def phi(s: float) -> float:
            ys = self._along(y, tau, s)
            if ys is None:
                raise _FailedError
            return float(_tangent(self.p.fresh_jacobian(ys), tau)[-1])

        try:
            s_star = brentq(phi, 0.0, ds, xtol=self.p.fold_xtol * max(ds, 1e-300),
                            rtol=max(self.p.fold_xtol, 4 * np.finfo(float).eps))
            y_star = self._along(y, tau, s_star)
        except (_FailedError, ValueError):
            y_star = None
        if y_star is None:
            return None
        pt = self.p.point(y_star)
        return BranchEvent(
            kind="fold", value=pt.value, omega=pt.omega,
            amplitude_first_harmonic=pt.amplitude_first_harmonic,
            description=(f"fold at {self.p.axis.text(pt.value)}: the branch turns back "
                         f"(ω = {pt.omega:.5g} rad/s, θm first harmonic "
                         f"{pt.amplitude_first_harmonic:.4g} rad); {_brief(before)} on one "
                         f"side, {_brief(after)} on the other"),
            before=before.stability, after=after.stability)

    def _bisect(self, y: np.ndarray, tau: np.ndarray, ds: float,
                same: Callable[[BranchPoint], bool], before: BranchPoint, after: BranchPoint
                ) -> tuple[BranchPoint, BranchPoint] | None:
        """The two points that bracket a change along the corrector's path after
        ``p.bisections`` halvings: the last one like ``before``, the first one like
        ``after``.  None when a located change met no point unlike ``before``."""
        lo, hi = 0.0, ds
        lo_pt, hi_pt, moved = before, after, False
        for _ in range(self.p.bisections):
            mid = 0.5 * (lo + hi)
            ym = self._along(y, tau, mid)
            if ym is None:
                break
            try:
                pt = self.p.point(ym)
            except _POINT_FAILURES:
                break
            if same(pt):
                lo, lo_pt = mid, pt
            else:
                hi, hi_pt, moved = mid, pt, True
            if hi - lo <= 1e-9 * ds:
                break
        if not moved and not self.p.brackets:
            return None
        return lo_pt, hi_pt

    def _located(self, lo: BranchPoint, hi: BranchPoint) -> tuple[float, float, float, str]:
        """Where a change is reported: the first point past it where it is located, else
        :meth:`_bracket`."""
        if not self.p.brackets:
            return (hi.value, hi.omega, hi.amplitude_first_harmonic,
                    f"at {self.p.axis.text(hi.value)}")
        return self._bracket(lo, hi)

    def _bracket(self, lo: BranchPoint, hi: BranchPoint) -> tuple[float, float, float, str]:
        """The middle of two points (the field's value, ω, θm's first harmonic) and the
        words "between ... and ..."."""
        f = self.p.axis.field
        return (0.5 * (lo.value + hi.value), 0.5 * (lo.omega + hi.omega),
                0.5 * (lo.amplitude_first_harmonic + hi.amplitude_first_harmonic),
                f"between {f} = {min(lo.value, hi.value):.6g} and "
                f"{max(lo.value, hi.value):.6g}")

    def _stability_change(self, y: np.ndarray, tau: np.ndarray, ds: float,
                          before: BranchPoint, after: BranchPoint) -> BranchEvent | None:
        bracket = self._bisect(y, tau, ds, lambda pt: pt.stable == before.stable, before,
                               after)
        if bracket is None:
            return None
        value, omega, amp, where = self._located(*bracket)
        return BranchEvent(
            kind="stability", value=value, omega=omega, amplitude_first_harmonic=amp,
            description=(f"stability changes {where}: {_brief(before)} → {_brief(after)}"
                         + self.p.crossing(before, after)),
            before=before.stability, after=after.stability)

    def _mode_change(self, y: np.ndarray, tau: np.ndarray, ds: float,
                     before: BranchPoint, after: BranchPoint) -> BranchEvent | None:
        key = self.p.mode_key
        k0 = key(before)
        bracket = self._bisect(y, tau, ds, lambda pt: key(pt) == k0, before, after)
        if bracket is None:
            return None
        lo, hi = bracket
        value, omega, amp, where = self._located(lo, hi)
        return BranchEvent(
            kind="mode", value=value, omega=omega, amplitude_first_harmonic=amp,
            description=(f"the mode sequence changes {where}: {key(lo)} → {key(hi)} "
                         f"(ω {lo.omega:.5g} → {hi.omega:.5g} rad/s, θm first harmonic "
                         f"{lo.amplitude_first_harmonic:.4g} → "
                         f"{hi.amplitude_first_harmonic:.4g} rad)"),
            before=str(key(lo)), after=str(key(hi)))


class _FailedError(Exception):
    """The corrector failed inside an event search, or a point could not be finished."""


class _SegmentFailedError(ValueError):
    """A segment of the shooting equations fails (a switching moved across a node)."""


_POINT_FAILURES = (_FailedError, _SegmentFailedError)


def _brief(pt: BranchPoint) -> str:
    """``stable``, ``unstable`` or the label's first words (``undetermined``, ...)."""
    if pt.stable is not None:
        return "stable" if pt.stable else "unstable"
    return pt.stability.split(":")[0]


# =========================================================================== the entry point
def continuation(params: EHAParameters, config: str, field: str, start: float, stop: float,
                 method: str = "df", *, nonlinearities: Any = None, cut: str = "backlash",
                 complex_df: bool = True, which: int = 0, points: int = 100,
                 max_step: float | None = None, max_points: int | None = None,
                 n_harmonics: int | None = None, max_harmonics: int = 60,
                 orbit_start: Any = None,
                 progress: Callable[[int, float], None] | None = None) -> Branch:
    """Follow a limit cycle of ``config`` as ``field`` moves from ``start`` to ``stop``.

    Pseudo-arclength continuation (module docstring) of the describing function's cycles
    (``method="df"``), of the exact harmonic balance (``"hb"``) or of the exact periodic
    orbits (``"exact"``), with folds, births at the linear stability boundary, stability
    changes and mode-sequence changes located on the way.

    Parameters
    ----------
    params : EHAParameters
        The other parameters (the field's own value in them is not used).
    config : {"speed", "conventional", "mil"}
        (``"conventional"`` or ``"mil"`` for ``"exact"``.)
    field : str
        A numeric field of :class:`~eha_lti.parameters.EHAParameters` (not a reading).
    start, stop : float
        The range [the field's unit], ``start != stop`` (either order): the branch starts
        at ``start``, from the cycle found there, and runs towards ``stop``.
    method : {"df", "hb", "exact"}
    nonlinearities : Nonlinearities, optional
        The exact orbits' nonlinearities (default all on, as
        :func:`eha_lti.simulate.simulate`); ``"df"`` and ``"hb"`` take one at its cut.
    cut : {"backlash", "friction", "coulomb"}
        The describing function's cut (:func:`eha_lti.limit_cycles.limit_cycles`).
    complex_df : bool
        At the backlash: the complex describing function (default) or the paper's real
        Eq. (4) of [1].
    which : int
        Which of the cycles at ``start`` to follow (0-based, by increasing amplitude).
    points : int
        The number of points across the range where the branch crosses it monotonically
        (>= 2): the largest step of ``t`` is ``1/(points - 1)``.  Folds and steep parts
        add points.
    max_step : float, optional
        The largest step of ``t`` instead (in (0, 1]).
    max_points : int, optional
        The most points (default ``10·points``, at least 50).
    n_harmonics : int, optional
        ``"hb"``: continue at this count of odd harmonics even if the balance has not
        converged in the count at the start (default: the converged count).
    max_harmonics : int
        ``"hb"``: the largest count tried at the start.
    orbit_start : {"df", "simulation"}, array or mapping, optional
        ``"exact"``: the start of :func:`eha_lti.periodic.periodic_orbit` at ``start``
        (default: the describing function's cycle with the backlash, else or failing that
        a simulation from rest).  A state reaches an orbit those starts miss (an unstable
        one, or a stable one coexisting with rest).
    progress : callable, optional
        Called as ``progress(n_points, value)`` after every point.

    Returns
    -------
    Branch
        ``found=False`` with the reason when there is no cycle at the start.

    Raises
    ------
    UserInputError
        A bad argument: an unknown or non-numeric field, ``start == stop``, a value the
        field does not accept, an unknown method, config or cut.

    Examples
    --------
    The conventional loop's describing-function branch, from six times Table 2's gain
    down: the unstable cycle grows, folds where the first cycle appears, and the stable
    one grows without bound at the gain margin:

    >>> from eha_lti import EHAParameters
    >>> from eha_lti.continuation import continuation
    >>> br = continuation(EHAParameters(), "conventional", "KposConv", 4.5e5, 2.5e5,
    ...                   points=30)
    >>> [(e.kind, round(e.value / 7.5e4, 4)) for e in br.events]
    [('fold', 4.0127), ('birth', 4.0629)]
    >>> br.events[0].before, br.events[0].after, br.events[1].side
    ('unstable', 'stable', 'below')

    No cycle at the start is an answer:

    >>> none = continuation(EHAParameters(), "conventional", "KposConv", 1e5, 2e5)
    >>> none.found, none.reason
    (False, 'no branch at the start: no describing-function limit cycle at KposConv = 100000')
    """
    t_begin = time.perf_counter()
    base = check_params(params)
    method = check_choice("method", method, METHODS)
    config = check_config(config, SIMULATED_CONFIGS if method == "exact" else CONFIGS)
    axis = _check_axis(base, field, start, stop)
    cut = check_choice("cut", cut, NONLINEARITY_CUTS)
    check_cut(config, cut)
    complex_df = check_bool("complex_df", complex_df)
    which = check_int("which", which, 0)
    points = check_int("points", points, 2)
    h = (1.0 / (points - 1) if max_step is None else
         check_number("max_step", max_step, low=0.0, low_open=True, high=1.0))
    max_points = (max(50, 10 * points) if max_points is None
                  else check_int("max_points", max_points, 2))
    max_harmonics = check_int("max_harmonics", max_harmonics, 1)
    if n_harmonics is not None:
        n_harmonics = check_int("n_harmonics", n_harmonics, 1)
    if method != "exact" and orbit_start is not None:
        raise UserInputError(f"orbit_start applies to method='exact'; got method={method!r}")
    if method != "exact" and nonlinearities is not None:
        raise UserInputError(f"nonlinearities applies to method='exact'; method={method!r} "
                             f"takes the one nonlinearity at its cut (cut={cut!r})")
    if method == "hb" and cut != "backlash":
        raise UserInputError(f"method='hb' balances the backlash loop: cut must be "
                             f"'backlash'; got {cut!r}")
    if field in CONTROLLER_FIELDS and config not in CONTROLLER_FIELDS[field]:
        warnings.warn(f"field: {field} is not used by the {config} loop (only by "
                      f"{', '.join(CONTROLLER_FIELDS[field])}): the branch will be flat",
                      UserWarning, stacklevel=2)
    q0 = axis.params(base, 0.0)

    def result(found: bool, reason: str, trace: _Trace | None = None,
               notes: tuple[str, ...] = (), n_h: int | None = None, nl: str = "") -> Branch:
        return Branch(method=method, config=config, field=axis.field, unit=axis.unit,
                      start=axis.start, stop=axis.stop, log_scale=axis.log,
                      cut="" if method == "exact" else cut, nonlinearities=nl, found=found,
                      points=tuple(trace.points) if trace else (),
                      events=tuple(trace.events) if trace else (), reason=reason,
                      parameters=q0, n_harmonics=n_h,
                      wall_time=time.perf_counter() - t_begin, notes=notes)

    if method == "exact":
        return _exact_branch(base, config, axis, nonlinearities, h, max_points, progress,
                             result, orbit_start)
    if cut == "backlash" and q0.b <= 0:
        raise UserInputError("the backlash half-width b must be > 0 [rad] at the start for "
                             f"a describing-function branch (b = {q0.b!r})")
    cycles = limit_cycles(q0, config, complex_df, cut=cut)
    at = axis.text(axis.start)
    if not cycles:
        return result(False, f"no branch at the start: no describing-function limit cycle "
                             f"at {at}")
    if which >= len(cycles):
        return result(False, f"no branch at the start: {len(cycles)} describing-function "
                             f"limit cycle(s) at {at}, none numbered {which}")
    cyc = cycles[which]
    note = (f"{len(cycles)} describing-function cycle(s) at {at}; following number {which}: "
            f"amplitude {cyc.amplitude:.4g}, ω = {cyc.omega:.4g} rad/s")
    if method == "df":
        df = _DFProblem(base, config, cut, axis, complex_df)
        y0 = np.array([df.u0_of(cyc.amplitude, q0), math.log(cyc.omega), 0.0])
        trace = _Tracer(df, h, max_points, progress).run(y0)
        return result(True, trace.reason, trace, (note,))
    # harmonic balance
    L0 = open_loop(q0, config, "backlash")
    hb = (harmonic_balance(L0, q0.b, cyc.omega, cyc.amplitude, max_harmonics=max_harmonics)
          if n_harmonics is None else
          harmonic_balance(L0, q0.b, cyc.omega, cyc.amplitude, n_harmonics=n_harmonics))
    if not hb.solved or (n_harmonics is None and not hb.converged):
        return result(False, f"no branch at the start: no converged harmonic balance from "
                             f"the describing-function cycle at {at} ({hb.reason})",
                      notes=(note,))
    notes = (note, f"harmonic balance at the start: {hb.reason}; continued at "
                   f"{hb.n_harmonics} odd harmonics")
    problem = _HBProblem(base, config, axis, hb.harmonics, tol=1e-10,
                         check_count=max(1, points // 4))
    y0 = problem.pack(hb.omega, hb.coefficients, 0.0)
    trace = _Tracer(problem, h, max_points, progress).run(y0)
    return result(True, trace.reason, trace, notes, hb.n_harmonics)


def loop_continuation(L: Any, nonlinearity: Any, start: float, stop: float, amplitude: float,
                      omega: float, *, points: int = 100, max_step: float | None = None,
                      max_points: int | None = None,
                      progress: Callable[[int, float], None] | None = None) -> Branch:
    """Follow a describing-function limit cycle of any SISO loop as its gain ``K`` moves.

    The branch of ``1 + N(A)·K·L(jω) = 0`` from the cycle ``(amplitude, omega)`` at
    ``K = start`` towards ``K = stop``, by the corrector of :func:`continuation` (module
    docstring), each point labelled by :func:`eha_lti.limit_cycles.limit_cycle_at` on
    ``K·L``.  The branch ends at the end of the range, where it turns back past ``start``,
    or where the amplitude leaves ``1e-6 ... 1e6`` times its start value.

    Parameters
    ----------
    L : control.LTI
        SISO continuous-time loop, closing as ``1 + N·K·L = 0``.
    nonlinearity : callable or DescribingFunctionNonlinearity
        ``N(A)`` (:func:`eha_lti.limit_cycles.as_df`).
    start, stop : float
        The gain range [-], both > 0, ``start != stop``.
    amplitude, omega : float
        A solution at ``K = start`` [amplitude units], [rad/s], e.g. from
        :func:`eha_lti.limit_cycles.find_limit_cycles` on ``start·L``; it is refined.
    points, max_step, max_points, progress
        As :func:`continuation`.

    Returns
    -------
    Branch
        ``method="df"``, ``config="loop"``, ``field="K"``; ``found=False`` when the start
        does not refine to a solution.

    Examples
    --------
    A backlash of half-width 0.1 around ``K/(s(s+1)(s+2))``: from the unstable cycle at
    ``K = 4`` the branch grows, folds where the cycles are born in pairs, and comes back
    as the stable cycle:

    >>> import control
    >>> import numpy as np
    >>> from eha_lti.continuation import loop_continuation
    >>> from eha_lti.limit_cycles import backlash_df_callable, find_limit_cycles
    >>> L = control.tf([1.0], [1.0, 3.0, 2.0, 0.0])
    >>> N = backlash_df_callable(0.1)
    >>> small = find_limit_cycles(4 * L, N, 0.1 * (1 + np.logspace(-6, 3, 400)),
    ...                           np.logspace(-2, 1, 400))[0]
    >>> br = loop_continuation(L, N, 4.0, 3.0, small.amplitude, small.omega, points=20)
    >>> [(e.kind, round(e.value, 4), e.before, e.after) for e in br.events]
    [('fold', 3.3428, 'unstable', 'stable')]
    >>> br.reason
    'turned back and left the range at its start, K = 4'
    """
    t_begin = time.perf_counter()
    try:
        Lss = as_siso_ss(L)
    except TypeError as err:
        raise UserInputError(f"L: {err}") from None
    N = as_df(nonlinearity)
    lo = check_number("start", start, low=0.0, low_open=True)
    hi = check_number("stop", stop, low=0.0, low_open=True)
    if lo == hi:
        raise UserInputError(f"start and stop must differ (a range of zero length); got "
                             f"K = {lo:g} for both")
    a0 = check_number("amplitude", amplitude, low=0.0, low_open=True)
    w0 = check_number("omega", omega, low=0.0, low_open=True, unit="rad/s")
    points = check_int("points", points, 2)
    h = (1.0 / (points - 1) if max_step is None else
         check_number("max_step", max_step, low=0.0, low_open=True, high=1.0))
    max_points = (max(50, 10 * points) if max_points is None
                  else check_int("max_points", max_points, 2))
    axis = _Axis("K", "-", lo, hi, abs(math.log10(hi / lo)) > 1.0)
    problem = _LoopProblem(Lss, N, axis, a0)
    y0 = np.array([math.log(a0), math.log(w0), 0.0])
    step = _correct(problem, y0, None, fixed_t=True)

    def result(found: bool, reason: str, trace: _Trace | None = None) -> Branch:
        return Branch(method="df", config="loop", field="K", unit="-", start=lo, stop=hi,
                      log_scale=axis.log, cut="", nonlinearities="", found=found,
                      points=tuple(trace.points) if trace else (),
                      events=tuple(trace.events) if trace else (), reason=reason,
                      parameters=None, wall_time=time.perf_counter() - t_begin)

    if not step.ok:
        return result(False, f"no branch at the start: (amplitude, omega) = ({a0:g}, "
                             f"{w0:g}) does not refine to a solution at K = {lo:g}")
    trace = _Tracer(problem, h, max_points, progress).run(step.y)
    return result(True, trace.reason, trace)


def _orbit_point(axis: _Axis, t: float, o: Any) -> BranchPoint:
    """A branch point from a :class:`~eha_lti.periodic.PeriodicOrbit`."""
    others = np.asarray(o.multipliers[o.neutral:])
    top = float(np.max(np.abs(others))) if others.size else 0.0
    verdict = "undetermined" if o.stable is None else "stable" if o.stable else "unstable"
    if o.stable is False and o.attracting_apart_from_drift:
        verdict += " only through a nearly neutral drift (sustained in practice)"
    modes = ", ".join(sorted(o.mode_fractions))
    label = (f"{verdict} (largest non-neutral |μ| = {top:.4g}; {o.impacts} impacts per "
             f"period; modes {modes})")
    extra = {"period": o.period, "multipliers": list(o.multipliers), "neutral": o.neutral,
             "largest_multiplier": top, "impacts": o.impacts, "returns": o.returns,
             "mode_fractions": dict(o.mode_fractions), "modes": [m.mode for m in o.modes],
             "state": dict(zip(o.state_names, o.state.tolist(), strict=False))}
    return BranchPoint(value=axis.value(t), omega=o.omega,
                       amplitude_first_harmonic=o.amplitude_first_harmonic,
                       amplitude_half_ptp=o.amplitude_half_ptp, residual=o.residual,
                       stable=o.stable, stability=label, extra=extra)


def _mode_key(pt: BranchPoint) -> str:
    return (f"{pt.extra['impacts']} impacts, modes "
            f"{', '.join(sorted(pt.extra['mode_fractions']))}")


# How many halvings of a step bracket an exact orbit's mode or stability change, and
# Brent's tolerance on its folds (relative to the step): each evaluation is an orbit.
_EXACT_BISECTIONS = 2
_EXACT_FOLD_XTOL = 1e-3
# The step of t of the forward difference ∂H/∂t of the shooting equations.
_EXACT_DT = 1e-6
# A branch whose last points moved t by less than this fraction of its largest step stalls:
# the next point is solved afresh.
_STALL_POINTS = 6
_STALL_FRACTION = 0.05
# The shortest step along the curve (in the weighted unknowns) before a step is solved
# afresh by periodic_orbit, and that solve's Newton iterations: from the previous orbit it
# converges in 1-3; one that needs more has lost the orbit.
_EXACT_DS_MIN = 1e-2
_EXACT_NEWTON_ITERATIONS = 6
# The corrector's iterations on the shooting equations: Newton from the predictor converges
# in 1-3 where they are smooth.
_EXACT_CORRECTOR_ITERATIONS = 5
# The nodes are placed again once a switching has come within this fraction of the
# distance from a node it was placed at (periodic_orbit's own rule): a predictor step
# moving it farther would take it across the node.
_EXACT_CLEARANCE = 0.25


class _ExactProblem(_Problem):
    """The multiple-shooting equations of :class:`eha_lti.periodic.ShootingEquations` with
    the parameter: ``y = (w·x, t)``, ``x`` the shooting unknowns weighted so that a change of
    the orbit's shape, of its period and of ``t`` weigh alike in the arclength (the nodes'
    coordinates by ``1/√(their number)``, the period by ``1/T`` at the start)."""

    method = "exact"
    tol = 1e-10
    bisections = _EXACT_BISECTIONS
    brackets = True
    fold_xtol = _EXACT_FOLD_XTOL
    ds_min = _EXACT_DS_MIN
    max_iterations = _EXACT_CORRECTOR_ITERATIONS

    def __init__(self, base: EHAParameters, axis: _Axis, eq: Any, T_ref: float,
                 h: float) -> None:
        self.base, self.axis, self.T_ref, self.h = base, axis, T_ref, h
        self.restarts = 0
        self.history: list[tuple[float, float]] = []
        self.meshes = 0
        self._last: tuple[bytes, BranchPoint] | None = None
        self._use(eq)

    def _use(self, eq: Any) -> None:
        self.eq = eq
        x = eq.unknowns
        self.n = x.size
        i_T = eq.period_index
        self.w = np.ones(self.n)
        self.w[:i_T] = 1.0 / math.sqrt(i_T)
        self.w[i_T] = 1.0 / self.T_ref
        self.i_T = i_T
        self.key: str | None = None  # the mode sequence the nodes were placed on
        self.meshes += 1
        self._memo: dict[bytes, tuple[np.ndarray, np.ndarray | None]] = {}
        self._jt: tuple[float, np.ndarray] | None = None

    def y_of(self, x: np.ndarray, t: float) -> np.ndarray:
        return np.concatenate([x * self.w, [t]])

    def q(self, t: float) -> EHAParameters:
        return self.axis.params(self.base, t)

    def _residual(self, x: np.ndarray, t: float) -> np.ndarray:
        r = self.eq.residual(x, self.q(t))
        if r is None:
            raise _SegmentFailedError(self.eq.reason)
        return r

    def _linearised(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``H(y)`` and, where every mode is affine, ``∂H/∂x`` from the same integration
        (so that each corrector iteration integrates the period once)."""
        key = y.tobytes()
        if key not in self._memo:
            if len(self._memo) > 8:
                self._memo.clear()
            x, t = y[:-1] / self.w, float(y[-1])
            if self.eq.affine:
                both = self.eq.linearise(x, self.q(t))
                if both is None:
                    raise _SegmentFailedError(self.eq.reason)
                self._memo[key] = (both[0], both[1] / self.w[None, :])
            else:
                self._memo[key] = (self._residual(x, t), None)
        return self._memo[key]

    def residual(self, y: np.ndarray) -> np.ndarray:
        return self._linearised(y)[0]

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """``[H_x  H_t]``; ``H_t`` by a forward difference, taken once per correction (at
        the predicted point) and fresh for every tangent."""
        t = float(y[-1])
        r0, Jx = self._linearised(y)
        if Jx is None:
            Jx_raw = self.eq.jacobian(y[:-1] / self.w, self.q(t))
            if Jx_raw is None:
                raise _SegmentFailedError(self.eq.reason)
            Jx = Jx_raw / self.w[None, :]
        if self._jt is None:
            self._jt = (t, self._t_column(y, r0))
        return np.column_stack([Jx, self._jt[1]])

    def begin_correction(self) -> None:
        self._jt = None

    def fresh_jacobian(self, y: np.ndarray) -> np.ndarray:
        self._jt = None
        return self.jacobian(y)

    def _t_column(self, y: np.ndarray, r0: np.ndarray) -> np.ndarray:
        x, t = y[:-1] / self.w, float(y[-1])
        # a switching next to a node's time can move across it with t: the other side,
        # then smaller steps
        for dt in (_EXACT_DT, -_EXACT_DT, 1e-2 * _EXACT_DT, -1e-2 * _EXACT_DT):
            try:
                r1 = self.eq.residual(x, self.q(t + dt))
            except UserInputError:  # a value the field does not take
                continue
            if r1 is not None:
                return (r1 - r0) / dt
        raise _SegmentFailedError(self.eq.reason)

    def norm(self, r: np.ndarray) -> float:
        return max(self.eq.defect(r), float(np.max(np.abs(r[self.i_T:]))))

    def point(self, y: np.ndarray) -> BranchPoint:
        t = float(y[-1])
        o = self.eq.orbit(y[:-1] / self.w, self.q(t))
        if not o.found:
            raise _FailedError(o.reason)
        pt = _orbit_point(self.axis, t, o)
        if self.key is None:
            self.key = _mode_key(pt)
        self._last = (y.tobytes(), pt)
        return pt

    def mode_key(self, pt: BranchPoint) -> str | None:
        return _mode_key(pt)

    def crossing(self, before: BranchPoint, after: BranchPoint) -> str:
        unstable = after if before.stable else before
        mult = np.asarray(unstable.extra["multipliers"][unstable.extra["neutral"]:])
        if before.stable is None or after.stable is None or not mult.size:
            return ""
        mu = complex(mult[np.argmax(np.abs(mult))])
        if abs(mu.imag) > 1e-9 * abs(mu):
            return (f" (a complex pair of multipliers, |μ| = {abs(mu):.4g} on the unstable "
                    f"side: a torus bifurcation)")
        if mu.real < 0:
            return f" (a real multiplier through -1, μ = {mu.real:.4g}: period doubling)"
        return (f" (a real multiplier through +1 with no fold, μ = {mu.real:.4g}: a branch "
                f"point, where other orbits branch off)")

    def _point_at(self, y: np.ndarray) -> BranchPoint:
        """:meth:`point`, the last one's if ``y`` is where it was taken."""
        if self._last is not None and self._last[0] == y.tobytes():
            return self._last[1]
        return self.point(y)

    def _switch(self, eq: Any, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Go on with the equations ``eq`` (new nodes, or another orbit's) from their
        solution at ``t``: the corrected point and the Jacobian's null vector there, not
        oriented.  Where they do not solve, the equations there were are kept and
        :class:`_FailedError` raised."""
        old = self.eq, self.key, self.meshes
        try:
            self._use(eq)
            step = _correct(self, self.y_of(eq.unknowns, t), None, fixed_t=True)
            if not step.ok:
                raise _FailedError("the orbit does not solve its new equations")
            v = np.linalg.svd(self.fresh_jacobian(step.y))[2][-1]
        except (*_POINT_FAILURES, np.linalg.LinAlgError) as exc:
            self._use(old[0])
            self.key, self.meshes = old[1], old[2]
            raise _FailedError(str(exc)) from exc
        return step.y, v

    def restart(self, y: np.ndarray, tau: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, BranchPoint] | None:
        """Where the corrector fails (a switching moves across a node within a step) or
        the branch stalls, a step of ``h`` in ``t`` (half of it if that fails) solved afresh
        by :func:`~eha_lti.periodic.periodic_orbit` from this orbit's section state, and the
        continuation resumed on that orbit's equations."""
        from .periodic import ShootingEquations, periodic_orbit

        t0 = float(y[-1])
        direction = 1.0 if tau[-1] >= 0 else -1.0
        last = self._point_at(y)
        state = np.array(list(last.extra["state"].values()))
        period = float(last.extra["period"])
        for step in (self.h, 0.5 * self.h):
            t1 = min(max(t0 + direction * step, 0.0), 1.0)
            if t1 == t0:
                return None
            q1 = self.q(t1)
            try:
                o = periodic_orbit(q1, self.eq.config, self.eq.nl, start=state,
                                   max_transient=min(30.0, 30.0 * period),
                                   max_iterations=_EXACT_NEWTON_ITERATIONS)
            except UserInputError:
                continue
            if not (o.found and o.residual <= 1e-9):
                continue
            try:
                y1, v = self._switch(ShootingEquations(o, q1), t1)
                pt = self.point(y1)
            except _POINT_FAILURES:
                continue
            self.key = _mode_key(pt)
            self.restarts += 1
            self.history = []
            return y1, (v if v[-1] * direction >= 0 else -v), pt
        return None

    def rebase(self, y: np.ndarray, tau: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray] | None:
        """New nodes when a switching has come near one, or the mode sequence has changed
        since they were placed (the new tangent oriented as the old one in the period and
        the parameter, the unknowns the meshes share)."""
        x, t = y[:-1] / self.w, float(y[-1])
        q = self.q(t)
        pt_key = _mode_key(self._point_at(y))
        if pt_key == self.key and not self.eq.crowded(x, q, _EXACT_CLEARANCE):
            return None
        old_T, old_t = float(tau[self.i_T]), float(tau[-1])
        try:
            y1, v = self._switch(self.eq.remeshed(x, q), t)
        except _FailedError:  # keep the nodes there were
            return None
        self.key = pt_key
        dot = float(v[self.i_T] * old_T + v[-1] * old_t)
        if abs(dot) < 1e-12:
            dot = float(v[-1] * old_t)
        return y1, (v if dot >= 0 else -v)

    def stall(self, y: np.ndarray) -> str | None:
        """Where the orbits keep changing while ``t`` stalls (the last ``_STALL_POINTS``
        points span less than ``_STALL_FRACTION`` of a step): what it looks like, or None."""
        i_T = self.i_T
        self.history.append((float(y[-1]), float(y[i_T] / self.w[i_T])))
        if len(self.history) < _STALL_POINTS:
            return None
        t, T = np.array(self.history[-_STALL_POINTS:]).T
        if float(np.ptp(t)) >= _STALL_FRACTION * self.h:  # (through a fold t turns back)
            return None
        f = self.axis.field
        v0, v1 = self.axis.value(t[0]), self.axis.value(t[-1])
        what = (f"the branch stalls at {f} = {v1:.7g}: over its last {_STALL_POINTS} points "
                f"{f} moved from {v0:.7g} while the period went from {T[0]:.4g} to "
                f"{T[-1]:.4g} s")
        if np.all(np.diff(T) > 0) and T[-1] > 1.1 * T[0]:
            what += (" and keeps growing: the orbit approaches one of infinite period (a "
                     "homoclinic connection to an equilibrium)")
        return what


def _exact_branch(base: EHAParameters, config: str, axis: _Axis, nonlinearities: Any,
                  h: float, max_points: int, progress: Any, result: Any,
                  orbit_start: Any = None) -> Branch:
    """Pseudo-arclength continuation of the exact orbits on their multiple-shooting
    equations: the module docstring, "Exact orbits"."""
    from .model import as_nonlinearities
    from .periodic import ShootingEquations, periodic_orbit

    config = check_config(config, SIMULATED_CONFIGS)
    nl = as_nonlinearities(nonlinearities)
    names = ",".join(nl.names())
    q0 = axis.params(base, 0.0)
    starts: list[tuple[Any, str]] = (
        [(orbit_start, "the given start")] if orbit_start is not None else
        [("df", "the describing function's cycle")] * bool(nl.backlash and q0.b > 0)
        + [("simulation", "a simulation from rest")])
    for start_as, text in starts:
        first, tried = periodic_orbit(q0, config, nl, start=start_as), text
        if first.found:
            break
    if not first.found:
        return result(False, f"no branch at the start: no periodic orbit at "
                             f"{axis.text(axis.start)} ({first.reason})", nl=names)
    notes: tuple[str, ...] = (
        f"the orbit at {axis.text(axis.start)} from {tried}: ω = {first.omega:.6g} rad/s, "
        f"{first.impacts} impacts per period",
        "pseudo-arclength continuation on the multiple-shooting equations (unstable orbits "
        "and folds followed; nodes placed again where a switching nears one)")
    problem = _ExactProblem(base, axis, ShootingEquations(first, q0), first.period, h)
    y0 = problem.y_of(problem.eq.unknowns, 0.0)
    step = _correct(problem, y0, None, fixed_t=True)
    if not step.ok:
        return result(False, f"no branch at the start: the orbit at {axis.text(axis.start)} "
                             f"does not solve its own shooting equations", nl=names)
    try:
        trace = _Tracer(problem, h, max_points, progress).run(step.y)
    except (_FailedError, _SegmentFailedError) as exc:
        return result(False, f"no branch at the start: {exc}", nl=names)
    notes += (f"{problem.meshes} placement(s) of the shooting nodes; {problem.restarts} "
              f"step(s) solved afresh by periodic_orbit where the equations are not smooth "
              f"in the parameter",)
    return result(True, trace.reason, trace, notes, nl=names)
