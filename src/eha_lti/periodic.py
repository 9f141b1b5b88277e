"""Exact periodic orbits of the non-smooth actuator and of Lur'e loops, with their stability.

:func:`periodic_orbit` finds the limit cycle of the nonlinear actuator of
:func:`eha_lti.simulate.simulate` (the same equations and parameters) by shooting on a
Poincaré section; :func:`loop_periodic_orbit` does the same for a linear loop ``L`` closed
through an ideal relay or a play operator (the model of the describing function).  Both
return a :class:`PeriodicOrbit`: period, section state, Floquet multipliers with the neutral
ones identified, a stability verdict, one period of the motion and its modes.

One concern, one module: the shooting engine (transient, period detection, multiple
shooting, monodromy and its neutral directions) is shared by the two systems, the actuator
and the Lur'e loop, and is the bulk of the module; split across modules it would have to
export its intermediate classes.  The compiled mode equations live in
:mod:`eha_lti._orbit_kernel`.

The method
----------
*Modes and switchings.*  The actuator's right-hand side is smooth inside each *mode*: the
backlash in the gap (``θp`` frozen, no pump torque or flow) or in contact at the ``+b`` or
``-b`` face (play operator: contact at ``+b`` while ``ωm >= 0``, at ``-b`` while
``ωm <= 0``); the motor sliding (Coulomb torque ``±TDB``) or stuck (``ωm = 0``); the load
sliding (Chinniah friction of Eqs. (1)-(3) of [1] with the sign of the mode) or stuck
(``ẋ = 0``).  Every switching is an affine guard reaching 0: impact when ``θm - θp``
reaches ``±b`` in the gap; release when ``ωm`` reaches 0 in contact; stick when a velocity
reaches 0 with the drive at rest within the static friction (``TDB``, ``a3``), slip
otherwise; break-away when the drive at rest reaches the static friction.  A motor at rest
against a face stays there while it can move neither on (pushing the pump, ``T_c > TDB``)
nor back (into the gap, with the torque of the gap); with the Coulomb friction off this is
the sliding (Filippov) motion at the face that the fixed-step kernel of
:func:`~eha_lti.simulate.simulate` approximates by chattering.  The Karnopp bands and the
"reversal within one step" rule of the simulation are numerical devices of its fixed step;
the orbits here use the ideal switching conditions, and the tests show the simulation
converging to them as its ``dt`` shrinks.

*Integration.*  Each mode is integrated by classical RK4 with the fixed step ``step``,
compiled (:mod:`eha_lti._orbit_kernel`); a switching inside a step is the root ``τ`` of
``g(RK4(y, τ))``, found to ``1e-15`` of the step, and the next step starts from it.  The
state at every switching, hence every flow map, is then a smooth function of the initial
state (to the roundoff of the root), which is what Newton's method needs; the period
converges as ``step⁴`` (tests: 2.9e-9 s, then 1.9e-10 s per halving from 2e-5 s for the
MIL backlash cycle).  The Lur'e loops are linear between switchings: they are propagated
exactly (``scipy.linalg.expm`` of the mode's augmented matrix, the states balanced first)
and their switchings located on the exact trajectory (Brent's method, ``1e-15`` of the
grid step).

*Section, transient, Newton.*  The Poincaré section is a switching event (default: the
impact at the ``+b`` face, ``"impact+"``).  From the start a transient is integrated until
the states at the section crossings repeat (``k`` crossings per period, found as the
smallest shift that repeats to ``1e-5`` of the states' ranges).  The orbit is then solved
by *multiple shooting*: nodes in the middle of every smooth segment of that period (and
more in the long ones: no node-to-node interval longer than ``T/16``), the unknowns being
the free coordinates of each node (``θp`` is not free in contact, nor a stuck velocity)
and ``T``; the equations say that each segment's flow ends at the next node, with one
phase condition on the flow and one per exact symmetry (below), so that a family of
orbits is not a singular system.  A single shot over the whole period would lose
accuracy: the gap phases amplify perturbations (the motor in the gap escapes at
``+52.2 1/s``) before the contacts contract them, so that one period of the describing
function's loop integrated in one piece returns to its start only within ``1e-9`` where
its segments close to ``1e-13`` (the ``notes`` give that figure for each orbit).
Newton's method uses the exact Jacobians of the segment maps where every mode is affine
(mode exponentials and saltation matrices ``S = I + (f⁺ - f⁻) aᵀ/(a·f⁻)`` at the
switchings [2]): always for the loops, and for the actuator without the Chinniah friction
and with constant chamber volumes (``exact_jacobian``; the exact flow's Jacobian, within
``O(step⁴)`` of the integration's); otherwise forward differences of the segment maps
(step ``1e-7`` of each coordinate's half range: the maps are smooth).  A step that does not
reduce the largest defect is halved.
``residual`` is that largest defect, relative to the half ranges.

*Multipliers.*  The monodromy matrix ``M`` at node 0 (in the longest segment of the mode
with most free coordinates, in the middle, so that no switching crosses ``t = T``) is the
product of the segment Jacobians: exact for the loops and for the actuator's affine
modes; otherwise central differences at ``2e-5`` of the ranges, with a second pair at
``1e-5`` and Richardson's extrapolation in the segments where ``J f(start) = f(end)`` (an
identity of every flow map) fails by more than ``1e-8`` (a nearly grazing switching).
Its eigenvalues are the Floquet multipliers.  Neutral directions are known exactly (and
held ``M v = v`` in ``symmetry_residual``):

(a) the flow ``f(y)`` (the trivial multiplier 1);
(b) ``θm`` and ``θp`` shifted together: they enter the dynamics only through ``θm - θp``;
(c) in the MIL loop with an integrating Ginner (``ginner`` ``"printed"`` or ``"pi"``),
    ``ż_inner = ωm - (A/Dp)ẋ``, so ``z_inner - θm + (A/Dp)x`` is conserved in every mode;
    with constant chamber volumes ``x`` and ``z_inner`` enter the equations only through
    ``-KposMIL·x + σ·Pinner·z_inner``, so shifting them with
    ``KposMIL·δx = σ·Pinner·δz_inner`` maps orbits to orbits (the closed loop's structural
    pole at ``s = 0``).  With ``z_inner`` unused (the conventional loop, or
    ``ginner="gain"``) ``z_inner`` alone is neutral.  For a loop: the equilibrium shifts
    ``(δx, δu)`` with ``A·δx + B·δu = 0`` and ``C·δx + (1 + D)·δu = 0``.

Variable chamber volumes make ``x`` enter the chamber stiffness: (c) is then only *nearly*
neutral, and the conserved quantity makes the orbits drift, if at all, along (c) with
``θm`` and ``θp`` carried so as to keep it.  Newton then solves for the orbit up to a
drift along that direction (an unknown of the equations), and moves along it to where the
drift vanishes (the drift changes by ``μ - 1`` per unit along it, ``μ`` its multiplier);
what is left of the drift is reported in ``drift``.

The matrix is reduced on the complement of the exact neutral directions (orthonormal
basis, scaled coordinates); the eigenvalues of that block are the non-neutral multipliers,
and the orbit is stable when all of them have ``|μ| < 1``.  Multipliers at 0 come from
phases that end on a constraint (a contact released at ``ωm = 0``, a stick at zero
velocity): the direction they lose is not recovered.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME Dynamic Systems and Control Conference, DSCC2009-2586,
   Hollywood CA, 2009.
.. [2] M. di Bernardo, C. J. Budd, A. R. Champneys and P. Kowalczyk, *Piecewise-smooth
   Dynamical Systems: Theory and Applications*, Springer, 2008 (§2.5: Poincaré maps and
   saltation matrices of switched systems).
.. [3] Ya. Z. Tsypkin, *Relay Control Systems*, Cambridge University Press, 1984
   (the exact period of relay oscillations).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from . import _kernel as _k
from . import _orbit_kernel as _ok
from ._validation import (
    UserInputError,
    check_bool,
    check_choice,
    check_int,
    check_number,
    check_real_array,
    json_ready,
)
from .configs import SIMULATED_CONFIGS, check_config
from .describing import BacklashNonlinearity, CoulombNonlinearity, PlayOperator
from .io import write_atomic_with
from .limit_cycles import find_limit_cycles, limit_cycles
from .model import STATE_NAMES, Nonlinearities, divergence_bounds, kernel_arrays
from .parameters import EHAParameters, check_params
from .simulate import SimulationDiverged, simulate
from .stability import as_siso_ss

__all__ = [
    "SECTIONS",
    "ModeInterval",
    "Play",
    "PeriodicOrbit",
    "Relay",
    "ShootingEquations",
    "loop_periodic_orbit",
    "periodic_orbit",
]

#: Poincaré sections of the actuator: the switching events that define them.
SECTIONS = ("impact+", "impact-", "load_breakaway+", "load_breakaway-", "motor_breakaway+",
            "motor_breakaway-")
_SECTION_GUARD = {"impact+": _ok.G_IMPACT_POS, "impact-": _ok.G_IMPACT_NEG,
                  "load_breakaway+": _ok.G_LOAD_UP, "load_breakaway-": _ok.G_LOAD_DOWN,
                  "motor_breakaway+": _ok.G_MOTOR_UP, "motor_breakaway-": _ok.G_MOTOR_DOWN}
# The coordinate each section's guard fixes, and the velocity that is 0 on it.
_SECTION_COORD = {_ok.G_IMPACT_POS: _k.S_TP, _ok.G_IMPACT_NEG: _k.S_TP,
                  _ok.G_LOAD_UP: _k.S_P2, _ok.G_LOAD_DOWN: _k.S_P2,
                  _ok.G_MOTOR_UP: _k.S_IC, _ok.G_MOTOR_DOWN: _k.S_IC}
_SECTION_REST = {_ok.G_LOAD_UP: _k.S_V, _ok.G_LOAD_DOWN: _k.S_V,
                 _ok.G_MOTOR_UP: _k.S_WM, _ok.G_MOTOR_DOWN: _k.S_WM}

# Steps of the finite differences, relative to each coordinate's half range on the orbit.
# A segment map is smooth to the roundoff of its switching instants (about 1e-14 in these
# scaled coordinates), so a forward step of 1e-7 leaves an error of about 1e-7 in the
# Newton Jacobian (enough for convergence).  For the monodromy matrix, central differences
# at 2e-5 (truncation O(h²), roundoff about 1e-9), smaller where a switching met at a shallow
# angle curves the map strongly, extrapolated where needed (MultipleShooting._central).
_NEWTON_FD = 1e-7
_MONODROMY_STEPS = (2e-5, 2e-6, 2e-7, 2e-8)
# A multiplier this close to 1 is reported as nearly neutral (in notes).
_NEARLY_NEUTRAL = 1e-3
# Residual below which Newton with a drift unknown may stop short (the rest is the change of
# the orbit's shape along the nearly neutral direction, removed by moving along it).
_DRIFT_FLOOR = 1e-5
# Rounds of moving along a nearly neutral direction to where the drift vanishes.
_DRIFT_ROUNDS = 6


# =========================================================================== results
@dataclass(frozen=True)
class ModeInterval:
    """One interval of the mode sequence of an orbit.

    Attributes
    ----------
    mode : str
        ``"gap"``, ``"contact+"``, ``"contact-"`` (backlash), with ``", motor stuck"`` /
        ``", load stuck"`` appended (``"moving"`` when nothing else applies); for a relay
        loop ``"relay+"`` / ``"relay-"``.
    t_start, t_end : float
        Start and end [s], from the section.

    Examples
    --------
    >>> from eha_lti.periodic import ModeInterval
    >>> m = ModeInterval("gap", 0.0, 0.25)
    >>> m.as_record()
    {'mode': 'gap', 't_start': 0.0, 't_end': 0.25}
    """

    mode: str
    t_start: float
    t_end: float

    def as_record(self) -> dict[str, Any]:
        """JSON-ready record.

        Examples
        --------
        >>> from eha_lti.periodic import ModeInterval
        >>> sorted(ModeInterval("relay+", 0.0, 1.0).as_record())
        ['mode', 't_end', 't_start']
        """
        return {"mode": self.mode, "t_start": float(self.t_start), "t_end": float(self.t_end)}


@dataclass(frozen=True, eq=False)
class PeriodicOrbit:
    """A periodic orbit found by shooting, or the reason none was found.

    Attributes
    ----------
    config : str
        ``"conventional"`` or ``"mil"`` for the actuator, ``"loop"`` for a Lur'e loop.
    nonlinearities : Nonlinearities or str
        The actuator's nonlinearity set, or the loop's nonlinearity (``"relay(T=1)"``).
    found : bool
        Whether a periodic orbit was found.
    reason : str
        Why not (``""`` when found): ``"motion came to rest"``, ``"diverged: ..."``,
        ``"Newton did not converge: ..."``, ...
    period : float
        ``T`` [s] (``nan`` when not found).
    omega : float
        ``2π/T`` [rad/s].
    state : numpy.ndarray
        State on the section, order ``state_names`` (empty when not found).
    state_names : tuple of str
        :data:`eha_lti.simulate.STATE_NAMES` for the actuator; ``x0 ... x{n-1}`` (the
        loop's states) and ``u`` (the play operator's output) for a loop.
    section : str
        The section's switching event (one of :data:`SECTIONS`; for a loop
        ``"switch+"`` or ``"impact+"``).
    returns : int
        Crossings of the section per period.
    residual : float
        The largest defect of the multiple-shooting equations (a segment's end against the
        next node), each coordinate relative to its half range on the orbit.
    multipliers : numpy.ndarray
        Floquet multipliers (complex): the ``neutral`` ones first, then the others by
        decreasing modulus.
    neutral : int
        How many multipliers are neutral by an exact symmetry (the first ``neutral``).
    neutral_reasons : tuple of str
        The symmetry behind each neutral multiplier.
    stable : bool or None
        Every non-neutral multiplier has ``|μ| < 1``.  ``None`` when not found, or when a
        nearly neutral multiplier lies within the accuracy of the monodromy matrix (ten
        times ``symmetry_residual``) of the unit circle (``notes`` say so).
    symmetry_residual : float
        Largest ``|M v - v|/|v|`` over the neutral directions ``v`` (scaled coordinates):
        how well the computed monodromy matrix honours the exact symmetries.
    monodromy : numpy.ndarray
        The monodromy matrix ``M = ∂y(T)/∂y(0)`` [state units], over the coordinates
        ``monodromy_coordinates`` that are free at ``monodromy_state`` (a point in the middle
        of a smooth segment; ``θp`` is not free in contact, a stuck velocity not while stuck).
    monodromy_state : numpy.ndarray
        The state at which ``monodromy`` is taken (order ``state_names``).
    monodromy_coordinates : tuple of str
        The names of the rows and columns of ``monodromy``.
    t : numpy.ndarray
        Times over one period from the section [s], every integration step and switching.
    theta_m, theta_p : numpy.ndarray
        Motor and pump angles [rad] at ``t`` (for a loop: the nonlinearity's input and
        output).
    states : numpy.ndarray
        Every state at ``t``, shape ``(len(t), len(state_names))``.
    amplitude_first_harmonic : float
        ``|c_1|`` of the Fourier series of ``theta_m`` over the period [rad]: the
        like-for-like partner of a describing-function amplitude.
    amplitude_half_ptp : float
        Half the peak-to-peak excursion of ``theta_m`` [rad].
    modes : tuple of ModeInterval
        The mode sequence over one period.
    mode_fractions : dict
        Time fraction of the period in each mode name [-].
    impacts : int
        Gap-to-contact switchings per period.
    iterations : int
        Newton iterations used.
    step : float
        Integration step [s] (for a loop: the grid on which switchings are searched).
    drift : dict
        Change per period of the states along a nearly neutral direction (the actuator's
        ``(x, z_inner)`` direction with variable chamber volumes), by state name, in the
        states' units: the orbit is periodic up to this drift at the place along the
        direction where the transient left it.  Empty when there is no such direction.
    notes : tuple of str
        Remarks (nearly neutral multipliers, the start used).

    Examples
    --------
    >>> import control
    >>> from eha_lti.periodic import PeriodicOrbit, Relay, loop_periodic_orbit
    >>> orbit = loop_periodic_orbit(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), Relay(1.0))
    >>> isinstance(orbit, PeriodicOrbit), orbit.found, orbit.stable, orbit.neutral
    (True, True, True, 1)
    >>> round(orbit.period, 6), orbit.impacts, [m.mode for m in orbit.modes]
    (4.551071, 0, ['relay+', 'relay-'])
    """

    config: str
    nonlinearities: Any
    found: bool
    reason: str = ""
    period: float = math.nan
    omega: float = math.nan
    state: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    state_names: tuple[str, ...] = ()
    section: str = ""
    returns: int = 0
    residual: float = math.nan
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex), repr=False)
    neutral: int = 0
    neutral_reasons: tuple[str, ...] = ()
    stable: bool | None = None
    symmetry_residual: float = math.nan
    monodromy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    monodromy_state: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    monodromy_coordinates: tuple[str, ...] = ()
    t: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    theta_m: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    theta_p: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    amplitude_first_harmonic: float = math.nan
    amplitude_half_ptp: float = math.nan
    modes: tuple[ModeInterval, ...] = field(default=(), repr=False)
    mode_fractions: dict[str, float] = field(default_factory=dict)
    impacts: int = 0
    iterations: int = 0
    step: float = math.nan
    drift: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def as_record(self) -> dict[str, Any]:
        """JSON-ready record (non-finite numbers as ``None``).

        Examples
        --------
        >>> import control
        >>> from eha_lti.periodic import Relay, loop_periodic_orbit
        >>> orbit = loop_periodic_orbit(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), Relay(1.0))
        >>> record = orbit.as_record()
        >>> [key for key in ("config", "period", "omega", "amplitude_first_harmonic",
        ...                  "amplitude_half_ptp", "multipliers", "neutral", "stable",
        ...                  "residual", "modes") if key not in record]
        []
        >>> record["multipliers"][0]  # the trivial multiplier, as [re, im]
        [1.0, 0.0]
        """
        nl = self.nonlinearities
        nl_record = dataclasses.asdict(nl) if isinstance(nl, Nonlinearities) else str(nl)
        multipliers = [[float(np.round(m.real, 12)), float(np.round(m.imag, 12))]
                       for m in self.multipliers]
        return json_ready({
            "config": self.config, "nonlinearities": nl_record, "found": self.found,
            "reason": self.reason, "period": self.period, "omega": self.omega,
            "amplitude_first_harmonic": self.amplitude_first_harmonic,
            "amplitude_half_ptp": self.amplitude_half_ptp, "multipliers": multipliers,
            "neutral": self.neutral, "neutral_reasons": list(self.neutral_reasons),
            "stable": self.stable, "residual": self.residual,
            "symmetry_residual": self.symmetry_residual, "section": self.section,
            "returns": self.returns,
            "state": dict(zip(self.state_names, self.state.tolist(), strict=False)),
            "modes": [m.as_record() for m in self.modes],
            "mode_fractions": self.mode_fractions, "impacts": self.impacts,
            "iterations": self.iterations, "step": self.step, "drift": self.drift,
            "notes": list(self.notes)})

    @property
    def attracting_apart_from_drift(self) -> bool:
        """Whether every multiplier beyond the :attr:`neutral` ones lies inside the unit
        circle or within 1e-3 of 1 (a nearly neutral drift, such as the one along the line
        of equilibria that variable chamber volumes leave: growth of at most 0.1 % a
        period, an e-folding time of at least 1000 periods).  Such an orbit is sustained in
        practice even where :attr:`stable` is False.  False when no orbit was found.

        Examples
        --------
        >>> import control
        >>> from eha_lti.periodic import Relay, loop_periodic_orbit
        >>> orbit = loop_periodic_orbit(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), Relay(1.0))
        >>> orbit.stable, orbit.attracting_apart_from_drift
        (True, True)
        """
        if not self.found:
            return False
        others = np.asarray(self.multipliers[self.neutral:])
        return bool(np.all((np.abs(others) < 1.0) | (np.abs(others - 1.0) < _NEARLY_NEUTRAL)))

    def fourier(self, n: int) -> np.ndarray:
        """Fourier coefficients ``c_k``, ``k = 0 ... n``, of θm over one period.

        ``θm(t) = Re Σ c_k e^{jkωt}`` with t from the section (``c_0`` the mean, ``|c_1|``
        :attr:`amplitude_first_harmonic` up to the sampling): the FFT of θm interpolated
        linearly on ``max(8192, 16 n)`` points [rad].  A start for
        :func:`eha_lti.harmonic_balance.harmonic_balance`.

        Examples
        --------
        >>> import control
        >>> from eha_lti.periodic import Play, loop_periodic_orbit
        >>> orbit = loop_periodic_orbit(control.tf([5.0], [1.0, 1.0, 0.0]), Play(0.1))
        >>> c = orbit.fourier(3)
        >>> c.shape, bool(abs(abs(c[1]) / orbit.amplitude_first_harmonic - 1) < 1e-4)
        ((4,), True)
        """
        n = check_int("n", n, 1)
        if not self.found:
            raise UserInputError(f"no orbit to expand: {self.reason}")
        m = max(8192, 16 * n)
        tt = np.linspace(0.0, self.period, m, endpoint=False)
        y = np.interp(tt, self.t - self.t[0], self.theta_m)
        c = np.fft.rfft(y)[:n + 1] / m
        c[1:] *= 2
        return np.asarray(c)

    def to_csv(self, path: Any) -> None:
        """Write one period of every state (``t`` then ``state_names``) to ``path``.

        Written whole or not at all (:func:`eha_lti.io.write_atomic_with`).

        Raises
        ------
        UserInputError
            The orbit was not found (nothing to write).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> import control
        >>> from eha_lti.periodic import Relay, loop_periodic_orbit
        >>> orbit = loop_periodic_orbit(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), Relay(1.0))
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "orbit.csv"
        ...     orbit.to_csv(path)
        ...     lines = path.read_text().splitlines()
        >>> lines[0]
        't,x0,x1,x2'
        >>> len(lines) == orbit.t.size + 1
        True
        """
        if not self.found:
            raise UserInputError(f"no orbit to write: {self.reason}")
        data = np.column_stack([self.t, self.states])
        header = ",".join(("t", *self.state_names))
        write_atomic_with(path, lambda tmp: np.savetxt(tmp, data, delimiter=",", header=header,
                                                       comments="", fmt="%.17g"))

    def plot(self, ax: Any = None) -> Any:
        """θm and θp over one period [rad], the modes shaded; returns the Axes.

        Examples
        --------
        >>> import control
        >>> from eha_lti.periodic import Play, loop_periodic_orbit
        >>> L = control.tf([5.0], [1.0, 1.0, 0.0])  # an integrator and a lag around a play
        >>> orbit = loop_periodic_orbit(L, Play(0.1))
        >>> ax = orbit.plot()
        >>> [line.get_label() for line in ax.get_lines()]
        ['θm (input)', 'θp (output)']
        """
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(8, 3.5)).add_subplot()
        if not self.found:
            ax.set_title(f"no orbit: {self.reason}")
            return ax
        shades: dict[str, str] = {}
        palette = ["#e8e8e8", "#cfe2f3", "#f4cccc", "#d9ead3", "#fff2cc", "#ead1dc"]
        for m in self.modes:
            if m.mode not in shades:
                shades[m.mode] = palette[len(shades) % len(palette)]
            label = m.mode if not any(p.get_label() == m.mode for p in ax.patches) else None
            ax.axvspan(m.t_start, m.t_end, color=shades[m.mode], lw=0, label=label)
        ax.plot(self.t, self.theta_m, color="C0", label="θm (input)")
        ax.plot(self.t, self.theta_p, color="C3", label="θp (output)")
        ax.set_xlabel("t [s] from the section")
        ax.set_ylabel("angle [rad]")
        ax.set_xlim(0.0, self.period)
        ax.set_title(f"{self.config}: T = {self.period:.6g} s, ω = {self.omega:.5g} rad/s, "
                     f"{_verdict(self.stable)}")
        ax.legend(loc="upper right", fontsize="small")
        return ax


def _verdict(stable: bool | None) -> str:
    return "undetermined" if stable is None else "stable" if stable else "unstable"


# =========================================================================== the systems
@dataclass
class _Flow:
    """One integration: status, end state and mode, end time, switchings, records."""

    status: int
    y: np.ndarray
    mode: tuple[int, ...]
    t: float
    ev_t: np.ndarray
    ev_guard: np.ndarray
    ev_mode: np.ndarray
    ev_y: np.ndarray
    rec_t: np.ndarray
    rec_y: np.ndarray
    rec_mode: np.ndarray
    y_lo: np.ndarray
    y_hi: np.ndarray


_DONE_TIME, _DONE_SECTION, _MAX_TIME, _DIVERGED = (_ok.DONE_TIME, _ok.DONE_SECTION,
                                                   _ok.MAX_TIME, _ok.DIVERGED)


class _Actuator:
    """The actuator as a switched system for the shooting layer."""

    kind = "actuator"
    impact_guards = (_ok.G_IMPACT_POS, _ok.G_IMPACT_NEG)
    speeds = np.array([_k.S_WM, _k.S_V])  # at rest when these stop changing

    def __init__(self, params: EHAParameters, config: str, nl: Nonlinearities, xd: float,
                 step: float) -> None:
        self.params = params
        self.config = config
        self.nl = nl
        self.xd = xd
        self.step = step
        arrays = kernel_arrays(params, config, nl)
        self.prm, self.flags = arrays.prm, arrays.flags
        self.n = _k.N_STATE
        self.state_names = STATE_NAMES
        self.bounds = divergence_bounds(params)
        self.has_backlash = nl.backlash and params.b > 0

    # --- modes ------------------------------------------------------------------------------
    def classify(self, y: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        y = np.array(y, dtype=float)
        mode = _ok.classify(y, self.prm, self.flags)
        return y, tuple(int(m) for m in mode)

    def mode_name(self, mode: tuple[int, ...]) -> str:
        bl, mo, ld = mode
        parts = {_ok.BL_GAP: ["gap"], _ok.BL_POS: ["contact+"], _ok.BL_NEG: ["contact-"]}.get(
            bl, [])
        if mo == _ok.M_STUCK:
            parts.append("motor stuck")
        if ld == _ok.L_STUCK:
            parts.append("load stuck")
        return ", ".join(parts) if parts else "moving"

    def rhs(self, y: np.ndarray, mode: tuple[int, ...]) -> np.ndarray:
        dy = np.zeros(self.n)
        bl, mo, ld = mode
        _ok.mode_rhs(y, bl, mo, ld, self.xd, self.prm, self.flags, dy)
        return dy

    def fixed_coords(self, mode: tuple[int, ...]) -> set[int]:
        """Coordinates fixed by the mode (slaved θp, stuck velocities)."""
        bl, mo, ld = mode
        fixed = set()
        if bl != _ok.BL_GAP:
            fixed.add(_k.S_TP)
        if mo == _ok.M_STUCK:
            fixed.add(_k.S_WM)
        if ld == _ok.L_STUCK:
            fixed.add(_k.S_V)
        return fixed

    def constrain(self, y: np.ndarray, mode: tuple[int, ...]) -> None:
        """Make ``y`` satisfy the constraints of ``mode`` (in place)."""
        bl, mo, ld = mode
        b = self.params.b
        if bl == _ok.BL_POS:
            y[_k.S_TP] = y[_k.S_TM] - b
        elif bl == _ok.BL_NEG:
            y[_k.S_TP] = y[_k.S_TM] + b
        elif bl == _ok.BL_NONE:
            y[_k.S_TP] = y[_k.S_TM]
        if mo == _ok.M_STUCK:
            y[_k.S_WM] = 0.0
        if ld == _ok.L_STUCK:
            y[_k.S_V] = 0.0

    def guard(self, y: np.ndarray, mode: tuple[int, ...], guard: int) -> float:
        g = np.zeros(_ok.N_GUARDS)
        bl, mo, ld = mode
        _ok.guards(y, bl, mo, ld, self.prm, self.flags, g)
        return float(g[guard])

    def section_coords(self, guard: int) -> tuple[int, int | None]:
        return _SECTION_COORD[guard], _SECTION_REST.get(guard)

    # --- integration --------------------------------------------------------------------------
    def flow(self, y: np.ndarray, mode: tuple[int, ...], t_stop: float = 0.0,
             guard: int = -1, n_sec: int = -1, t_max: float = 0.0, record: bool = False,
             max_events: int = 4096) -> _Flow:
        t_cap = t_stop if t_stop > 0 else t_max
        n_rec = int(t_cap / self.step * 1.05) + 2 * max_events + 16 if record else 0
        while True:
            rec = (np.zeros(n_rec), np.zeros((n_rec, self.n)), np.zeros((n_rec, 3), np.int64))
            ev = (np.zeros(max_events), np.zeros(max_events, np.int64),
                  np.zeros((max_events, 3), np.int64), np.zeros((max_events, self.n)))
            y_end = np.zeros(self.n)
            y_lo, y_hi = np.zeros(self.n), np.zeros(self.n)
            info = np.zeros(6)
            bl, mo, ld = mode
            status = _ok.flow(np.ascontiguousarray(y, dtype=float), bl, mo, ld, t_stop, self.step,
                              guard, n_sec, t_max, self.xd, self.prm, self.flags,
                              self.bounds, *rec, *ev, y_end, y_lo, y_hi, info)
            n_ev = int(info[5])
            if status == _ok.RECORD_FULL or n_ev > max_events:
                n_rec = 2 * n_rec
                max_events = 2 * max(max_events, n_ev)
                continue
            nr = int(info[4])
            return _Flow(status, y_end, (int(info[1]), int(info[2]), int(info[3])),
                         float(info[0]), ev[0][:n_ev], ev[1][:n_ev], ev[2][:n_ev], ev[3][:n_ev],
                         rec[0][:nr], rec[1][:nr], rec[2][:nr], y_lo, y_hi)

    # --- symmetries ---------------------------------------------------------------------------
    def symmetries(self) -> list[tuple[np.ndarray, str]]:
        """Exact translation symmetries ``v`` (``f(y + εv) = f(y)`` in every mode)."""
        out = []
        v = np.zeros(self.n)
        v[_k.S_TM] = v[_k.S_TP] = 1.0
        out.append((v, "θm and θp shifted together (only θm - θp enters the dynamics)"))
        kpos = self.prm[_k.P_KPOS]
        gint = self.prm[_k.P_GINT] * self.prm[_k.P_SIGMA] if self.config == "mil" else 0.0
        if gint == 0.0:
            v = np.zeros(self.n)
            v[_k.S_ZI] = 1.0
            why = ("z_inner unused (conventional loop)" if self.config != "mil"
                   else "z_inner unused (ginner='gain')")
            out.append((v, why))
        elif not self.nl.variable_volumes:
            v = np.zeros(self.n)
            v[_k.S_X], v[_k.S_ZI] = gint, kpos
            out.append((v, "x and z_inner shifted with KposMIL·δx = σ·Pinner·δz_inner "
                           "(constant volumes: a line of equilibria, the pole at s = 0)"))
        return out

    def near_symmetries(self) -> list[tuple[np.ndarray, str]]:
        """Directions that are symmetries only nearly: (c) with variable chamber volumes."""
        kpos = self.prm[_k.P_KPOS]
        gint = self.prm[_k.P_GINT] * self.prm[_k.P_SIGMA] if self.config == "mil" else 0.0
        if gint == 0.0 or not self.nl.variable_volumes:
            return []
        # z_inner - θm + (A/Dp)·x is conserved, so an orbit can only drift along directions
        # that keep it: the (x, z_inner) shift carries θm and θp with it
        v = np.zeros(self.n)
        v[_k.S_X], v[_k.S_ZI] = gint, kpos
        v[_k.S_TM] = v[_k.S_TP] = kpos + self.prm[_k.P_A_DP] * gint
        return [(v, "x and z_inner shifted with KposMIL·δx = σ·Pinner·δz_inner, θm and θp "
                    "with them so as to keep z_inner - θm + (A/Dp)·x: nearly neutral, the "
                    "chamber volumes depend on x")]

    def theta(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return states[:, _k.S_TM], states[:, _k.S_TP]

    def theta_rate(self, states: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """dθm/dt [rad/s] at the recorded states: ωm (0 where the motor is stuck)."""
        return states[:, _k.S_WM]

    def to_user(self, states: np.ndarray) -> np.ndarray:
        return states

    def monodromy_to_user(self, M: np.ndarray, free: np.ndarray) -> np.ndarray:
        return M


# =========================================================================== shooting layer
@dataclass
class _Chart:
    """Coordinates ``q`` of the section: the free coordinates of the post-switching mode."""

    system: Any
    guard: int
    mode_pre: tuple[int, ...]
    mode_post: tuple[int, ...]
    free: np.ndarray
    y_ref: np.ndarray
    solved: int

    @classmethod
    def make(cls, system: Any, guard: int, mode_pre: tuple[int, ...],
             mode_post: tuple[int, ...], y: np.ndarray) -> _Chart:
        solved, rest = system.section_coords(guard)
        fixed = system.fixed_coords(mode_post) | {solved}
        if rest is not None:
            fixed.add(rest)
        free = np.array([i for i in range(system.n) if i not in fixed], dtype=int)
        return cls(system, guard, mode_pre, mode_post, free, np.array(y, float), solved)

    def embed(self, q: np.ndarray) -> np.ndarray:
        y = self.y_ref.copy()
        y[self.free] = q
        _, rest = self.system.section_coords(self.guard)
        if rest is not None:
            y[rest] = 0.0
        self.system.constrain(y, self.mode_post)
        # the guard is affine: solve it for its coordinate
        g0 = self.system.guard(y, self.mode_pre, self.guard)
        e = y.copy()
        e[self.solved] += 1.0
        slope = self.system.guard(e, self.mode_pre, self.guard) - g0
        if slope != 0.0 and math.isfinite(g0):
            y[self.solved] -= g0 / slope
        self.system.constrain(y, self.mode_post)
        return y

    def project(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(y, float)[self.free].copy()


@dataclass
class _Options:
    tol: float
    max_iterations: int
    max_transient: float
    chunk: float
    rest_time: float
    max_returns: int
    detect_tol: float


def _range_scales(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Half range ``(hi - lo)/2`` of each state (1 in its unit where it does not move)."""
    half = 0.5 * (hi - lo)
    big = np.maximum(np.abs(lo), np.abs(hi))
    return np.where(half > 1e-9 * np.maximum(big, 1e-300), half, np.maximum(big, 1.0))


def _scales(states: np.ndarray) -> np.ndarray:
    """Half range of each state over an orbit (1 in its unit where it does not move)."""
    return _range_scales(np.min(states, axis=0), np.max(states, axis=0))


def _no_orbit(system: Any, reason: str, notes: list[str], iterations: int = 0) -> PeriodicOrbit:
    return PeriodicOrbit(config=system.config, nonlinearities=system.nl, found=False,
                         reason=reason, state_names=tuple(system.state_names),
                         step=system.step, iterations=iterations, notes=tuple(notes))


def _describe_failure(flow: _Flow, system: Any) -> str:
    if flow.status == _DIVERGED:
        return f"diverged at t = {flow.t:.6g} s (a state left its bound)"
    if flow.status == _ok.ZENO:
        return f"switchings accumulate (Zeno) at t = {flow.t:.6g} s"
    return f"stopped with status {flow.status} at t = {flow.t:.6g} s"


def _transient(system: Any, y0: np.ndarray, mode0: tuple[int, ...], guard: int,
               opts: _Options, notes: list[str]
               ) -> tuple[str, Any]:
    """Integrate until the section states repeat.

    Returns ``("ok", (y, mode_pre, mode_post, k, period_estimate))``, or ``(reason, None)``:
    at rest (every derivative below ``1e-6`` of its largest value seen at the checks), no
    return to the section for ``opts.rest_time``, a failure of the integration, or no
    repetition within ``opts.max_transient``.
    """
    y, mode = y0, mode0
    t_total = 0.0
    t_last = 0.0
    sec_y: list[np.ndarray] = []
    sec_t: list[float] = []
    pre_modes: list[tuple[int, ...]] = []
    post_modes: list[tuple[int, ...]] = []
    f_peak = np.abs(system.rhs(y, mode))
    scale = None
    ranges: list[tuple[float, np.ndarray]] = []
    while t_total < opts.max_transient:
        chunk = min(opts.chunk, opts.max_transient - t_total)
        fl = system.flow(y, mode, t_stop=chunk, t_max=chunk, max_events=65536)
        if fl.status not in (_DONE_TIME, _MAX_TIME):
            return _describe_failure(fl, system), None
        prev_mode = mode
        for j in range(fl.ev_t.size):
            if fl.ev_guard[j] == guard:
                sec_y.append(fl.ev_y[j].copy())
                sec_t.append(t_total + fl.ev_t[j])
                pre_modes.append(prev_mode)
                post_modes.append(tuple(int(m) for m in fl.ev_mode[j]))
            prev_mode = tuple(int(m) for m in fl.ev_mode[j])
        t_total += fl.t
        y, mode = fl.y, fl.mode
        f_end = np.abs(system.rhs(y, mode))
        f_peak = np.maximum(f_peak, f_end)
        scale = _range_scales(fl.y_lo, fl.y_hi)
        ranges.append((t_total, fl.y_hi - fl.y_lo))
        if sec_t and sec_t[-1] > t_last:
            t_last = sec_t[-1]
            k = _detect_period(np.array(sec_y), scale, opts)
            if k is not None:
                j = len(sec_y) - 1
                notes.append(f"transient of {sec_t[j]:.4g} s; {k} section crossing(s) per "
                             "period")
                return "ok", (sec_y[j], pre_modes[j], post_modes[j], k, sec_t[j] - sec_t[j - k])
        if np.all(f_end <= 1e-6 * f_peak):
            return "motion came to rest", None
        if t_total - t_last >= opts.rest_time:
            # the range of every state over the last chunk against the first chunk after the
            # last crossing: a motion that fades away has come to rest
            first = next(r for t_end, r in ranges if t_end > t_last)[system.speeds]
            last = ranges[-1][1][system.speeds]
            moving = first > 0
            fade = float(np.max(last[moving] / first[moving])) if np.any(moving) else 0.0
            if fade < 0.1:
                return (f"motion came to rest (no return to the section within "
                        f"{opts.rest_time:g} s; the range of the motion fell "
                        f"{1 / max(fade, 1e-300):.3g}-fold)"), None
            return (f"no return to the section within {opts.rest_time:g} s (after t = "
                    f"{t_last:.4g} s): the motion does not oscillate through it"), None
    if len(sec_y) > 2 and scale is not None:
        k = _detect_period(np.array(sec_y), scale, opts, force=True)
        if k is not None:
            j = len(sec_y) - 1
            notes.append(f"no repetition within {opts.detect_tol:g} after {t_total:.4g} s; "
                         f"Newton started from the closest return ({k} crossing(s))")
            return "ok", (sec_y[j], pre_modes[j], post_modes[j], k,
                          sec_t[j] - sec_t[j - k])
    return f"no periodic motion detected within {opts.max_transient:g} s", None


def _detect_period(sec: np.ndarray, scale: np.ndarray, opts: _Options, force: bool = False
                   ) -> int | None:
    """Smallest number of section crossings after which the crossing states repeat.

    The states are compared relative to ``scale`` (their half range over the last chunk).
    """
    n = sec.shape[0]
    if n < 3:
        return None

    def distance(k: int) -> float:
        m = min(3, n - k)
        return max(float(np.max(np.abs(sec[n - 1 - j] - sec[n - 1 - j - k]) / scale))
                   for j in range(m))

    best, best_k = math.inf, None
    for k in range(1, min(opts.max_returns, n - 1) + 1):
        d = distance(k)
        if d < opts.detect_tol:
            # A multiplier near -1 makes the transient alternate from one period to the
            # next: a multiple of the period can repeat first.  Take the smallest divisor
            # that nearly repeats too (Newton then settles the minimal period).
            for m in range(1, k):
                if k % m == 0 and distance(m) < 100 * opts.detect_tol:
                    return m
            return k
        if d < best:
            best, best_k = d, k
    return best_k if force else None


def _first_harmonic(t: np.ndarray, y: np.ndarray, dy: np.ndarray, T: float) -> float:
    """``|c_1|`` of ``y`` over ``[0, T]`` with the end-corrected trapezoid rule.

    ``∫ f ≈ Σ h/2 (f_a + f_b) + h²/12 (f'_a - f'_b)`` on every interval (exact for cubics),
    with ``f = y e^{-jωt}`` and ``f' = (dy - jω y) e^{-jωt}``.
    """
    w = 2 * math.pi / T
    e = np.exp(-1j * w * t)
    f = y * e
    fp = (dy - 1j * w * y) * e
    h = np.diff(t)
    integral = np.sum(0.5 * h * (f[:-1] + f[1:]) + h ** 2 / 12.0 * (fp[:-1] - fp[1:]))
    return float(abs(2.0 / T * integral))


def _extreme(t: np.ndarray, y: np.ndarray, dy: np.ndarray, largest: bool) -> float:
    """The largest (smallest) value of ``y``, refined by the cubic Hermite interpolant."""
    s = 1.0 if largest else -1.0
    i = int(np.argmax(s * y))
    best = s * y[i]
    for a in (i - 1, i):
        if a < 0 or a + 1 >= t.size:
            continue
        h = t[a + 1] - t[a]
        if h <= 0:
            continue
        u = np.linspace(0.0, 1.0, 65)
        h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
        h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
        p = h00 * y[a] + h10 * h * dy[a] + h01 * y[a + 1] + h11 * h * dy[a + 1]
        best = max(best, float(np.max(s * p)))
    return s * best


def _classify_multipliers(M: np.ndarray, sym: list[tuple[np.ndarray, str]], scale: np.ndarray
                          ) -> tuple[np.ndarray, int, tuple[str, ...], float, np.ndarray]:
    """Neutral multipliers (exact symmetries) first, then the others by decreasing modulus.

    Returns ``(multipliers, neutral, reasons, symmetry_residual, nonneutral)``.
    """
    Ms = M * (1.0 / scale)[:, None] * scale[None, :]  # scaled coordinates
    n = Ms.shape[0]
    vecs: list[np.ndarray] = []
    reasons: list[str] = []
    for v, why in sym:
        vs = v / scale
        nv = np.linalg.norm(vs)
        if nv == 0:
            continue
        vs = vs / nv
        if vecs:
            basis = np.array(vecs).T
            if np.linalg.norm(vs - basis @ np.linalg.lstsq(basis, vs, rcond=None)[0]) < 1e-8:
                continue  # already spanned
        vecs.append(vs)
        reasons.append(why)
    if not vecs:
        mult = np.linalg.eigvals(Ms)
        mult = mult[np.argsort(-np.abs(mult), kind="stable")]
        return mult, 0, (), 0.0, mult
    V = np.array(vecs).T
    resid = max(float(np.linalg.norm(Ms @ v - v)) for v in V.T)
    Q, _ = np.linalg.qr(np.hstack([V, np.eye(n)]))
    Qb = Q[:, :n]
    Mq = Qb.T @ Ms @ Qb
    p = V.shape[1]
    neutral = np.linalg.eigvals(Mq[:p, :p])
    others = np.linalg.eigvals(Mq[p:, p:])
    others = others[np.argsort(-np.abs(others), kind="stable")]
    return np.concatenate([neutral, others]), p, tuple(reasons), resid, others


def _mode_sequence(system: Any, fl: _Flow, mode0: tuple[int, ...], T: float
                   ) -> tuple[list[ModeInterval], list[tuple[int, ...]]]:
    intervals: list[ModeInterval] = []
    ids: list[tuple[int, ...]] = []
    t0, mode = 0.0, mode0
    for t_ev, m in zip(fl.ev_t, fl.ev_mode, strict=True):
        m = tuple(int(v) for v in m)
        if system.mode_name(m) != system.mode_name(mode) or m != mode:
            if t_ev > t0:
                intervals.append(ModeInterval(system.mode_name(mode), t0, float(t_ev)))
                ids.append(mode)
            t0, mode = float(t_ev), m
    if T > t0:
        intervals.append(ModeInterval(system.mode_name(mode), t0, T))
        ids.append(mode)
    # merge neighbours with the same name (friction sign changes do not change the name)
    merged: list[ModeInterval] = []
    merged_ids: list[tuple[int, ...]] = []
    for m, mid in zip(intervals, ids, strict=True):
        if merged and merged[-1].mode == m.mode:
            last = merged[-1]
            merged[-1] = ModeInterval(m.mode, last.t_start, m.t_end)
            if m.t_end - m.t_start > last.t_end - last.t_start:
                merged_ids[-1] = mid
        else:
            merged.append(m)
            merged_ids.append(mid)
    return merged, merged_ids


def _smooth_segments(fl: _Flow, mode0: tuple[int, ...], T: float
                     ) -> list[tuple[float, float, tuple[int, ...]]]:
    """The intervals between switchings over ``[0, T]`` with their modes."""
    out = []
    t0, mode = 0.0, mode0
    for t_ev, m in zip(fl.ev_t, fl.ev_mode, strict=True):
        if t_ev > t0:
            out.append((t0, float(t_ev), mode))
        t0, mode = float(t_ev), tuple(int(v) for v in m)
    if T > t0:
        out.append((t0, T, mode))
    return out


def _node_times(segments: list[tuple[float, float, tuple[int, ...]]], T: float, step: float,
                max_length: float) -> list[tuple[float, tuple[int, ...], float, float]]:
    """Multiple-shooting nodes ``(time, mode, length of its segment, clearance)``.

    A node at the middle of every smooth segment at least 4 steps long, and more in the
    segments longer than ``max_length`` (evenly, so that no switching is near a node and no
    node-to-node interval of a long segment exceeds ``max_length``); ``clearance`` is the
    distance from the node to the nearest switching.
    """
    nodes = []
    for ta, tb, mode in segments:
        length = tb - ta
        if length < 4 * step:
            continue
        n = max(1, math.ceil(length / max_length))
        for j in range(n):
            t = ta + (j + 0.5) * length / n
            nodes.append((t, mode, length, min(t - ta, tb - t)))
    if not nodes:
        ta, tb, mode = max(segments, key=lambda s: s[1] - s[0])
        nodes.append((0.5 * (ta + tb), mode, tb - ta, 0.5 * (tb - ta)))
    return nodes


class _MultipleShooting:
    """Newton on the multiple-shooting equations of a periodic orbit.

    Unknowns: the states at the nodes (their free coordinates, scaled), the period ``T``
    (the node-to-node durations scale with it) and one drift ``c_k`` per nearly neutral
    direction ``w_k``.  Equations: each segment's flow ends at the next node, the last one
    at ``ξ_0 + Σ c_k w_k`` (periodic up to a drift along the directions that are symmetries
    only nearly); one phase condition fixes the time origin (no motion along the flow at
    node 0) and one per exact or near symmetry fixes the position along its family.
    """

    def __init__(self, system: Any, ys: list[np.ndarray], modes: list[tuple[int, ...]],
                 durations: np.ndarray, T0: float, scale: np.ndarray,
                 sym: list[tuple[np.ndarray, str]],
                 near: list[tuple[np.ndarray, str]]) -> None:
        self.system = system
        self.modes = modes
        self.T0 = T0
        self.d0 = durations
        self.scale = scale
        self.sym_args, self.near_args = sym, near
        self.fragile: set[int] = set()
        self.ends: list[np.ndarray] = []
        self.free = [np.array([i for i in range(system.n)
                               if i not in system.fixed_coords(m)], dtype=int) for m in modes]
        self.refs = [y.copy() for y in ys]
        self.xi = [y[f] / scale[f] for y, f in zip(ys, self.free, strict=True)]
        self.T = T0
        f0 = self.free[0]
        rows = [system.rhs(ys[0], modes[0])[f0] / scale[f0]]
        rows += [v[f0] / scale[f0] for v, _ in sym if np.any(v[f0] != 0)]
        self.near = [(v, why) for v, why in near if np.any(v[f0] != 0)]
        drift = [v[f0] / scale[f0] for v, _ in self.near]
        self.drift_dirs = [w / np.linalg.norm(w) for w in drift]
        self.drift_units = [np.linalg.norm(w) for w in drift]
        rows += self.drift_dirs
        self.phase = np.array([r / np.linalg.norm(r) for r in rows if np.linalg.norm(r) > 0])
        self.xi0_ref = self.xi[0].copy()
        self.c = np.zeros(len(self.drift_dirs))
        self.clearance = np.full(len(modes), np.inf)  # set by _shooting_nodes
        self.stagnated = False

    def state(self, i: int, xi: np.ndarray) -> np.ndarray:
        y = self.refs[i].copy()
        f = self.free[i]
        y[f] = xi * self.scale[f]
        self.system.constrain(y, self.modes[i])
        return y

    def segment(self, i: int, xi: np.ndarray, T: float
                ) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """End of segment ``i`` (next node's scaled coordinates) and the flow there."""
        fl = self.system.flow(self.state(i, xi), self.modes[i], t_stop=self.d0[i] * T / self.T0,
                              max_events=256)
        return self._segment_end(i, fl)

    def _segment_end(self, i: int, fl: _Flow
                     ) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """:meth:`segment`'s answer from the flow of segment ``i``."""
        j = (i + 1) % len(self.modes)
        if fl.status != _DONE_TIME:
            return None, None, _describe_failure(fl, self.system)
        if fl.mode != self.modes[j]:
            return None, None, (f"segment {i} ends in mode '{self.system.mode_name(fl.mode)}' "
                                f"instead of '{self.system.mode_name(self.modes[j])}'")
        fj = self.free[j]
        return fl.y[fj] / self.scale[fj], self.system.rhs(fl.y, fl.mode)[fj] / self.scale[fj], ""

    def residuals(self, xi: list[np.ndarray], T: float, c: np.ndarray
                  ) -> tuple[list[np.ndarray] | None, str]:
        out = []
        for i in range(len(xi)):
            end, _, why = self.segment(i, xi[i], T)
            if end is None:
                return None, why
            out.append(end - xi[(i + 1) % len(xi)])
        for ck, w in zip(c, self.drift_dirs, strict=True):
            out[-1] = out[-1] - ck * w
        return out, ""

    def jacobians(self, xi: list[np.ndarray], T: float, central: bool
                  ) -> tuple[list[np.ndarray] | None, list[np.ndarray], str]:
        """Segment Jacobians ``∂ end_i/∂ξ_i`` and ``∂ end_i/∂T``.

        Exact for a system with ``flow_jacobian`` (the Lur'e loops); otherwise finite
        differences, forward for Newton (``central=False``) and central for the monodromy
        (:meth:`_central`).
        """
        Js, dT = [], []
        self.ends = []  # the segments' ends (next nodes' coordinates), as a by-product
        exact = hasattr(self.system, "flow_jacobian")
        for i in range(len(xi)):
            if exact:  # one flow gives the end and its Jacobian
                fl, Phi = self.system.flow_jacobian(self.state(i, xi[i]), self.modes[i],
                                                    self.d0[i] * T / self.T0)
                base, flow_end, why = self._segment_end(i, fl)
            else:
                base, flow_end, why = self.segment(i, xi[i], T)
            if base is None or flow_end is None:
                return None, [], why
            self.ends.append(base)
            dT.append(flow_end * self.d0[i] / self.T0)
            if exact:  # the variational route: linear modes and saltation matrices
                j = (i + 1) % len(xi)
                full = Phi @ self.system.constraint_map(self.modes[i])
                fi, fj = self.free[i], self.free[j]
                Js.append(full[np.ix_(fj, fi)] * self.scale[fi][None, :]
                          / self.scale[fj][:, None])
            elif central:
                J, why = self._central(i, xi[i], T, base.size, flow_end)
                if J is None:
                    return None, [], why
                Js.append(J)
            else:
                cols = []
                for c in range(xi[i].size):
                    e = np.zeros(xi[i].size)
                    e[c] = _NEWTON_FD
                    plus, _, why = self.segment(i, xi[i] + e, T)
                    if plus is None:
                        return None, [], why
                    cols.append((plus - base) / _NEWTON_FD)
                Js.append(np.array(cols).T.reshape(base.size, xi[i].size))
        return Js, dT, ""

    def _central(self, i: int, xi: np.ndarray, T: float, n_out: int, flow_end: np.ndarray
                 ) -> tuple[np.ndarray | None, str]:
        """Central differences of segment ``i``, extrapolated where they need it.

        Every Jacobian must carry the flow at the segment's start onto the flow at its end
        (``J f_i = f_{i+1}``, an identity of every flow map): central differences at the
        steps ``_MONODROMY_STEPS`` in turn, each extrapolated with the step halved
        (Richardson) when needed, until that holds to ``1e-8``; else the best of them.  A
        nearly grazing switching, or one met at a shallow angle, curves the map strongly and
        calls for the smaller steps.  When every step moves a switching across the
        segment's end the next node is marked ``fragile`` (to be removed: :meth:`without`).
        """
        def central(h: float) -> tuple[np.ndarray | None, str]:
            cols = []
            for c in range(xi.size):
                e = np.zeros(xi.size)
                e[c] = h
                plus, _, why = self.segment(i, xi + e, T)
                minus, _, why2 = self.segment(i, xi - e, T)
                if plus is None or minus is None:
                    return None, why or why2
                cols.append((plus - minus) / (2 * h))
            return np.array(cols).T.reshape(n_out, xi.size), ""

        f_start = self.system.rhs(self.state(i, xi), self.modes[i])[self.free[i]] / self.scale[
            self.free[i]]
        norm = float(np.linalg.norm(flow_end))

        def flow_error(J: np.ndarray) -> float:
            return float(np.linalg.norm(J @ f_start - flow_end)) / norm

        best: tuple[float, np.ndarray] | None = None
        why = ""
        for h in _MONODROMY_STEPS:
            J, why = central(h)
            if J is None:  # the step moves a switching across the segment's end
                continue
            err = flow_error(J)
            if best is None or err < best[0]:
                best = (err, J)
            if err <= 1e-8:
                break
            J2, _ = central(0.5 * h)
            if J2 is None:
                continue
            J3 = (4.0 * J2 - J) / 3.0  # Richardson: the O(h²) term removed
            err = flow_error(J3)
            if err < best[0]:
                best = (err, J3)
            if err <= 1e-8:
                break
        if best is None:
            self.fragile.add((i + 1) % len(self.modes))  # the next node is in the way
            return None, why
        return best[1], ""

    def layout(self) -> tuple[list[int], np.ndarray, int, int]:
        """Sizes of the nodes' coordinates, their offsets, the index of ``T`` among the
        unknowns and the number of unknowns (``ξ_0 ... ξ_{N-1}, T, c``)."""
        sizes = [x.size for x in self.xi]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        i_T = int(offsets[-1])
        return sizes, offsets, i_T, i_T + 1 + self.c.size

    def pack(self) -> np.ndarray:
        """The unknowns as one vector ``(ξ_0, ..., ξ_{N-1}, T, c)``."""
        return np.concatenate([*self.xi, [self.T], self.c])

    def unpack(self, x: np.ndarray) -> tuple[list[np.ndarray], float, np.ndarray]:
        _, offsets, i_T, _ = self.layout()
        xi = [np.array(x[offsets[i]:offsets[i + 1]], dtype=float) for i in range(len(self.xi))]
        return xi, float(x[i_T]), np.array(x[i_T + 1:], dtype=float)

    def stack(self, R: list[np.ndarray], xi0: np.ndarray) -> np.ndarray:
        """The equations' values: segment ``i``'s defect on the rows of node ``i + 1``, then
        the phase conditions."""
        _, offsets, i_T, _ = self.layout()
        out = np.zeros(i_T + self.phase.shape[0])
        for i, r in enumerate(R):
            j = (i + 1) % len(R)
            out[offsets[j]:offsets[j] + r.size] = r
        out[i_T:] = self.phase @ (xi0 - self.xi0_ref)
        return out

    def assemble(self, Js: list[np.ndarray], dT: list[np.ndarray]) -> np.ndarray:
        """The equations' Jacobian from the segment Jacobians (:meth:`jacobians`)."""
        sizes, offsets, i_T, n_unknown = self.layout()
        n_nodes = len(sizes)
        G = np.zeros((i_T + self.phase.shape[0], n_unknown))
        for i in range(n_nodes):
            j = (i + 1) % n_nodes
            r0 = int(offsets[j])  # equation rows of segment i: the coordinates of node j
            G[r0:r0 + sizes[j], offsets[i]:offsets[i] + sizes[i]] += Js[i]
            G[r0:r0 + sizes[j], offsets[j]:offsets[j] + sizes[j]] -= np.eye(sizes[j])
            G[r0:r0 + sizes[j], i_T] = dT[i]
        for kk, w in enumerate(self.drift_dirs):
            G[:sizes[0], i_T + 1 + kk] = -w  # the closure onto node 0 allows the drift
        for p, row in enumerate(self.phase):
            G[i_T + p, :sizes[0]] = row
        return G

    def solve(self, opts: _Options) -> tuple[float, int, str]:
        """Newton; returns ``(residual, iterations, failure)``."""
        self.stagnated = False
        R, why = self.residuals(self.xi, self.T, self.c)
        if R is None:
            return math.inf, 0, why
        res = max(float(np.max(np.abs(r))) for r in R)
        it = 0
        n_nodes = len(self.xi)
        _, offsets, i_T, _ = self.layout()
        while res > opts.tol and it < opts.max_iterations:
            it += 1
            Js, dT, why = self.jacobians(self.xi, self.T, central=False)
            if Js is None:
                return res, it, f"a segment failed near the orbit ({why})"
            G = self.assemble(Js, dT)
            rhs = -self.stack(R, self.xi[0])
            step = np.linalg.lstsq(G, rhs, rcond=None)[0]
            lam = 1.0
            while True:
                xi_new = [self.xi[i] + lam * step[offsets[i]:offsets[i + 1]]
                          for i in range(n_nodes)]
                T_new = self.T + lam * step[i_T]
                c_new = self.c + lam * step[i_T + 1:]
                R_new, why = (self.residuals(xi_new, T_new, c_new) if T_new > 0
                              else (None, "T <= 0"))
                if R_new is not None:
                    res_new = max(float(np.max(np.abs(r))) for r in R_new)
                    if res_new < res:
                        break
                lam *= 0.5
                if lam < 1e-3:
                    if self.c.size and res < _DRIFT_FLOOR:
                        # with a drift the equations hold only to the change of the orbit's
                        # shape along the nearly neutral direction: the caller moves there
                        self.stagnated = True
                        return res, it, ""
                    return res, it, (f"no Newton step reduces the residual {res:.3g} "
                                     f"({why or 'the equations are not smooth there'})")
            self.xi, self.T, self.c, R, res = xi_new, T_new, c_new, R_new, res_new
        if res > opts.tol:
            return res, it, f"residual {res:.3g} after {it} iterations (tolerance {opts.tol:g})"
        return res, it, ""

    def shift_along_drift(self, k: int, amount: float) -> None:
        """Move every node and the phase reference by ``amount`` along near symmetry ``k``."""
        v = self.near[k][0]
        for i in range(len(self.xi)):
            f = self.free[i]
            self.xi[i] = self.xi[i] + amount * v[f] / self.scale[f] / self.drift_units[k]
        self.xi0_ref = self.xi0_ref + amount * self.drift_dirs[k]

    def drift(self) -> list[np.ndarray]:
        """The drift per period along each nearly neutral direction, as a physical vector."""
        out = []
        f0 = self.free[0]
        for ck, w in zip(self.c, self.drift_dirs, strict=True):
            v = np.zeros(self.system.n)
            v[f0] = ck * w * self.scale[f0]
            out.append(v)
        return out

    def without(self, drop: set[int]) -> _MultipleShooting:
        """The same orbit with the nodes ``drop`` removed (their segments merged)."""
        n = len(self.modes)
        keep = [i for i in range(n) if i not in drop]
        t_node = np.concatenate([[0.0], np.cumsum(self.d0[:-1])]) * self.T / self.T0
        times = t_node[keep]
        durations = np.diff(np.append(times, times[0] + self.T))
        ys = [self.state(i, self.xi[i]) for i in keep]
        new = _MultipleShooting(self.system, ys, [self.modes[i] for i in keep], durations,
                                self.T, self.scale, self.sym_args, self.near_args)
        new.clearance = self.clearance[keep]
        new.c = self.c.copy()
        if keep[0] == 0:
            new.xi0_ref = self.xi0_ref.copy()
        return new

    def monodromy(self) -> tuple[np.ndarray | None, str]:
        """``M = J_{N-1} ··· J_0`` at node 0 (scaled coordinates), central differences."""
        Js, _, why = self.jacobians(self.xi, self.T, central=True)
        if Js is None:
            return None, why
        M = np.eye(self.xi[0].size)
        for J in Js:
            M = J @ M
        return M, ""


def _shooting_nodes(system: Any, y_start: np.ndarray, mode_start: tuple[int, ...], T0: float,
                    scale: np.ndarray, sym: list[tuple[np.ndarray, str]],
                    near: list[tuple[np.ndarray, str]]) -> _MultipleShooting:
    """Multiple-shooting nodes on the motion from ``y_start`` over ``T0``."""
    fl = system.flow(y_start, mode_start, t_stop=T0, max_events=65536)
    nodes = _node_times(_smooth_segments(fl, mode_start, T0), T0, system.step, T0 / 16)
    # node 0: in the longest segment of the mode with the most free coordinates
    best = max(range(len(nodes)),
               key=lambda i: (-len(system.fixed_coords(nodes[i][1])), nodes[i][2]))
    nodes = nodes[best:] + nodes[:best]
    times = np.array([node[0] for node in nodes])
    durations = np.diff(np.append(times, times[0] + T0)) % T0
    durations[durations == 0] = T0
    by_time: dict[float, tuple[np.ndarray, tuple[int, ...]]] = {}
    y, mode, t = y_start, mode_start, 0.0
    for tn in np.sort(times):
        if tn > t:
            seg = system.flow(y, mode, t_stop=tn - t, max_events=4096)
            y, mode, t = seg.y, seg.mode, tn
        by_time[float(tn)] = (y.copy(), mode)
    ys = [by_time[float(tn)][0] for tn in times]
    modes = [by_time[float(tn)][1] for tn in times]
    ms = _MultipleShooting(system, ys, modes, durations, T0, scale, sym, near)
    ms.clearance = np.array([node[3] for node in nodes])
    return ms


def _crowded_nodes(ms: _MultipleShooting, fraction: float = 0.25) -> bool:
    """Whether a switching of the converged orbit has come within ``fraction`` of the
    distance from its node at which the node was placed."""
    fl = ms.system.flow(ms.state(0, ms.xi[0]), ms.modes[0], t_stop=ms.T, max_events=65536)
    if fl.ev_t.size == 0:
        return False
    node_t = np.concatenate([[0.0], np.cumsum(ms.d0[:-1]) * ms.T / ms.T0])
    events = np.concatenate([fl.ev_t - ms.T, fl.ev_t, fl.ev_t + ms.T])
    gap = np.min(np.abs(node_t[:, None] - events[None, :]), axis=1)
    return bool(np.any(gap < fraction * ms.clearance))


def _shoot(system: Any, y0: np.ndarray, guard: int, section_name: str, opts: _Options,
           notes: list[str]) -> PeriodicOrbit:
    """The shooting layer shared by the actuator and the Lur'e loops."""
    y0, mode0 = system.classify(y0)
    status, found = _transient(system, y0, mode0, guard, opts, notes)
    if found is None:
        return _no_orbit(system, status, notes)
    y_sec, mode_pre, mode_post, k, period = found
    chart = _Chart.make(system, guard, mode_pre, mode_post, y_sec)
    y_start = chart.embed(chart.project(y_sec))
    rec = system.flow(y_start, mode_post, guard=guard, n_sec=k, t_max=3 * period, record=True)
    if rec.status != _DONE_SECTION:
        return _no_orbit(system, _describe_failure(rec, system), notes)
    T0 = rec.t
    scale = _scales(rec.rec_y)
    sym = system.symmetries()
    near_sym = system.near_symmetries()
    ms = _shooting_nodes(system, y_start, mode_post, T0, scale, sym, near_sym)
    res, it, why = ms.solve(opts)
    if not why and _crowded_nodes(ms):
        # Newton moved switchings close to nodes placed on the transient: place them again
        # on the converged orbit (the segment maps are smooth only away from switchings)
        ms = _shooting_nodes(system, ms.state(0, ms.xi[0]), ms.modes[0], ms.T, scale, sym,
                             near_sym)
        res, more, why = ms.solve(opts)
        it += more
    if why:
        return _no_orbit(system, f"Newton did not converge: {why}", notes, it)
    return _finish(system, ms, guard, section_name, mode_pre, opts, notes, res, it)


def _finish(system: Any, ms: _MultipleShooting, guard: int, section_name: str,
            mode_pre: tuple[int, ...], opts: _Options, notes: list[str], res: float, it: int
            ) -> PeriodicOrbit:
    """The orbit from its solved multiple-shooting equations: the monodromy matrix (nodes
    next to a very sensitive switching removed), the drift along a nearly neutral direction
    removed, the multipliers classified, one period recorded from the section."""
    scale = ms.scale
    sym, near_sym = ms.sym_args, ms.near_args
    rounds, mu_near = 0, None
    while True:
        M, why = ms.monodromy()
        if M is None:
            if not ms.fragile or len(ms.modes) - len(ms.fragile) < 2 or rounds > 8:
                return _no_orbit(system, f"monodromy failed: {why}", notes, it)
            ms = ms.without(ms.fragile)  # nodes next to a very sensitive switching
            res, more, why = ms.solve(opts)
            it, rounds = it + more, rounds + 1
            if why:
                return _no_orbit(system, f"Newton did not converge: {why}", notes, it)
            continue
        if not ms.c.size or mu_near is not None:
            break
        # the drift changes along the nearly neutral direction w at the rate μ - 1 per unit
        # of w: move to where it vanishes and solve again (μ from this monodromy)
        free = ms.free[0]
        sym_here = [(system.rhs(ms.state(0, ms.xi[0]), ms.modes[0]), "the flow"), *sym]
        sym_scaled = [(v[free], w) for v, w in sym_here if np.any(v[free] != 0)]
        _, _, _, _, others = _classify_multipliers(
            M * ms.scale[free][:, None] / ms.scale[free][None, :], sym_scaled, ms.scale[free])
        mu_near = complex(others[np.argmin(np.abs(others - 1.0))]) if others.size else 1.0
        if abs(mu_near - 1.0) < 1e-12 or abs(mu_near.imag) > 1e-9:
            break
        moved = False
        for _ in range(_DRIFT_ROUNDS):
            if abs(ms.c[0]) <= opts.tol and not ms.stagnated:
                break
            ms.shift_along_drift(0, float(ms.c[0]) / (1.0 - mu_near.real))
            res, more, why = ms.solve(opts)
            it, moved = it + more, True
            if why:
                return _no_orbit(system, f"Newton did not converge: {why}", notes, it)
        if not moved:
            break
    free = ms.free[0]
    if ms.stagnated:
        notes.append(f"Newton stopped at residual {res:.2g} with a drift along the nearly "
                     "neutral direction")
    T = ms.T
    y_base, mode_base = ms.state(0, ms.xi[0]), ms.modes[0]
    # the orbit from its section crossing
    k = int(np.count_nonzero(system.flow(y_base, mode_base, t_stop=T,
                                         max_events=65536).ev_guard == guard))
    fl = system.flow(y_base, mode_base, guard=guard, n_sec=1, t_max=T + system.step)
    if k == 0 or fl.status != _DONE_SECTION:
        return _no_orbit(system, "the converged orbit does not cross the section", notes, it)
    y_orbit, mode_sec = fl.y, fl.mode
    fl = system.flow(y_orbit, mode_sec, guard=guard, n_sec=k, t_max=1.5 * T, record=True,
                     max_events=65536)
    sec_chart = _Chart.make(system, guard, mode_pre, mode_sec, y_orbit)
    back = sec_chart.project(fl.y)
    ret = float(np.max(np.abs(back - sec_chart.project(y_orbit)) / scale[sec_chart.free]))
    notes.append(f"{len(ms.modes)} shooting nodes; one period integrated in one piece returns "
                 f"to the section state within {ret:.1e} (relative), in {fl.t - T:.1e} s")
    T_rec = fl.t
    modes_seq, _ = _mode_sequence(system, fl, mode_sec, T_rec)
    sym_free = [(v[free], why) for v, why in
                [(system.rhs(y_base, mode_base), "the flow (time shift)"), *sym]
                if np.any(v[free] != 0)]
    M_phys = M * scale[free][:, None] / scale[free][None, :]
    M_user = system.monodromy_to_user(M_phys, free)
    mult, neutral, reasons, sym_res, others = _classify_multipliers(M_phys, sym_free,
                                                                    scale[free])
    # a multiplier this close to the unit circle is beyond the accuracy of M (estimated by
    # how far M is from honouring the exact symmetries)
    margin = 10.0 * sym_res
    undecided = [m for m in others if abs(abs(m) - 1.0) <= margin]
    stable: bool | None = bool(np.all(np.abs(others) < 1.0)) if others.size else True
    if undecided:
        stable = None
        notes.append("stability undetermined: multiplier(s) "
                     + ", ".join(f"|μ| = {abs(m):.10g}" for m in undecided)
                     + f" within the accuracy of the monodromy matrix (±{margin:.1g}) of 1")
    near = [m for m in others if abs(m - 1.0) < _NEARLY_NEUTRAL]
    for m in near:
        rate = abs(math.log(abs(m))) if abs(m) != 1.0 else 0.0
        when = f"e-folding time {T / rate:.3g} s" if rate > 0 else "no growth resolved"
        why = f" ({near_sym[0][1]})" if near_sym else ""
        notes.append(f"nearly neutral multiplier {m.real:.10g}{why}: {when}")
    drift = {}
    for v in ms.drift():
        for name, value in zip(system.state_names, system.to_user(v), strict=True):
            if value != 0.0:
                drift[name] = float(value)
    if drift and abs(ms.c[0]) <= opts.tol:
        drift = {}
    if drift:
        notes.append("periodic up to a drift per period along the nearly neutral direction: "
                     + ", ".join(f"δ{name} = {value:.3g}" for name, value in drift.items()))
    states = fl.rec_y
    t = fl.rec_t
    theta_m, theta_p = system.theta(states)
    dtheta = system.theta_rate(states, fl.rec_mode)
    a1 = _first_harmonic(t, theta_m, dtheta, T)
    half_ptp = 0.5 * (_extreme(t, theta_m, dtheta, True) - _extreme(t, theta_m, dtheta, False))
    # fractions of the integrated span (the segments tile it; the last event time can
    # differ from T by the root-finding tolerance, so normalise by the tiling itself)
    span = sum(m.t_end - m.t_start for m in modes_seq)
    fractions: dict[str, float] = {}
    for m in modes_seq:
        fractions[m.mode] = fractions.get(m.mode, 0.0) + (m.t_end - m.t_start) / span
    impacts = int(np.count_nonzero(np.isin(fl.ev_guard, system.impact_guards)))
    T = float(T)
    fractions = {name: float(value) for name, value in fractions.items()}
    return PeriodicOrbit(
        config=system.config, nonlinearities=system.nl, found=True, reason="", period=T,
        omega=2 * math.pi / T, state=system.to_user(y_orbit),
        state_names=tuple(system.state_names),
        section=section_name, returns=k, residual=float(res), multipliers=mult,
        neutral=neutral, neutral_reasons=reasons, stable=stable,
        symmetry_residual=float(sym_res), monodromy=M_user,
        monodromy_state=system.to_user(y_base),
        monodromy_coordinates=tuple(system.state_names[i] for i in free), t=t,
        theta_m=theta_m, theta_p=theta_p, states=system.to_user(states),
        amplitude_first_harmonic=a1, amplitude_half_ptp=float(half_ptp),
        modes=tuple(modes_seq), mode_fractions=fractions, impacts=impacts, iterations=it,
        step=system.step, drift=drift, notes=tuple(notes))


# =========================================================================== the actuator
def _check_nonlinearities(nonlinearities: Any) -> Nonlinearities:
    if nonlinearities is None:
        return Nonlinearities()
    if not isinstance(nonlinearities, Nonlinearities):
        raise UserInputError(f"nonlinearities must be a Nonlinearities; got {nonlinearities!r}")
    return nonlinearities


def _df_start(system: _Actuator) -> tuple[np.ndarray | None, str]:
    """A state on the describing function's limit cycle, from the linear loop's phasors."""
    p = system.params
    # Loeb's criterion alone: the DF's own amplitude stability (the full label may be
    # "undetermined" where a structural root at s = 0 is neutral, as on the MIL loop)
    cycles = [c for c in limit_cycles(p, system.config) if c.loeb_stable]
    if not cycles:
        return None, "no stable describing-function limit cycle to start from"
    cycle = max(cycles, key=lambda c: c.amplitude)
    lin = Nonlinearities(backlash=True, coulomb=False, chinniah=False, variable_volumes=False)
    arrays = kernel_arrays(p, system.config, lin)
    prm, flags = arrays.prm, arrays.flags
    n = _k.N_ODE
    J = {}
    for bl in (_ok.BL_GAP, _ok.BL_POS):
        base = np.zeros(_k.N_STATE)
        d0 = np.zeros(_k.N_STATE)
        _ok.mode_rhs(base, bl, _ok.M_FREE, _ok.L_FREE, 0.0, prm, flags, d0)
        Jm = np.empty((n, n))
        for i in range(n):
            e = np.zeros(_k.N_STATE)
            e[i] = 1.0
            d = np.zeros(_k.N_STATE)
            _ok.mode_rhs(e, bl, _ok.M_FREE, _ok.L_FREE, 0.0, prm, flags, d)
            Jm[:, i] = d[:n] - d0[:n]  # affine: the difference is the column
        J[bl] = Jm
    A_df = J[_ok.BL_GAP].copy()
    A_df[_k.S_WM] = J[_ok.BL_POS][_k.S_WM]  # the pump torque acts in the DF's linear model
    B_df = J[_ok.BL_POS][:, _k.S_WM] - J[_ok.BL_GAP][:, _k.S_WM]  # pump flow per unit ωp
    B_df[_k.S_WM] = 0.0
    w, amp = cycle.omega, cycle.amplitude
    theta_m = -1j * amp  # θm = A sin(ωt)
    omega_p = 1j * w * cycle.N * theta_m
    Y = np.linalg.solve(1j * w * np.eye(n) - A_df, B_df * omega_p)
    y = np.zeros(_k.N_STATE)
    y[:n] = Y.real
    y[_k.S_X] += system.xd
    b = p.b
    y[_k.S_TP] = -b if amp >= 2 * b else b - amp  # the play operator at θm = 0, rising
    closure = abs(Y[_k.S_TM] - theta_m) / amp
    return y, (f"start from the describing-function cycle θm = {amp:.4g} rad at "
               f"{w:.4g} rad/s (linear-loop closure {closure:.1e})")


def _simulation_start(system: _Actuator, duration: float) -> tuple[np.ndarray | None, str]:
    """The last state of a :func:`~eha_lti.simulate.simulate` run from rest, ``θm(0) = b``.

    ``(None, reason)`` when the simulation diverges.
    """
    p, nl = system.params, system.nl
    theta0 = p.b if system.has_backlash else 0.0
    try:
        r = simulate(p, system.config, f"step:{system.xd!r}", duration=duration,
                     dt=system.step, nonlinearities=nl, theta_m0=theta0, output_dt=duration)
    except SimulationDiverged as err:
        return None, f"diverged: the start's simulation {err}"
    prm = system.prm
    y = np.zeros(_k.N_STATE)
    for name in ("Ic", "omega_m", "theta_m", "P1", "P2", "x", "theta_p"):
        y[STATE_NAMES.index(name)] = getattr(r, name)[-1]
    y[_k.S_V] = r.xdot[-1]
    wm, v, x = y[_k.S_WM], y[_k.S_V], y[_k.S_X]
    omega_d, V_c = float(r.omega_d[-1]), float(r.Vc[-1])
    # the integrator states are not outputs: recover them from ωd and Vc (Eqs. (25)-(27))
    if prm[_k.P_KI] != 0:
        y[_k.S_ZS] = (V_c - prm[_k.P_KP] * (omega_d - wm)) / prm[_k.P_KI]
    if system.config == "mil" and prm[_k.P_GINT] != 0:
        inner = (omega_d - prm[_k.P_KPOS] * (system.xd - x) + prm[_k.P_KB] * v) / prm[
            _k.P_SIGMA]
        y[_k.S_ZI] = (inner - prm[_k.P_GDIR] * (wm - prm[_k.P_A_DP] * v)) / prm[_k.P_GINT]
    return y, f"start from a {duration:g} s simulation (dt = {system.step:g} s, θm(0) = {theta0:g})"


def periodic_orbit(params: EHAParameters, config: str = "mil",
                   nonlinearities: Nonlinearities | None = None, start: Any = "df", *,
                   xd: float = 0.0, section: str | None = None, step: float = 1e-5,
                   tol: float = 1e-10, max_iterations: int = 20, max_transient: float = 30.0,
                   simulation_time: float = 3.0, exact_jacobian: bool = True
                   ) -> PeriodicOrbit:
    """The exact periodic orbit of the nonlinear actuator of [1] and its Floquet multipliers.

    Same model, equations and parameters as :func:`eha_lti.simulate.simulate` with a
    constant demand ``xd``; every switching (backlash contact and gap, motor and load stick
    and slip, friction sign changes) is located exactly (module docstring).

    Parameters
    ----------
    params : EHAParameters
    config : {"conventional", "mil"}
    nonlinearities : Nonlinearities, optional
        Default: all on (as :func:`~eha_lti.simulate.simulate`).  At least one of
        ``backlash`` (with ``b > 0``), ``coulomb`` and ``chinniah`` must be on: something
        must switch.  The Karnopp bands are not used (ideal stick conditions).
    start : {"df", "simulation"}, array or mapping
        ``"df"``: a state built from the linear loop on the describing function's stable
        limit cycle (θm, ω), then a transient; needs the backlash.  ``"simulation"``: the
        last state of a :func:`~eha_lti.simulate.simulate` run of ``simulation_time``
        seconds from rest with ``θm(0) = b``, then a transient.  Or a state (order
        :data:`~eha_lti.simulate.STATE_NAMES`, or a mapping name -> value, others 0).
    xd : float
        Constant position demand [m].
    section : str, optional
        One of :data:`SECTIONS`; default ``"impact+"`` with the backlash, else
        ``"load_breakaway+"`` with the Chinniah friction, else ``"motor_breakaway+"``.
    step : float
        RK4 step [s], ``1e-7 <= step <= 1e-4``; the period converges as ``step⁴``.
    tol : float
        Newton tolerance on the largest defect of the multiple-shooting equations, relative
        to each state's half range on the orbit [-].
    max_iterations : int
        Newton iterations allowed (per solve).
    max_transient : float
        Longest transient integrated before Newton [s].
    simulation_time : float
        Length of the simulation of ``start="simulation"`` [s].
    exact_jacobian : bool
        Without the Chinniah friction and with constant chamber volumes every mode is
        affine: Newton and the monodromy matrix then use the exact flow's Jacobian
        (``expm`` of each mode and the saltation matrices) instead of finite differences of
        the integration (default True; False forces the differences).

    Returns
    -------
    PeriodicOrbit
        ``found=False`` with the reason when there is no orbit (the motion comes to rest,
        diverges, or Newton fails).

    Notes
    -----
    The equations are those of :mod:`eha_lti.simulate`: the load friction of Eqs. (1)-(3),
    the chambers of Eqs. (5)-(6), the load of Eq. (7), the motor of Eqs. (13)-(16), the
    controllers of Eqs. (25)-(27) and Fig. 11 of [1], and the assumed backlash (a play
    operator of half-width ``b``).  The orbit's period is a property of the model; for the
    MIL loop it is very sensitive to the parameters (a 0.03 % change of ``V0`` moves it by
    20 %: the orbit passes close to the unstable equilibrium of the gap phase).

    Raises
    ------
    UserInputError
        A bad argument: unknown config or section, nothing that switches, ``start="df"``
        without backlash, a non-finite or inconsistent start state.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.periodic import periodic_orbit
    >>> from eha_lti.simulate import Nonlinearities
    >>> backlash_only = Nonlinearities(coulomb=False, chinniah=False, variable_volumes=False)
    >>> orbit = periodic_orbit(EHAParameters(), "mil", backlash_only)
    >>> orbit.found, orbit.stable, orbit.returns, orbit.impacts
    (True, True, 4, 8)
    >>> print(f"ω = {orbit.omega:.4f} rad/s, half peak-to-peak θm = {orbit.amplitude_half_ptp:.5f}")
    ω = 9.9466 rad/s, half peak-to-peak θm = 0.02300
    """
    params = check_params(params)
    config = check_config(config, SIMULATED_CONFIGS)
    nl = _check_nonlinearities(nonlinearities)
    has_backlash = nl.backlash and params.b > 0
    if not (has_backlash or nl.coulomb or nl.chinniah):
        raise UserInputError("nonlinearities must switch: backlash (with b > 0), coulomb or "
                             f"chinniah must be on; got {nl!r} with b = {params.b!r}")
    xd = check_number("xd", xd, unit="m")
    if not abs(xd) < params.x0:
        raise UserInputError(f"xd [m] must lie within the stroke, |xd| < x0 = {params.x0:g}; "
                             f"got {xd!r}")
    step = check_number("step", step, low=1e-7, high=1e-4, unit="s")
    tol = check_number("tol", tol, low=0.0, low_open=True, high=1e-3)
    max_iterations = check_int("max_iterations", max_iterations, 1, 200)
    exact_jacobian = check_bool("exact_jacobian", exact_jacobian)
    max_transient = check_number("max_transient", max_transient, low=0.0, low_open=True,
                                 unit="s")
    simulation_time = check_number("simulation_time", simulation_time, low=step, unit="s")
    if section is None:
        section = ("impact+" if has_backlash else "load_breakaway+" if nl.chinniah
                   else "motor_breakaway+")
    section = check_choice("section", section, SECTIONS)
    needs = {"impact": has_backlash, "load": nl.chinniah, "motor": nl.coulomb or has_backlash}
    if not needs[section.split("_")[0].rstrip("+-")]:
        raise UserInputError(f"section {section!r} needs the nonlinearity that switches there "
                             f"(backlash with b > 0, chinniah, or coulomb/backlash for the "
                             f"motor); got {nl!r}")
    affine = not (nl.chinniah or nl.variable_volumes) and exact_jacobian
    system = (_AffineActuator if affine else _Actuator)(params, config, nl, xd, step)
    notes: list[str] = []
    if isinstance(start, str):
        start = check_choice("start", start, ("df", "simulation"))
        if start == "df":
            if not has_backlash:
                raise UserInputError("start='df' needs the backlash (nonlinearities.backlash "
                                     f"and b > 0; b = {params.b!r}): use start='simulation' "
                                     "or a state")
            y0, note = _df_start(system)
            if y0 is None:
                return _no_orbit(system, note, notes)
        else:
            y0, note = _simulation_start(system, simulation_time)
            if y0 is None:
                return _no_orbit(system, note, notes)
        notes.append(note)
    else:
        y0 = _start_state(start, params, has_backlash)
        notes.append("start from the given state")
    opts = _Options(tol=tol, max_iterations=max_iterations, max_transient=max_transient,
                    chunk=0.5, rest_time=2.0, max_returns=40, detect_tol=1e-5)
    return _shoot(system, y0, _SECTION_GUARD[section], section, opts, notes)


def _start_state(start: Any, params: EHAParameters, has_backlash: bool) -> np.ndarray:
    y = np.zeros(_k.N_STATE)
    if isinstance(start, Mapping):
        for key, value in start.items():
            if key not in STATE_NAMES:
                raise UserInputError(f"start: unknown state {key!r}; states are "
                                     f"{', '.join(STATE_NAMES)}")
            y[STATE_NAMES.index(key)] = check_number(f"start[{key!r}]", value)
        if "theta_p" not in start:
            y[_k.S_TP] = y[_k.S_TM] - float(np.clip(y[_k.S_TM], -params.b, params.b))
    else:
        arr = check_real_array("start", start)
        if arr.shape != (_k.N_STATE,):
            raise UserInputError(f"start must be 'df', 'simulation', a mapping of states or a "
                                 f"state of {_k.N_STATE} values (order {', '.join(STATE_NAMES)}"
                                 f"); got shape {arr.shape}")
        y = arr.astype(float).copy()
    b = params.b if has_backlash else 0.0
    if abs(y[_k.S_TM] - y[_k.S_TP]) > b * (1 + 1e-9) + 1e-15:
        raise UserInputError(f"start: theta_p must lie within theta_m ± b = {y[_k.S_TM]:g} ± "
                             f"{b:g} rad; got {y[_k.S_TP]!r}")
    if not abs(y[_k.S_X]) < params.x0:
        raise UserInputError(f"start: x must lie within the stroke, |x| < x0 = {params.x0:g} "
                             f"m; got {y[_k.S_X]!r}")
    return y



class ShootingEquations:
    """The multiple-shooting equations of an exact orbit, as functions of their unknowns and
    of the parameters: what continuation in a parameter needs.

    Built on a found :class:`PeriodicOrbit` of :func:`periodic_orbit`: its nodes are placed
    on that orbit as :func:`periodic_orbit` places them (module docstring, "Section,
    transient, Newton"), with the unknowns ``x = (ξ_0, ..., ξ_{N-1}, T, c)`` (the nodes'
    free coordinates scaled by the states' half ranges, the period [s], the drifts along
    nearly neutral directions) and the equations ``H(x; params)``: each segment's flow ends
    at the next node, then the phase conditions.  With exact symmetries the equations
    outnumber the unknowns and are consistent (solve them by least squares).  The
    parameters enter through the flows only, so a new :class:`EHAParameters` with the same
    nodes, modes and phase conditions gives the equations of the neighbouring orbit.

    Parameters
    ----------
    orbit : PeriodicOrbit
        A found orbit (``orbit.found``).
    params : EHAParameters
        The parameters it was found with.
    xd : float
        Its constant position demand [m].
    exact_jacobian : bool
        As :func:`periodic_orbit`.

    Examples
    --------
    >>> import dataclasses
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.periodic import ShootingEquations, periodic_orbit
    >>> from eha_lti.simulate import Nonlinearities
    >>> P, only = EHAParameters(), Nonlinearities.only("backlash")
    >>> eq = ShootingEquations(periodic_orbit(P, "mil", only), P)
    >>> x = eq.unknowns
    >>> bool(eq.defect(eq.residual(x, P)) < 1e-9)
    True
    >>> q = dataclasses.replace(P, KposMIL=1.001 * P.KposMIL)  # the orbit moves with KposMIL
    >>> bool(eq.defect(eq.residual(x, q)) > 1e-6)
    True
    """

    def __init__(self, orbit: PeriodicOrbit, params: EHAParameters, *, xd: float = 0.0,
                 exact_jacobian: bool = True) -> None:
        if not isinstance(orbit, PeriodicOrbit) or not orbit.found:
            raise UserInputError("orbit must be a found PeriodicOrbit of periodic_orbit")
        if orbit.config not in SIMULATED_CONFIGS:
            raise UserInputError("orbit must be an orbit of the actuator (periodic_orbit), "
                                 "not of a Lur'e loop")
        self.orbit0 = orbit
        self.config = orbit.config
        self.nl = orbit.nonlinearities
        self.xd = check_number("xd", xd, unit="m")
        self.step = orbit.step
        self.guard = _SECTION_GUARD[orbit.section]
        self.section = orbit.section
        self.affine = bool(check_bool("exact_jacobian", exact_jacobian)
                           and not (self.nl.chinniah or self.nl.variable_volumes))
        self._systems: dict[EHAParameters, Any] = {}
        system = self.system(check_params(params))
        y, mode = system.classify(np.asarray(orbit.state, float))
        self.ms = _shooting_nodes(system, y, mode, orbit.period, _scales(orbit.states),
                                  system.symmetries(), system.near_symmetries())
        self.reason = ""

    def system(self, params: EHAParameters) -> Any:
        """The actuator at ``params`` (the last few kept)."""
        if params not in self._systems:
            if len(self._systems) >= 4:
                self._systems.pop(next(iter(self._systems)))
            self._systems[params] = (_AffineActuator if self.affine else _Actuator)(
                params, self.config, self.nl, self.xd, self.step)
        return self._systems[params]

    @property
    def unknowns(self) -> np.ndarray:
        """The current unknowns ``x`` (a copy)."""
        return self.ms.pack()

    @property
    def n_nodes(self) -> int:
        """The number of shooting nodes."""
        return len(self.ms.modes)

    @property
    def period_index(self) -> int:
        """The index of ``T`` in ``x``."""
        return self.ms.layout()[2]

    def _at(self, x: np.ndarray, params: EHAParameters) -> tuple[list[np.ndarray], float,
                                                                  np.ndarray]:
        self.ms.system = self.system(params)
        return self.ms.unpack(np.asarray(x, float))

    def residual(self, x: np.ndarray, params: EHAParameters) -> np.ndarray | None:
        """``H(x; params)``, or None where a segment fails (the reason in ``reason``)."""
        xi, T, c = self._at(x, params)
        if not T > 0:
            self.reason = "T <= 0"
            return None
        R, why = self.ms.residuals(xi, T, c)
        if R is None:
            self.reason = why
            return None
        return self.ms.stack(R, xi[0])

    def jacobian(self, x: np.ndarray, params: EHAParameters) -> np.ndarray | None:
        """``∂H/∂x`` (exact where every mode is affine, else forward differences), or None
        where a segment fails."""
        both = self.linearise(x, params)
        return None if both is None else both[1]

    def linearise(self, x: np.ndarray, params: EHAParameters
                  ) -> tuple[np.ndarray, np.ndarray] | None:
        """``H`` and ``∂H/∂x`` together (one integration of the period where every mode is
        affine), or None where a segment fails."""
        xi, T, c = self._at(x, params)
        if not T > 0:
            self.reason = "T <= 0"
            return None
        Js, dT, why = self.ms.jacobians(xi, T, central=False)
        if Js is None:
            self.reason = why
            return None
        R = [end - xi[(i + 1) % len(xi)] for i, end in enumerate(self.ms.ends)]
        for ck, w in zip(c, self.ms.drift_dirs, strict=True):
            R[-1] = R[-1] - ck * w
        return self.ms.stack(R, xi[0]), self.ms.assemble(Js, dT)

    def defect(self, r: np.ndarray) -> float:
        """The largest defect of the segments' closures in ``H`` (the residual of
        :attr:`PeriodicOrbit.residual`) [-]."""
        return float(np.max(np.abs(r[:self.period_index])))

    def _moved_to(self, x: np.ndarray, params: EHAParameters) -> _MultipleShooting:
        """The equations at ``x`` as a solver of their own at ``params``: the symmetries
        of ``params`` (the line of equilibria moves with ``KposMIL``, for one), the phase
        conditions relative to ``x`` itself."""
        system = self.system(params)
        ms = _MultipleShooting(system, [self.ms.state(i, xi) for i, xi in
                                        enumerate(self._at(x, params)[0])],
                               self.ms.modes, self.ms.d0, self.ms.T0, self.ms.scale,
                               system.symmetries(), system.near_symmetries())
        ms.xi, ms.T, ms.c = self.ms.unpack(np.asarray(x, float))
        ms.xi0_ref = ms.xi[0].copy()
        ms.clearance = self.ms.clearance.copy()
        return ms

    def orbit(self, x: np.ndarray, params: EHAParameters, tol: float = 1e-10,
              max_iterations: int = 20) -> PeriodicOrbit:
        """The :class:`PeriodicOrbit` at a solution ``x`` of the equations at ``params``:
        its multipliers, its drift removed, one period recorded (as
        :func:`periodic_orbit` finishes)."""
        ms = self._moved_to(x, params)
        opts = _Options(tol=tol, max_iterations=max_iterations, max_transient=0.0, chunk=0.5,
                        rest_time=2.0, max_returns=40, detect_tol=1e-5)
        R, why = ms.residuals(ms.xi, ms.T, ms.c)
        if R is None:
            return _no_orbit(ms.system, f"a segment fails at the point ({why})", [])
        res = max(float(np.max(np.abs(r))) for r in R)
        return _finish(ms.system, ms, self.guard, self.section, ms.modes[0], opts,
                       ["from the multiple-shooting equations of a continuation"], res, 0)

    def crowded(self, x: np.ndarray, params: EHAParameters, fraction: float = 0.25) -> bool:
        """Whether a switching of the orbit at ``x`` has come near a node (within
        ``fraction`` of the distance from the node it was placed at): the nodes should be
        placed again."""
        return _crowded_nodes(self._moved_to(x, params), fraction)

    def remeshed(self, x: np.ndarray, params: EHAParameters) -> ShootingEquations:
        """The equations of the same orbit with the nodes placed again on it (and the
        scales taken from it): use after the orbit has changed along a branch."""
        ms = self._moved_to(x, params)
        y0 = ms.state(0, ms.xi[0])
        rec = ms.system.flow(y0, ms.modes[0], t_stop=ms.T, record=True, max_events=65536)
        new = _shooting_nodes(ms.system, y0, ms.modes[0], ms.T, _scales(rec.rec_y),
                              ms.sym_args, ms.near_args)
        out = copy.copy(self)
        out.ms, out._systems = new, dict(self._systems)
        return out


class _AffineActuator(_Actuator):
    """The actuator when every mode is affine: exact flow Jacobians.

    Without the Chinniah friction and with constant chamber volumes every mode's
    right-hand side is affine in the state (``f(y) = A·y + c``: the controllers, the motor
    with a constant Coulomb torque, the viscous load, the constant-volume chambers), so the
    Jacobian of a segment is the product of ``expm(A·τ)`` over its modes and of the
    saltation matrices ``S = I + (f⁺ - f⁻)·aᵀ/(a·f⁻)`` at its switchings (guard gradient
    ``a``) [2].  ``A`` and ``a`` are taken by differences of the mode equations and of the
    guards, exact for affine functions up to rounding.  This is the Jacobian of the exact
    flow, the integration's is that of RK4: they differ by ``O(h⁴)``, which Newton absorbs
    and the multipliers do not see at the default step (the tests hold them against central
    differences of the integration).
    """

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self._A: dict[tuple[int, ...], np.ndarray] = {}

    def mode_matrix(self, mode: tuple[int, ...]) -> np.ndarray:
        """``A = ∂f/∂y`` of the mode (cached)."""
        if mode not in self._A:
            y0 = np.zeros(self.n)
            f0 = self.rhs(y0, mode)
            A = np.empty((self.n, self.n))
            for j in range(self.n):
                e = np.zeros(self.n)
                e[j] = 1.0
                A[:, j] = self.rhs(e, mode) - f0
            self._A[mode] = A
        return self._A[mode]

    def guard_gradient(self, y: np.ndarray, mode: tuple[int, ...], guard: int) -> np.ndarray:
        """``∇g`` of a guard at ``y`` (central differences; the guards are affine)."""
        a = np.empty(self.n)
        for j in range(self.n):
            h = 1e-6 * max(abs(float(y[j])), 1e-3)
            e = np.zeros(self.n)
            e[j] = h
            a[j] = (self.guard(y + e, mode, guard) - self.guard(y - e, mode, guard)) / (2 * h)
        return a

    def flow_jacobian(self, y: np.ndarray, mode: tuple[int, ...], t_stop: float
                      ) -> tuple[_Flow, np.ndarray]:
        """The flow over ``t_stop`` and the Jacobian ``∂y(t_stop)/∂y(0)`` of the exact flow."""
        fl = self.flow(y, mode, t_stop=t_stop, max_events=256)
        eye = np.eye(self.n)
        Phi = eye.copy()
        t_prev, md = 0.0, mode
        for t_ev, g, m_after, y_ev in zip(fl.ev_t, fl.ev_guard, fl.ev_mode, fl.ev_y,
                                          strict=True):
            Phi = scipy.linalg.expm(self.mode_matrix(md) * (float(t_ev) - t_prev)) @ Phi
            after = tuple(int(m) for m in m_after)
            a = self.guard_gradient(y_ev, md, int(g))
            f_minus, f_plus = self.rhs(y_ev, md), self.rhs(y_ev, after)
            denom = float(a @ f_minus)
            if denom != 0.0:
                Phi = (eye + np.outer(f_plus - f_minus, a) / denom) @ Phi
            t_prev, md = float(t_ev), after
        Phi = scipy.linalg.expm(self.mode_matrix(md) * (fl.t - t_prev)) @ Phi
        return fl, Phi

    def constraint_map(self, mode: tuple[int, ...]) -> np.ndarray:
        """``∂y/∂y`` of a perturbation followed by the mode's constraints: θp slaved to θm
        in contact, a stuck velocity held at 0."""
        E = np.eye(self.n)
        bl, mo, ld = mode
        if bl != _ok.BL_GAP:
            E[_k.S_TP, :] = 0.0
            E[_k.S_TP, _k.S_TM] = 1.0
        if mo == _ok.M_STUCK:
            E[_k.S_WM, :] = 0.0
        if ld == _ok.L_STUCK:
            E[_k.S_V, :] = 0.0
        return E

# =========================================================================== Lur'e loops
@dataclass(frozen=True)
class Relay:
    """Ideal relay ``u = T·sign(e)`` (no hysteresis) for :func:`loop_periodic_orbit`.

    Parameters
    ----------
    T : float
        Output level [unit of u], > 0.

    Examples
    --------
    >>> from eha_lti.periodic import Relay
    >>> Relay(2.0)
    Relay(T=2.0)
    >>> Relay(0.0)
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: Relay.T must be a finite number > 0; got 0.0
    """

    T: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "T", check_number("Relay.T", self.T, low=0.0, low_open=True))


@dataclass(frozen=True)
class Play:
    """Play operator (backlash) of half-width ``b``, slope 1, for :func:`loop_periodic_orbit`.

    Input ``e`` (θm), output ``u`` (θp): ``u`` stays in ``[e - b, e + b]`` and moves only
    when pushed (contact at ``e - u = b`` while ``ė >= 0``, at ``-b`` while ``ė <= 0``).

    Parameters
    ----------
    b : float
        Half-width [unit of e], > 0 (total free play ``2b``).

    Examples
    --------
    >>> from eha_lti.periodic import Play
    >>> Play(0.01)
    Play(b=0.01)
    """

    b: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "b", check_number("Play.b", self.b, low=0.0, low_open=True))


def _as_loop_nonlinearity(nonlinearity: Any) -> Relay | Play:
    if isinstance(nonlinearity, (Relay, Play)):
        return nonlinearity
    if isinstance(nonlinearity, CoulombNonlinearity):
        return Relay(nonlinearity.T)
    if isinstance(nonlinearity, (PlayOperator, BacklashNonlinearity)):
        k = getattr(nonlinearity, "k", 1.0)
        if k != 1.0:
            raise UserInputError(f"nonlinearity: a backlash of slope k = {k!r} is not "
                                 "supported (slope 1 only)")
        return Play(nonlinearity.b)
    raise UserInputError("nonlinearity must be Relay(T), Play(b), a CoulombNonlinearity, a "
                         f"PlayOperator or a BacklashNonlinearity; got {nonlinearity!r}")


# grid steps propagated at once by the loops' exact flow
_BLOCK = 64
# guard indices of the loops
_LG_TO_MINUS, _LG_TO_PLUS = 0, 1  # relay
_LG_IMPACT_POS, _LG_IMPACT_NEG, _LG_RELEASE = 0, 1, 2  # play
# modes: relay (+1: u = +T, -1: u = -T); play (0 gap, 1 contact+, 2 contact-)


class _Loop:
    """A linear loop ``L`` closed through a relay or a play operator, propagated exactly.

    Convention: ``L`` maps the nonlinearity's output ``u`` to ``y``; the nonlinearity's
    input is ``e = -y`` and ``u = N(e)``, so that the describing function closes the loop
    as ``1 + N·L = 0``.
    """

    kind = "loop"
    config = "loop"

    def __init__(self, L: control.StateSpace, nl: Relay | Play, step: float) -> None:
        A = np.asarray(L.A, float)
        # Internally the states are balanced (x = s·x̃, LAPACK's diagonal balancing of A): a
        # realization whose entries span many decades (the actuator's backlash cut: 1e-21
        # to 1e8) otherwise loses the small states in the roundoff of the propagation.
        if A.size:
            _, (s, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        else:
            s = np.ones(0)
        self.x_scale = np.asarray(s, float)
        self.A = A / self.x_scale[:, None] * self.x_scale[None, :]
        self.B = np.asarray(L.B, float)[:, 0] / self.x_scale
        self.C = np.asarray(L.C, float)[0] * self.x_scale
        self.D = float(np.asarray(L.D)[0, 0])
        self.nx = self.A.shape[0]
        self.nonlinearity = nl
        self.relay = isinstance(nl, Relay)
        self.level = nl.T if isinstance(nl, Relay) else 0.0  # the relay's output [unit of u]
        self.half_width = nl.b if isinstance(nl, Play) else 0.0  # the play's b [unit of e]
        self.nl = f"relay(T={nl.T:g})" if isinstance(nl, Relay) else f"play(b={nl.b:g})"
        self.n = self.nx if self.relay else self.nx + 1
        self.state_names = tuple(f"x{i}" for i in range(self.nx)) + (() if self.relay
                                                                      else ("u",))
        self.step = step
        self.impact_guards = () if self.relay else (_LG_IMPACT_POS, _LG_IMPACT_NEG)
        self.speeds = np.arange(self.n)
        m = self.n + 1  # augmented with the constant 1
        self.aug: dict[int, np.ndarray] = {}
        if self.relay:
            for s in (1, -1):
                Ma = np.zeros((m, m))
                Ma[:self.nx, :self.nx] = self.A
                Ma[:self.nx, -1] = s * self.level * self.B
                self.aug[s] = Ma
        else:
            Mg = np.zeros((m, m))
            Mg[:self.nx, :self.nx] = self.A
            Mg[:self.nx, self.nx] = self.B
            Mc = Mg.copy()
            Mc[self.nx, :self.n] = -(self.C @ Mg[:self.nx, :self.n]) / (1.0 + self.D)
            self.aug = {0: Mg, 1: Mc, 2: Mc}
        self._pow: dict[int, np.ndarray] = {}

    # --- modes and guards ---------------------------------------------------------------------
    def e_of(self, z: np.ndarray) -> float:
        u = self.level * 0.0 if self.relay else z[self.nx]
        return float(-(self.C @ z[:self.nx] + self.D * u))

    def guard_rows(self, mode: int) -> dict[int, np.ndarray]:
        """Active guards of ``mode`` as rows ``a`` with ``g = a·(z, 1)``."""
        m = self.n + 1
        if self.relay:
            a = np.zeros(m)
            a[:self.nx] = -self.C  # e = -C x
            return {_LG_TO_MINUS: a} if mode == 1 else {_LG_TO_PLUS: -a}
        b = self.half_width
        if mode == 0:
            # e - u = -(C x + D u) - u
            d = np.zeros(m)
            d[:self.nx] = -self.C
            d[self.nx] = -(self.D + 1.0)
            pos = -d.copy()
            pos[-1] = b  # b - (e - u)
            neg = d.copy()
            neg[-1] = b  # b + (e - u)
            return {_LG_IMPACT_POS: pos, _LG_IMPACT_NEG: neg}
        row = self.aug[mode][self.nx].copy()  # u̇ = ė in contact
        return {_LG_RELEASE: row if mode == 1 else -row}

    def guard(self, z: np.ndarray, mode: tuple[int, ...], guard: int) -> float:
        rows = self.guard_rows(mode[0])
        if guard not in rows:
            return math.inf
        return float(rows[guard] @ np.append(z, 1.0))

    def classify(self, z: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        z = np.array(z, dtype=float)
        if self.relay:
            e = self.e_of(z)
            if e == 0.0:
                e = float(-self.C @ (self.A @ z))  # the sign it takes next
            return z, (1 if e >= 0 else -1,)
        b = self.half_width
        d = self.e_of(z) - z[self.nx]
        rate = float(self.aug[1][self.nx] @ np.append(z, 1.0))
        if d >= b * (1 - 1e-9) and rate > 0:
            return z, (1,)
        if d <= -b * (1 - 1e-9) and rate < 0:
            return z, (2,)
        return z, (0,)

    def mode_name(self, mode: tuple[int, ...]) -> str:
        if self.relay:
            return "relay+" if mode[0] == 1 else "relay-"
        return ("gap", "contact+", "contact-")[mode[0]]

    def fixed_coords(self, mode: tuple[int, ...]) -> set[int]:
        return {self.nx} if (not self.relay and mode[0] != 0) else set()

    def constrain(self, z: np.ndarray, mode: tuple[int, ...]) -> None:
        if self.relay or mode[0] == 0:
            return
        b = self.half_width
        # u = e ∓ b with e = -(C x + D u): u (1 + D) = -C x ∓ b
        s = -b if mode[0] == 1 else b
        z[self.nx] = (-(self.C @ z[:self.nx]) + s) / (1.0 + self.D)

    def section_coords(self, guard: int) -> tuple[int, int | None]:
        if not self.relay:
            return self.nx, None
        return int(np.argmax(np.abs(self.C))), None  # the coordinate e depends on most

    def rhs(self, z: np.ndarray, mode: tuple[int, ...]) -> np.ndarray:
        key = mode[0]
        return (self.aug[key] @ np.append(z, 1.0))[:self.n]

    def switch(self, guard: int, z: np.ndarray, mode: int) -> int:
        if self.relay:
            return -1 if guard == _LG_TO_MINUS else 1
        if guard == _LG_IMPACT_POS:
            self.constrain(z, (1,))
            return 1
        if guard == _LG_IMPACT_NEG:
            self.constrain(z, (2,))
            return 2
        return 0

    # --- integration ----------------------------------------------------------------------------
    def _powers(self, mode: int) -> np.ndarray:
        """``expm(M·k·step)`` for ``k = 1 … _BLOCK``, stacked (computed once per mode)."""
        if mode not in self._pow:
            Ma = self.aug[mode]
            self._pow[mode] = np.array([scipy.linalg.expm(Ma * (k + 1) * self.step)
                                        for k in range(_BLOCK)])
        return self._pow[mode]

    def _first_event(self, md: int, w: np.ndarray, W: np.ndarray, h: np.ndarray,
                     armed: dict[int, bool]) -> tuple[int, int, float]:
        """The earliest switching on the grid ``w, W[0], W[1], …`` (steps ``h``).

        Returns ``(guard, interval, τ)``, ``guard = -1`` when none.
        """
        Ma = self.aug[md]
        P = np.vstack([w[None, :], W])
        best = (-1, W.shape[0] + 1, math.inf)
        for g, a in self.guard_rows(md).items():
            G = P @ a
            pos = G > 0.0
            armed_at = np.logical_or.accumulate(np.concatenate([[armed[g] or pos[0]], pos[1:-1]]))
            cross = np.flatnonzero(armed_at & (G[1:] <= 0.0))
            j_cross = int(cross[0]) if cross.size else G.size
            S = P @ (Ma.T @ a)
            dips = np.flatnonzero(armed_at[:j_cross] & (S[:-1][:j_cross] < 0.0)
                                  & (S[1:][:j_cross] > 0.0))
            found: tuple[int, float] | None = None
            for j in dips:
                tau_min, g_min = _hermite_min(G[j], G[j + 1], S[j], S[j + 1], h[j])
                if tau_min > 0.0 and g_min <= 0.0:
                    if float(a @ (scipy.linalg.expm(Ma * tau_min) @ P[j])) <= 0.0:
                        found = (int(j), tau_min)
                        break
            if found is None and cross.size:
                found = (j_cross, float(h[j_cross]))
            if found is None:
                continue
            j_ev, hi = found

            def fun(tau: float, a: np.ndarray = a, start: np.ndarray = P[j_ev]) -> float:
                return float(a @ (scipy.linalg.expm(Ma * tau) @ start))

            tau = brentq(fun, 0.0, hi, xtol=1e-15 * self.step, rtol=1e-15, maxiter=200) \
                if fun(0.0) > 0.0 else 0.0
            if (j_ev, tau) < best[1:]:
                best = (g, j_ev, tau)
        return best if best[0] >= 0 else (-1, -1, math.inf)

    def flow(self, z: np.ndarray, mode: tuple[int, ...], t_stop: float = 0.0,
             guard: int = -1, n_sec: int = -1, t_max: float = 0.0, record: bool = False,
             max_events: int = 4096) -> _Flow:
        w = np.append(np.asarray(z, float), 1.0)
        md = mode[0]
        t = 0.0
        t_end = t_stop if t_stop > 0 else t_max
        ev_t: list[float] = []
        ev_g: list[int] = []
        ev_m: list[int] = []
        ev_y: list[np.ndarray] = []
        rec_t: list[np.ndarray] = [np.zeros(1)] if record else []
        rec_y: list[np.ndarray] = [w[None, :-1].copy()] if record else []
        rec_m: list[np.ndarray] = [np.array([md])] if record else []
        armed = {g: bool(a @ w > 0) for g, a in self.guard_rows(md).items()}
        n_hit = 0
        status = _MAX_TIME
        bound = 1e12 * (1.0 + float(np.max(np.abs(w))))
        same_instant = 0
        y_lo, y_hi = w[:-1].copy(), w[:-1].copy()
        while t < t_end:
            n_full = min(_BLOCK, int(math.floor((t_end - t) / self.step * (1 + 1e-12))))
            if n_full > 0:
                W = self._powers(md)[:n_full] @ w
                h = np.full(n_full, self.step)
                times = t + self.step * np.arange(1, n_full + 1)
            else:
                W = np.zeros((0, w.size))
                h = np.zeros(0)
                times = np.zeros(0)
            if n_full < _BLOCK and (t_end - t) - n_full * self.step > 1e-12 * self.step:
                rest = (t_end - t) - n_full * self.step
                last = W[-1] if n_full else w
                W = np.vstack([W, scipy.linalg.expm(self.aug[md] * rest) @ last])
                h = np.append(h, rest)
                times = np.append(times, t_end)
            if times.size == 0:  # within roundoff of the end
                t = t_end
                status = _DONE_TIME if t_stop > 0 else _MAX_TIME
                break
            times[-1] = min(times[-1], t_end)
            g, j, tau = self._first_event(md, w, W, h, armed)
            seen = W[:j, :-1] if g >= 0 else W[:, :-1]
            if seen.size:
                y_lo = np.minimum(y_lo, seen.min(axis=0))
                y_hi = np.maximum(y_hi, seen.max(axis=0))
            if g >= 0:
                start = W[j - 1] if j > 0 else w
                t_ev = (times[j - 1] if j > 0 else t) + tau
                keep_t, keep_y = times[:j], W[:j]
                w = scipy.linalg.expm(self.aug[md] * tau) @ start
                zz = w[:-1].copy()
                md = self.switch(g, zz, md)
                w[:-1] = zz
                t = t_ev
                ev_t.append(t)
                ev_g.append(g)
                ev_m.append(md)
                ev_y.append(zz.copy())
                armed = {gg: bool(a @ w > 0) for gg, a in self.guard_rows(md).items()}
                same_instant = same_instant + 1 if (j == 0 and tau == 0.0) else 0
                if record:
                    rec_t.extend([keep_t, np.array([t])])
                    rec_y.extend([keep_y[:, :-1], zz[None, :]])
                    rec_m.extend([np.full(j, rec_m[-1][-1]), np.array([md])])
            else:
                if record:
                    rec_t.append(times)
                    rec_y.append(W[:, :-1])
                    rec_m.append(np.full(times.size, md))
                w = W[-1].copy()
                t = float(times[-1])
                for gg, a in self.guard_rows(md).items():
                    if not armed[gg] and bool(np.any(W @ a > 0)):
                        armed[gg] = True
            if not np.all(np.abs(w) <= bound):
                status = _DIVERGED
                break
            if g >= 0 and same_instant > 50:
                status = _ok.ZENO
                break
            if g >= 0 and g == guard:
                n_hit += 1
                if n_sec > 0 and n_hit >= n_sec:
                    status = _DONE_SECTION
                    break
            if t_stop > 0 and t >= t_stop:
                status = _DONE_TIME
                break
        def cat(parts: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(shape)

        return _Flow(status, w[:-1].copy(), (md,), t, np.array(ev_t), np.array(ev_g, int),
                     np.array(ev_m, int).reshape(-1, 1), np.array(ev_y).reshape(-1, self.n),
                     cat(rec_t, (0,)), cat(rec_y, (0, self.n)).reshape(-1, self.n),
                     cat(rec_m, (0,)).astype(int).reshape(-1, 1), y_lo, y_hi)

    def flow_jacobian(self, z: np.ndarray, mode: tuple[int, ...], t_stop: float
                      ) -> tuple[_Flow, np.ndarray]:
        """The flow over ``t_stop`` and its exact Jacobian ``∂z(t_stop)/∂z(0)``.

        The product of the modes' ``expm(M τ)`` and of the saltation matrices
        ``S = I + (f⁺ - f⁻) aᵀ/(a·f⁻)`` at the switchings (guard row ``a``) [2].
        """
        fl = self.flow(z, mode, t_stop=t_stop, max_events=256)
        n = self.n
        Phi = np.eye(n)
        t_prev, md = 0.0, mode[0]
        w = np.append(np.asarray(z, float), 1.0)
        for t_ev, g, m_after, z_after in zip(fl.ev_t, fl.ev_guard, fl.ev_mode[:, 0], fl.ev_y,
                                             strict=True):
            E = scipy.linalg.expm(self.aug[md] * (t_ev - t_prev))
            Phi = E[:n, :n] @ Phi
            w_before = E @ w
            w_after = np.append(z_after, 1.0)
            a = self.guard_rows(md)[int(g)][:n]
            f_minus = (self.aug[md] @ w_before)[:n]
            f_plus = (self.aug[int(m_after)] @ w_after)[:n]
            Phi = (np.eye(n) + np.outer(f_plus - f_minus, a) / float(a @ f_minus)) @ Phi
            t_prev, md, w = float(t_ev), int(m_after), w_after
        E = scipy.linalg.expm(self.aug[md] * (fl.t - t_prev))
        Phi = E[:n, :n] @ Phi
        return fl, Phi

    def constraint_map(self, mode: tuple[int, ...]) -> np.ndarray:
        """``∂z/∂z`` of a perturbation followed by the mode's constraint (u slaved)."""
        E = np.eye(self.n)
        if not self.relay and mode[0] != 0:
            E[self.nx, :] = 0.0
            E[self.nx, :self.nx] = -self.C / (1.0 + self.D)
        return E

    def symmetries(self) -> list[tuple[np.ndarray, str]]:
        """Equilibrium shifts that leave every mode's field and every guard unchanged."""
        if self.relay:
            K = np.vstack([self.A, self.C[None, :]])
            why = "a shift of the loop's states unseen by e (A·δx = 0, C·δx = 0)"
        else:
            top = np.hstack([self.A, self.B[:, None]])
            bottom = np.append(self.C, 1.0 + self.D)[None, :]
            K = np.vstack([top, bottom])
            why = ("an equilibrium shift of (x, u) moving e with u (A·δx + B·δu = 0, "
                   "C·δx + (1 + D)·δu = 0)")
        null = scipy.linalg.null_space(K, rcond=1e-12)
        return [(null[:, i], why) for i in range(null.shape[1])]

    def near_symmetries(self) -> list[tuple[np.ndarray, str]]:
        return []

    def to_user(self, states: np.ndarray) -> np.ndarray:
        """States in ``L``'s own coordinates (rows or one state)."""
        out = np.array(states, dtype=float, copy=True)
        out[..., :self.nx] *= self.x_scale
        return out

    def monodromy_to_user(self, M: np.ndarray, free: np.ndarray) -> np.ndarray:
        """``M`` in ``L``'s own coordinates (``x = s·x̃``)."""
        s = np.ones(self.n)
        s[:self.nx] = self.x_scale
        return M * s[free][:, None] / s[free][None, :]

    def from_user(self, state: np.ndarray) -> np.ndarray:
        out = np.array(state, dtype=float, copy=True)
        out[..., :self.nx] /= self.x_scale
        return out

    def theta(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = states[:, :self.nx]
        if self.relay:
            e = -(x @ self.C)
            return e, self.level * np.sign(e)
        u = states[:, self.nx]
        return -(x @ self.C + self.D * u), u

    def theta_rate(self, states: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """de/dt at the recorded states (each with its mode's field)."""
        rates = np.empty_like(states)
        ones = np.ones((states.shape[0], 1))
        for mode, Ma in self.aug.items():
            sel = modes[:, 0] == mode
            if np.any(sel):
                rates[sel] = (np.hstack([states[sel], ones[sel]]) @ Ma.T)[:, :self.n]
        u_rate = 0.0 if self.relay else rates[:, self.nx]
        return -(rates[:, :self.nx] @ self.C + self.D * u_rate)


def _hermite_min(g0: float, g1: float, s0: float, s1: float, h: float) -> tuple[float, float]:
    tau, value = _ok.hermite_dip(g0, g1, s0, s1, h)
    return float(tau), float(value)


def loop_periodic_orbit(L: Any, nonlinearity: Any, start: Any = "df", *,
                        step: float | None = None, tol: float = 1e-11,
                        max_iterations: int = 20, max_transient: float | None = None
                        ) -> PeriodicOrbit:
    """The exact periodic orbit of a linear loop closed through a relay or a play operator.

    The loop: ``L`` (SISO, continuous-time, proper) maps the nonlinearity's output ``u`` to
    ``y``; the nonlinearity's input is ``e = -y`` and ``u = N(e)``.  The describing
    function closes this loop as ``1 + N(A)·L(jω) = 0``.  For the actuator's backlash cut
    ``L = loops.open_loop(p, config, "backlash") = -θm/θp``: ``e = θm``, ``u = θp``, the
    model of the describing function (the load torque acts on the motor even in the gap,
    unlike the nonlinear actuator).  Between switchings the loop is linear and is
    propagated exactly; the switchings are located on the exact trajectory.

    Parameters
    ----------
    L : control.LTI
        The loop (converted to state space).  With a relay it must be strictly proper.
    nonlinearity : Relay, Play, CoulombNonlinearity, PlayOperator or BacklashNonlinearity
        The relay ``u = T sign(e)`` or the play operator of half-width ``b``.
    start : "df", (amplitude, omega) or array
        ``"df"``: the stable describing-function limit cycle of the largest amplitude;
        ``(amplitude, omega)``: a state built from the linear loop at that first
        harmonic of ``e`` [unit of e], [rad/s]; or the loop's state (``L``'s states, then
        ``u`` for the play operator).  A transient is integrated before Newton.
    step : float, optional
        Grid on which switchings are searched [s] (their instants are exact whatever it
        is); default: a 200th of the start's period or ``0.2/max|eig(A)|`` if smaller.
    tol : float
        Newton tolerance on the largest defect of the multiple-shooting equations, relative
        to each state's half range [-].
    max_iterations : int
        Newton iterations allowed (per solve).
    max_transient : float, optional
        Longest transient [s]; default 200 start periods.

    Returns
    -------
    PeriodicOrbit
        ``config="loop"``; ``theta_m``/``theta_p`` are ``e``/``u``, the states in ``L``'s
        own coordinates.

    Raises
    ------
    UserInputError
        ``L`` not a SISO continuous-time proper LTI system (strictly proper for a relay),
        an unknown nonlinearity, or a bad start.

    Examples
    --------
    The relay loop of Tsypkin's example, ``L = 1/(s(s+1)(s+2))``: the describing function
    puts the cycle at ``ω = √2`` (period 4.443 s); the exact half period solves
    ``θ + tanh θ = 4 tanh(θ/2)``:

    >>> import control
    >>> from eha_lti.periodic import Relay, loop_periodic_orbit
    >>> orbit = loop_periodic_orbit(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]), Relay(1.0))
    >>> round(orbit.period, 6), round(orbit.omega, 6), orbit.stable
    (4.551071, 1.380595, True)
    >>> round(orbit.amplitude_first_harmonic, 4), round(orbit.amplitude_half_ptp, 4)
    (0.2226, 0.22)
    """
    if not isinstance(L, control.LTI):
        raise UserInputError(f"L must be a python-control LTI system; got {type(L).__name__}")
    try:
        Lss = as_siso_ss(L)
    except (TypeError, ValueError) as err:
        raise UserInputError(f"L: {err}") from None
    nl = _as_loop_nonlinearity(nonlinearity)
    D = float(np.asarray(Lss.D)[0, 0])
    if isinstance(nl, Relay) and D != 0.0:
        raise UserInputError(f"L must be strictly proper (D = 0) for a relay loop; got D = {D!r}")
    if isinstance(nl, Play) and 1.0 + D == 0.0:
        raise UserInputError("L: 1 + D must not be 0 for a play-operator loop")
    tol = check_number("tol", tol, low=0.0, low_open=True, high=1e-3)
    max_iterations = check_int("max_iterations", max_iterations, 1, 200)
    poles = np.linalg.eigvals(np.asarray(Lss.A, float)) if Lss.nstates else np.zeros(1)
    rho = float(np.max(np.abs(poles))) if poles.size else 1.0
    df_cycles = None
    if isinstance(start, str):
        check_choice("start", start, ("df",))
        df_cycles = _loop_df_cycles(Lss, nl, rho)
        if not df_cycles:
            dummy = _Loop(Lss, nl, 1.0 / max(rho, 1e-6))
            return _no_orbit(dummy, "no stable describing-function limit cycle to start from",
                             [])
        amp, omega = df_cycles
        start_pair: tuple[float, float] | None = (amp, omega)
    elif (isinstance(start, (tuple, list)) and len(start) == 2
          and not isinstance(start[0], (list, tuple, np.ndarray))):
        amp = check_number("start amplitude", start[0], low=0.0, low_open=True)
        omega = check_number("start omega", start[1], low=0.0, low_open=True, unit="rad/s")
        start_pair = (amp, omega)
    else:
        start_pair = None
        omega = math.nan
    period_guess = 2 * math.pi / omega if start_pair is not None else 2 * math.pi / max(
        rho, 1e-6)
    if step is None:
        step = min(period_guess / 200.0, 0.2 / max(rho, 1e-12))
    step = check_number("step", step, low=0.0, low_open=True, unit="s")
    system = _Loop(Lss, nl, step)
    if start_pair is not None:
        z0 = _loop_start_state(system, *start_pair)
        notes = [f"start from the first harmonic e = {start_pair[0]:.4g}·sin(ωt), "
                 f"ω = {start_pair[1]:.4g} rad/s"]
    else:
        z0 = check_real_array("start", start)
        if z0.shape != (system.n,):
            raise UserInputError(f"start must be 'df', (amplitude, omega) or a state of "
                                 f"{system.n} values; got shape {z0.shape}")
        z0 = system.from_user(z0.astype(float))
        notes = ["start from the given state"]
        if not system.relay:
            d = system.e_of(z0) - z0[system.nx]
            if abs(d) > system.half_width * (1 + 1e-9):
                raise UserInputError(f"start: the play operator's state must satisfy "
                                     f"|e - u| <= b = {system.half_width:g}; got {d!r}")
    if max_transient is None:
        max_transient = 200.0 * period_guess
    max_transient = check_number("max_transient", max_transient, low=0.0, low_open=True,
                                 unit="s")
    opts = _Options(tol=tol, max_iterations=max_iterations, max_transient=max_transient,
                    chunk=5.0 * period_guess, rest_time=20.0 * period_guess, max_returns=20,
                    detect_tol=1e-5)
    guard = _LG_TO_PLUS if system.relay else _LG_IMPACT_POS
    section = "switch+" if system.relay else "impact+"
    return _shoot(system, z0, guard, section, opts, notes)


def _loop_df_cycles(L: control.StateSpace, nl: Relay | Play, rho: float
                    ) -> tuple[float, float] | None:
    """``(A, ω)`` of the stable describing-function cycle of the largest amplitude, if any."""
    nonlinearity: Any
    if isinstance(nl, Relay):
        nonlinearity = CoulombNonlinearity(nl.T)  # the relay's DF, 4T/(πA)
        amps = nl.T * np.geomspace(1e-6, 1e6, 600)
    else:
        nonlinearity = BacklashNonlinearity(nl.b)
        amps = nl.b * (1.0 + np.logspace(-8, 4, 600))
    hi = 1e2 * max(1.0, rho)
    omega = np.logspace(-3, math.log10(hi), 2000)
    cycles = [c for c in find_limit_cycles(L, nonlinearity, amps, omega) if c.loeb_stable]
    if not cycles:
        return None
    c = max(cycles, key=lambda c: c.amplitude)
    return c.amplitude, c.omega


def _loop_start_state(system: _Loop, amp: float, omega: float) -> np.ndarray:
    """The loop's state where ``e = amp·sin(ωt)`` crosses 0 upwards, from its first harmonic."""
    if system.relay:
        N = complex(4 * system.level / (math.pi * amp))
    else:
        N = complex(BacklashNonlinearity(system.half_width).describing_function(amp))
    E = -1j * amp
    X = np.linalg.solve(1j * omega * np.eye(system.nx) - system.A, system.B * (N * E))
    z = np.zeros(system.n)
    z[:system.nx] = X.real
    if not system.relay:
        b = system.half_width
        u = -b if amp >= 2 * b else b - amp  # the play operator at that phase
        z[system.nx] = u
        d = system.e_of(z) - u  # the loop's own e there need not be 0: keep |e - u| <= b
        if abs(d) > b:
            z[system.nx] = system.e_of(z) - math.copysign(b, d)
    return z
