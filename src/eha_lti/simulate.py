"""Time-domain simulation of the whole nonlinear actuator of [1], both controllers.

:func:`simulate` integrates the actuator with its backlash, Coulomb motor friction with
stiction, Chinniah load friction and variable chamber volumes (each switchable through
:class:`Nonlinearities`), under the conventional or the multiple-inner-loop controller,
for a step, sine, square or sampled position demand (:class:`Demand`).  It returns a
:class:`SimulationResult` of named arrays.  :func:`measure_oscillation` measures a
sustained oscillation (amplitude, frequency) for comparison with describing-function
predictions.

The model
---------
SI units throughout; angles [rad], speeds [rad/s], pressures gauge [Pa].

Motor, Eqs. (13)-(16) of [1]::

    Lc dIc/dt  = Vc - Rc Ic - Kω ωm
    Jpm dωm/dt = Kc Ic - (Kpvisc + Kfric) ωm - T_f - c·Dp (P1 - P2 + 2 Ppipe)
    dθm/dt     = ωm

``T_f`` is the Coulomb torque ``TDB·sign(ωm)`` with stiction (below); with
``coulomb=False`` it is the constant ``TDB`` of the linear model's disturbance input.
``c`` is 1 while the backlash is in contact and 0 in the gap: the massless pump carries no
torque across the gap.  ``2 Dp Ppipe`` is the linear model's pipe-pressure torque, kept as
a constant disturbance transmitted with the pump torque.

Backlash (assumed, not in the paper; half-width ``b``, total free play ``2 b``): a play
operator between θm and the pump angle θp, a state of the model (never a stateful callable
in ``control.interconnect``).  ``θp`` stays in ``[θm - b, θm + b]``; the backlash is in
contact (``c = 1``) when ``θm - θp = +b`` and ``ωm >= 0`` or ``θm - θp = -b`` and
``ωm <= 0``; then ``ωp = ωm``, otherwise ``ωp = 0``.  The pump holds its angle in the gap
(the play operator of the describing function of Eq. (4)).  With ``b = 0`` or
``backlash=False``, ``θp = θm`` always.

Chambers, Eqs. (5)-(6) per side, with volumes ``V1 = Vl + A (x0 + x)``,
``V2 = Vl + A (x0 - x)`` (``Vl = V0``, the line volume per side, for
``compliance="printed"``; ``Vl = 0`` for ``"chambers"``)::

    (V1/βe) dP1/dt =  Dp ωp - A ẋ - ξ (P1 - P2) - L P1 - 2 ξ Ppipe
    (V2/βe) dP2/dt = -Dp ωp + A ẋ + ξ (P1 - P2) - L P2 + 2 ξ Ppipe

The pump delivers ``Dp ωp`` into side 1 and draws it from side 2; ``ξ (P1 - P2)`` is its
cross-port leakage from side 1 to side 2; ``L P1`` and ``L P2`` are the actuator leakages of
Eqs. (5)-(6) out of each chamber; ``∓ 2 ξ Ppipe`` is the pipe-pressure flow of Eq. (11).
Leakage split, derived: with ``V1 = V2 = Vc`` (``x = 0``), the difference of the two
equations, halved, is ``(Vc/(2βe)) d(P1-P2)/dt = Dp ωp - A ẋ - (ξ + L/2)(P1-P2) - 2ξ Ppipe``
and with ``F = A (P1 - P2)``::

    (Vc/(2 βe A)) dF/dt = Dp ωp - A ẋ - ((L/2 + ξ)/A) F - 2 ξ Ppipe,

i.e. ``F = GH·(Dp ωp - A ẋ - 2ξ Ppipe)`` with ``GH = 1/(C s + (L/2 + ξ)/A)`` of Eq. (12)
and ``C = Vc/(2 βe A)``: ``C = x0/(2βe)`` for ``"chambers"`` (``Vc = A x0``) and
``C = (x0 + V0/A)/(2βe)`` for ``"printed"``, which is the printed ``x0/βe`` exactly when
``V0 = A x0`` (Table 1: ``V0 = 6.85e-5`` m³, ``A x0 = 6.8478e-5`` m³, 0.03 % apart).  The
common-mode pressure ``(P1 + P2)/2`` is an extra mode (``-L βe/Vc``, about -1.5 1/s),
decoupled at ``x = 0`` and at rest at 0 from zero initial pressures.  Gauge pressures may go
negative (no cavitation or relief-valve model: the paper gives none).

Load, Eq. (7) with Table 1's damping ``B`` (when ``params.B_time_domain``) and the Chinniah
friction of Eqs. (1)-(3)::

    M dẋ/dt = A (P1 - P2) - B ẋ - F_f(ẋ),   F_f = sign(ẋ)(a1 ẋ² + a3) + a2 ẋ

``a2 < 0`` (Table: -1450 N·s/m) is a negative viscous slope (Stribeck-like): sliding
friction falls from ``a3 = 46`` N at rest to ``a3 - a2²/(4 a1) ≈ 21`` N at
``ẋ = -a2/(2 a1) ≈ 0.035`` m/s, then rises.  With B = 2000 N·s/m the net small-speed damping
``B + a2 = 550`` N·s/m stays positive; with ``B_time_domain=False`` it is negative
(-1450 N·s/m) and the load is prone to stick-slip.

Stick models (Karnopp [2], one for each friction): the motor (load) is stuck when its
speed lies inside a velocity band ``|ωm| < omega_band`` (``|ẋ| < velocity_band``), or the
sliding friction would reverse it within the next step, and the net driving torque (force)
at rest is within the static friction ``TDB`` (``a3``).  A stuck velocity is set to
exactly 0 and the friction then balances the drive up to ``TDB`` (``a3``), so the motor
(load) stays put while ``|net drive| <= TDB`` (``<= a3``) and breaks away, with sliding
friction ``TDB`` (``a3``) in the direction of the drive, when it exceeds it.  Outside the
stuck state the friction is the sliding one of the sign of the velocity.

Controllers: speed PI ``Vc = Kp (ωd - ωm) + KI ∫(ωd - ωm) dt`` (Eq. (26)); conventional
``ωd = KposConv (xd - x)`` (Eq. (27)); multiple inner loop (Fig. 11)
``ωd = KposMIL (xd - x) + σ·Ginner(ωm - (A/Dp) ẋ) - KB ẋ`` with ``σ = params.inner_sign``
and Ginner per ``params.ginner``: ``"printed"`` ``Pinner ∫e - Kinner e``, ``"pi"``
``Pinner ∫e + Kinner e``, ``"gain"`` ``Kinner e`` (Eq. (25)).  No voltage or current limit
(the paper gives none).

The linear limit: with :meth:`Nonlinearities.none` (no backlash, constant volumes, no
Coulomb or Chinniah friction; ``TDB`` then a constant torque), ``B_time_domain=True`` and
``V0 = A x0`` the model is linear and equals :func:`eha_lti.loops.closed_loop` with inputs
``(xd, TDB, Ppipe)``: the tests hold it to ``control.forced_response``.

The integrator
--------------
Fixed-step classical RK4 in a numba kernel (:mod:`eha_lti._kernel`, compiled once and
cached on disk), with the switching logic applied between steps: the backlash contact and
the stick decisions are made at the start of a step and frozen over its four stages (stuck
velocities set to exactly 0), the play operator updates θp after the step and the pump
volume of the step is corrected to exactly ``Dp·Δθp`` (so the backlash never creates or
loses oil).  Why this scheme:

* The fastest linear modes are the motor/speed-loop pair near ``-61 ± 2575j`` (conventional;
  ``-88 ± 3539j`` for MIL), then the electrical pole (about -125) and the hydraulics
  (about 200 rad/s).  Nothing is stiff: at ``dt = 1e-5`` s, ``|λ| dt <= 0.04``, deep inside
  RK4's stability region (``|λ| dt`` up to about 2.8), and RK4's local error
  ``(|λ| dt)^5/120`` is about 1e-9 per step.  :func:`simulate` refuses a ``dt`` with
  ``|λ| dt > 2.5`` for the fastest linear-limit pole.
* A variable-step solver (``solve_ivp`` with events) must stop at every contact change and
  stick/slip transition, thousands per second in a limit cycle, and is orders of magnitude
  slower in Python; a fixed step in compiled code runs 1e5 steps (one simulated second at
  the default ``dt``) in about 0.01 s (measured: the kernel 7 ms, the Python set-up 0.7 ms,
  on an idle core; more under load).  Switching instants are resolved to one step,
  so with the nonlinearities on the error is first order in ``dt`` at each event (measured:
  about 1e-5 of the peak at ``dt = 1e-5`` s over 0.2 s of a 5 Hz sine with every
  nonlinearity on); in the linear limit RK4 is fourth order (the error falls 16-fold per
  halving, about 1e-12 of the peak at ``dt = 1e-5`` s).
* python-control's ``nlsys`` + ``input_output_response`` of the same equations is offered
  by :func:`nonlinear_iosystem` as an independent route (and as the speed reference); with
  every nonlinearity on it agrees with :func:`simulate` to a few 1e-5 of the peak of ``x``.
  Where a stuck body's drive sits at its static friction (the load creeping at the edge of
  its Karnopp band: a sliding mode of the stick switch) an adaptive solver resolves every
  switch, so very tight tolerances get slow there (rtol 1e-9 on one second of the
  conventional 1e-4 m step: about 20 s in ``solve_ivp``, 65-75 s through
  ``input_output_response``, against 0.6 s at rtol 1e-4, which agrees as well).

Outputs are stored every ``output_dt``; divergence is checked every step against
:data:`DIVERGENCE_BOUNDS` (the piston reaching the end of its stroke ``|x| >= x0`` among
them) and raises :class:`SimulationDiverged` naming the time and the state.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME Dynamic Systems and Control Conference, DSCC2009-2586,
   Hollywood CA, 2009.
.. [2] D. Karnopp, "Computer simulation of stick-slip friction in mechanical dynamic
   systems", J. Dynamic Systems, Measurement and Control 107(1), 100-103, 1985.
"""

from __future__ import annotations

import difflib
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import control
import numpy as np

from . import _kernel as _k
from .parameters import EHAParameters

__all__ = [
    "CONFIGS",
    "DEMAND_WAVEFORMS",
    "DIVERGENCE_BOUNDS",
    "STATE_NAMES",
    "Demand",
    "Nonlinearities",
    "Oscillation",
    "SimulationDiverged",
    "SimulationResult",
    "TrackingError",
    "initial_state",
    "measure_oscillation",
    "nonlinear_iosystem",
    "simulate",
]

CONFIGS = ("conventional", "mil")
DEMAND_WAVEFORMS = ("step", "sine", "square")

#: Names of the model's states, in the order of the kernel's state vector.
STATE_NAMES = ("Ic", "omega_m", "theta_m", "P1", "P2", "x", "xdot", "z_speed", "z_inner",
               "theta_p")
_STATE_UNITS = ("A", "rad/s", "rad", "Pa", "Pa", "m", "m/s", "rad", "rad", "rad")

#: Bounds beyond which a run counts as diverged (|state| > bound, or not finite).  ``x``
#: is bounded by the half stroke ``x0`` (the piston at the end of its stroke; the value
#: here is a placeholder replaced by ``params.x0``); the others lie orders of magnitude
#: beyond any physical value of this actuator.
DIVERGENCE_BOUNDS = {
    "Ic": 1e4,  # [A]
    "omega_m": 1e5,  # [rad/s]
    "theta_m": 1e8,  # [rad]
    "P1": 1e10,  # [Pa] (about 50 βe)
    "P2": 1e10,  # [Pa]
    "x": math.nan,  # [m]: params.x0, the end of stroke
    "xdot": 1e2,  # [m/s]
    "z_speed": 1e8,  # [rad] speed-PI integrator state
    "z_inner": 1e8,  # [rad] Ginner integrator state
}

# Largest |λ|·dt accepted for RK4 (its stability boundary is about 2.8 on the imaginary axis
# and 2.785 on the negative real axis).
_RK4_LIMIT = 2.5


def _fail(name: str, expected: str, value: Any) -> ValueError:
    return ValueError(f"{name} must be {expected}; got {value!r}")


def _finite(name: str, value: Any, positive: bool = False, nonneg: bool = False) -> float:
    """A finite float (optionally > 0 or >= 0), else ValueError naming ``name``."""
    kind = "a finite number > 0" if positive else (
        "a finite number >= 0" if nonneg else "a finite number")
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _fail(name, kind, value)
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0) or (nonneg and v < 0):
        raise _fail(name, kind, value)
    return v


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class Nonlinearities:
    """Which nonlinearities the simulation includes, and the stick-band widths.

    Parameters
    ----------
    backlash : bool
        Play operator of half-width ``params.b`` between θm and θp (total free play 2b;
        ``b`` assumed, not in the paper).  Off: ``θp = θm``.
    coulomb : bool
        Coulomb motor torque ``TDB·sign(ωm)`` with Karnopp stiction.  Off: ``TDB`` acts as
        the constant disturbance torque of the linear model.
    chinniah : bool
        Chinniah load friction of Eqs. (1)-(3) with Karnopp stiction.  Off: none.
    variable_volumes : bool
        Chamber volumes ``A (x0 ± x)`` (plus line volume).  Off: both ``A x0`` (plus line
        volume), the linearisation about mid-stroke.
    omega_band : float
        Karnopp velocity band of the motor [rad/s]: a speed below it counts as at rest in
        the stick decision (which also catches a reversal within one step, so the band
        need not cover one step's change of speed).
    velocity_band : float
        Karnopp velocity band of the load [m/s], likewise.

    Examples
    --------
    >>> from eha_lti.simulate import Nonlinearities
    >>> nl = Nonlinearities(coulomb=False)
    >>> nl.backlash, nl.coulomb, nl.omega_band
    (True, False, 0.001)
    >>> Nonlinearities(backlash=1)
    Traceback (most recent call last):
        ...
    ValueError: Nonlinearities.backlash must be True or False; got 1
    """

    backlash: bool = True
    coulomb: bool = True
    chinniah: bool = True
    variable_volumes: bool = True
    omega_band: float = 1e-3
    velocity_band: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("backlash", "coulomb", "chinniah", "variable_volumes"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise _fail(f"Nonlinearities.{name}", "True or False", getattr(self, name))
        _finite("Nonlinearities.omega_band [rad/s]", self.omega_band, positive=True)
        _finite("Nonlinearities.velocity_band [m/s]", self.velocity_band, positive=True)

    @classmethod
    def none(cls) -> Nonlinearities:
        """Every nonlinearity off: the linear model of :func:`eha_lti.loops.closed_loop`.

        Exactly so with ``params.B_time_domain`` (the linear loops always have B) and,
        for ``compliance="printed"``, ``V0 = A x0`` (see the module docstring).

        Examples
        --------
        >>> from eha_lti.simulate import Nonlinearities
        >>> nl = Nonlinearities.none()
        >>> nl.backlash, nl.coulomb, nl.chinniah, nl.variable_volumes
        (False, False, False, False)
        """
        return cls(backlash=False, coulomb=False, chinniah=False, variable_volumes=False)


@dataclass(frozen=True, eq=False)
class Demand:
    """Piston position demand ``xd(t)`` [m].

    Waveforms: ``"step"``, ``xd = amplitude`` for ``t >= 0``; ``"sine"``,
    ``xd = amplitude·sin(2π f t)``; ``"square"``, ``+amplitude`` in the first half of each
    period and ``-amplitude`` in the second (zero mean, ``+amplitude`` from ``t = 0``);
    ``"sampled"``, linear interpolation of ``(t, values)``, held at the end values outside
    ``t`` (the first-order hold of ``control.forced_response``).

    Parameters
    ----------
    waveform : {"step", "sine", "square", "sampled"}
    amplitude : float
        [m]; ``|amplitude|`` must stay below the half stroke ``x0`` (checked by
        :func:`simulate`).
    frequency : float
        [Hz], sine and square only.
    t, values : numpy.ndarray
        Sample times [s] (strictly increasing) and demands [m], ``"sampled"`` only.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti.simulate import Demand
    >>> square = Demand("square", amplitude=1e-4, frequency=1.0)
    >>> square(np.array([0.0, 0.25, 0.5, 0.75])).tolist()
    [0.0001, 0.0001, -0.0001, -0.0001]
    >>> Demand("ramp")
    Traceback (most recent call last):
        ...
    ValueError: demand waveform must be one of step, sine, square, sampled; got 'ramp'
    """

    waveform: str
    amplitude: float = 0.0
    frequency: float = 0.0
    t: np.ndarray | None = field(default=None, repr=False)
    values: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        allowed = (*DEMAND_WAVEFORMS, "sampled")
        if self.waveform not in allowed:
            raise _fail("demand waveform", f"one of {', '.join(allowed)}", self.waveform)
        if self.waveform == "sampled":
            if self.t is None or self.values is None:
                raise ValueError("a sampled demand needs the arrays t [s] and values [m]")
            t = np.asarray(self.t, dtype=float)
            xd = np.asarray(self.values, dtype=float)
            if t.ndim != 1 or xd.shape != t.shape or t.size < 2:
                raise ValueError(f"sampled demand: t and xd must be 1-D arrays of the same "
                                 f"length >= 2; got shapes {t.shape} and {xd.shape}")
            if not np.all(np.isfinite(t)):
                raise ValueError("sampled demand: t [s] must be finite (it has NaN or inf)")
            if not np.all(np.isfinite(xd)):
                raise ValueError("sampled demand: xd [m] must be finite (it has NaN or inf)")
            if not np.all(np.diff(t) > 0):
                raise ValueError("sampled demand: t [s] must be strictly increasing")
            object.__setattr__(self, "t", t)
            object.__setattr__(self, "values", xd)
            return
        amp = self.amplitude
        if isinstance(amp, bool) or not isinstance(amp, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(amp)):
            raise _fail("demand amplitude [m]", "a finite number", amp)
        object.__setattr__(self, "amplitude", float(amp))
        if self.waveform != "step":
            f = _finite("demand frequency [Hz]", self.frequency, positive=True)
            object.__setattr__(self, "frequency", f)

    @classmethod
    def parse(cls, spec: str) -> Demand:
        """A demand from ``"step:A"``, ``"sine:A:f"`` or ``"square:A:f"`` (A [m], f [Hz]).

        Examples
        --------
        >>> from eha_lti.simulate import Demand
        >>> Demand.parse("sine:1e-4:5")
        Demand(waveform='sine', amplitude=0.0001, frequency=5.0)
        >>> Demand.parse("stpe:1e-4")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
            ...
        ValueError: demand waveform must be one of step, sine, square, ... (did you mean 'step'?)
        """
        forms = "'step:A', 'sine:A:f_hz' or 'square:A:f_hz' (A [m], f [Hz])"
        if not isinstance(spec, str):
            raise _fail("demand", f"a Demand, a spec {forms} or (t, xd) arrays", spec)
        parts = [p.strip() for p in spec.strip().split(":")]
        kind = parts[0].lower()
        if kind not in DEMAND_WAVEFORMS:
            close = difflib.get_close_matches(kind, DEMAND_WAVEFORMS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"demand waveform must be one of {', '.join(DEMAND_WAVEFORMS)}, "
                             f"spec {forms}; got {spec!r}{hint}")
        want = 2 if kind == "step" else 3
        if len(parts) != want:
            raise ValueError(f"demand spec for {kind} must be {forms}; got {spec!r}")
        try:
            numbers = [float(p) for p in parts[1:]]
        except ValueError as err:
            raise ValueError(f"demand spec {spec!r}: amplitude and frequency must be "
                             f"numbers, as in {forms}") from err
        if kind == "step":
            return cls("step", amplitude=numbers[0])
        return cls(kind, amplitude=numbers[0], frequency=numbers[1])

    @classmethod
    def sampled(cls, t: Any, values: Any) -> Demand:
        """A sampled demand: ``xd`` [m] at times ``t`` [s], linearly interpolated.

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.simulate import Demand
        >>> ramp = Demand.sampled([0.0, 1.0], [0.0, 1e-4])
        >>> ramp(np.array([0.5, 2.0])).tolist()  # held at the end value after t = 1 s
        [5e-05, 0.0001]
        """
        return cls("sampled", t=np.asarray(t, dtype=float), values=np.asarray(values, float))

    def __call__(self, t: Any) -> np.ndarray:
        """The demand [m] at times ``t`` [s].

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti.simulate import Demand
        >>> Demand.parse("step:2e-4")(np.array([-1.0, 0.0, 1.0])).tolist()
        [0.0, 0.0002, 0.0002]
        """
        t = np.asarray(t, dtype=float)
        if self.waveform == "sampled":
            return cast(np.ndarray, np.interp(t, cast(np.ndarray, self.t),
                                              cast(np.ndarray, self.values)))
        if self.waveform == "step":
            return np.where(t >= 0.0, self.amplitude, 0.0)
        if self.waveform == "sine":
            return self.amplitude * np.sin(2 * np.pi * self.frequency * t)
        phase = np.mod(self.frequency * t, 1.0)
        return np.where(phase < 0.5, self.amplitude, -self.amplitude)

    def peak(self) -> float:
        """Largest ``|xd|`` [m].

        Examples
        --------
        >>> from eha_lti.simulate import Demand
        >>> Demand.parse("sine:-2e-4:5").peak(), Demand.sampled([0.0, 1.0], [0.0, -3e-4]).peak()
        (0.0002, 0.0003)
        """
        if self.waveform == "sampled":
            return float(np.max(np.abs(cast(np.ndarray, self.values))))
        return abs(self.amplitude)

    def describe(self) -> str:
        """The demand as a spec string (``"sampled"`` for a sampled one).

        Examples
        --------
        >>> from eha_lti.simulate import Demand
        >>> Demand("sine", amplitude=1e-4, frequency=5.0).describe()
        'sine:0.0001:5'
        >>> Demand.sampled([0.0, 1.0], [0.0, 1e-4]).describe()
        'sampled (2 points)'
        """
        if self.waveform == "step":
            return f"step:{self.amplitude:g}"
        if self.waveform == "sampled":
            return f"sampled ({cast(np.ndarray, self.t).size} points)"
        return f"{self.waveform}:{self.amplitude:g}:{self.frequency:g}"


def _as_demand(demand: Any) -> Demand:
    if isinstance(demand, Demand):
        return demand
    if isinstance(demand, str):
        return Demand.parse(demand)
    if isinstance(demand, (tuple, list)) and len(demand) == 2:
        return Demand.sampled(*demand)
    raise _fail("demand", "a Demand, a spec 'step:A', 'sine:A:f_hz', 'square:A:f_hz' or a "
                "(t, xd) pair of arrays", demand)


# --------------------------------------------------------------------------- results
class SimulationDiverged(RuntimeError):  # noqa: N818 - the name the issue asks for
    """A simulation left :data:`DIVERGENCE_BOUNDS` (or a state became NaN/inf).

    Attributes
    ----------
    time : float
        Time at which the state left its bound [s].
    state : str
        Name of the offending state (:data:`STATE_NAMES`).
    value : float
        Its value there.
    bound : float
        The bound it exceeded.
    partial : SimulationResult
        The run up to the last stored sample before the divergence.

    Examples
    --------
    >>> import dataclasses
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import SimulationDiverged, simulate
    >>> unstable = dataclasses.replace(EHAParameters(), KposConv=1e7)
    >>> try:
    ...     simulate(unstable, "conventional", "step:1e-4", duration=0.05)
    ... except SimulationDiverged as err:
    ...     print(err.state, err.bound, round(err.time, 5), bool(err.partial.t[-1] < err.time))
    Ic 10000.0 0.01851 True
    """

    def __init__(self, message: str, time: float, state: str, value: float, bound: float,
                 partial: SimulationResult | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.state = state
        self.value = value
        self.bound = bound
        self.partial = partial


@dataclass(frozen=True)
class TrackingError:
    """Position tracking error ``e = xd - x``.

    Attributes
    ----------
    t : numpy.ndarray
        Times [s].
    error : numpy.ndarray
        ``xd - x`` [m].
    rms_error : float
        Root mean square of ``error`` [m].
    max_error : float
        Largest ``|error|`` [m].

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import TrackingError, simulate
    >>> e = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.05).tracking_error()
    >>> isinstance(e, TrackingError), e.max_error, e.error.shape
    (True, 0.0001, (5001,))
    """

    t: np.ndarray = field(repr=False)
    error: np.ndarray = field(repr=False)
    rms_error: float
    max_error: float


@dataclass(frozen=True)
class Oscillation:
    """A measured oscillation of one signal of a simulation.

    Attributes
    ----------
    signal : str
        Name of the signal measured (e.g. ``"theta_m"``).
    window : tuple of float
        Time span measured [s]: the whole cycles found in the requested window.
    amplitude : float
        Half the peak-to-peak excursion about the trend over the whole cycles of the window
        (the whole window with fewer than two crossings) [unit of the signal: rad for
        ``theta_m``].
    omega : float
        Angular frequency from the upward zero crossings of the detrended signal [rad/s]
        (``nan`` with fewer than two crossings).
    mean : float
        Mean of the signal over the span measured.
    n_cycles : int
        Whole cycles between the first and last upward crossing.
    growth_ratio : float
        Amplitude in the second half of the span over that in the first [-].
    oscillating : bool
        ``amplitude >= threshold`` and at least two whole cycles in the window.
    sustained : bool
        ``oscillating`` and ``1/(1 + tolerance) <= growth_ratio <= 1 + tolerance``.
    threshold : float
        Amplitude below which there is no oscillation [unit of the signal].

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import Nonlinearities, Oscillation, measure_oscillation, simulate
    >>> r = simulate(EHAParameters(), "conventional", "sine:1e-4:5", duration=1.0,
    ...              nonlinearities=Nonlinearities.none(), output_dt=1e-4)
    >>> osc = measure_oscillation(r, "x", (0.4, 1.0))
    >>> isinstance(osc, Oscillation), osc.signal, osc.sustained, osc.n_cycles
    (True, 'x', True, 2)
    >>> round(osc.amplitude * 1e6, 1)  # [µm]: the linear loop's gain at 5 Hz
    65.7
    """

    signal: str
    window: tuple[float, float]
    amplitude: float
    omega: float
    mean: float
    n_cycles: int
    growth_ratio: float
    oscillating: bool
    sustained: bool
    threshold: float


# Output signals of SimulationResult (after t, xd) and their units.
_SIGNALS = _k.OUT_COLUMNS[2:]
_SIGNAL_UNITS = {"x": "m", "xdot": "m/s", "omega_m": "rad/s", "theta_m": "rad",
                 "theta_p": "rad", "omega_p": "rad/s", "P1": "Pa", "P2": "Pa", "Ic": "A",
                 "Vc": "V", "omega_d": "rad/s"}
# Labels in control.TimeResponseData: those of eha_lti.loops.closed_loop where it has them.
_TRD_LABELS = {"Ic": "I_c", "Vc": "V_c"}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One run of :func:`simulate`: named arrays, one sample per ``output_dt``.

    Attributes
    ----------
    t : numpy.ndarray
        Time [s].
    xd, x, xdot : numpy.ndarray
        Position demand [m], piston position [m] and velocity [m/s].
    omega_m, theta_m : numpy.ndarray
        Motor speed [rad/s] and angle [rad].
    theta_p, omega_p : numpy.ndarray
        Pump angle [rad] (behind the backlash) and speed [rad/s].
    P1, P2 : numpy.ndarray
        Chamber pressures [Pa] (gauge).
    Ic, Vc : numpy.ndarray
        Motor current [A] and voltage [V].
    omega_d : numpy.ndarray
        Speed demand, the control input of Figs. 13-14 of [1] [rad/s].
    config : str
        ``"conventional"`` or ``"mil"``.
    params : EHAParameters
    nonlinearities : Nonlinearities
    demand : Demand
    dt : float
        Integration step [s].
    wall_time : float
        Wall-clock time of the integration kernel [s].

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import SimulationResult, simulate
    >>> r = simulate(EHAParameters(), "mil", "step:1e-4", duration=0.05)
    >>> isinstance(r, SimulationResult), r.config, r.t.size, r.x.shape
    (True, 'mil', 5001, (5001,))
    >>> round(float(r.t[-1]), 9), r.dt, r.demand.describe()
    (0.05, 1e-05, 'step:0.0001')
    """

    t: np.ndarray
    xd: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    omega_m: np.ndarray
    theta_m: np.ndarray
    theta_p: np.ndarray
    omega_p: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Ic: np.ndarray
    Vc: np.ndarray
    omega_d: np.ndarray
    config: str = ""
    params: EHAParameters = field(default_factory=EHAParameters, repr=False)
    nonlinearities: Nonlinearities = field(default_factory=Nonlinearities)
    demand: Demand | None = None
    dt: float = math.nan
    wall_time: float = math.nan

    @property
    def F(self) -> np.ndarray:
        """Actuator force ``A (P1 - P2)`` [N] (Eq. (7)).

        Examples
        --------
        >>> import numpy as np
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.simulate import simulate
        >>> r = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.05)
        >>> bool(np.array_equal(r.F, r.params.A * (r.P1 - r.P2))), round(float(r.F[-1]), 1)
        (True, 37.5)
        """
        return self.params.A * (self.P1 - self.P2)

    def to_time_response(self) -> control.TimeResponseData:
        """The run as a :class:`control.TimeResponseData`.

        Input ``xd``; outputs ``x, xdot, omega_m, theta_m, theta_p, omega_p, P1, P2, I_c,
        V_c, omega_d, F``, labelled as the outputs of :func:`eha_lti.loops.closed_loop`
        where it has them (``I_c``, ``V_c`` for the fields ``Ic``, ``Vc``).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.simulate import simulate
        >>> r = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.05)
        >>> response = r.to_time_response()
        >>> response.input_labels, response.output_labels[-4:], response.outputs.shape
        (['xd'], ['I_c', 'V_c', 'omega_d', 'F'], (12, 5001))
        """
        names = [*_SIGNALS, "F"]
        outputs = np.vstack([getattr(self, n) for n in names])
        return control.TimeResponseData(
            self.t, outputs, inputs=self.xd[np.newaxis, :],
            output_labels=[_TRD_LABELS.get(n, n) for n in names], input_labels=["xd"],
            sysname=f"{self.config}_nonlinear", title=f"{self.config} nonlinear simulation",
            transpose=False, squeeze=False)

    def tracking_error(self, window: tuple[float, float] | None = None) -> TrackingError:
        """``xd - x`` [m] with its RMS and maximum, over ``window`` [s] (whole run if None).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.simulate import simulate
        >>> r = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.05)
        >>> e = r.tracking_error((0.04, 0.05))
        >>> e.t.size, round(e.rms_error * 1e6, 2)  # [µm] over the last 10 ms
        (1001, 55.94)
        """
        mask = _window_mask(self.t, window, "window")
        error = self.xd[mask] - self.x[mask]
        return TrackingError(t=self.t[mask], error=error,
                             rms_error=float(np.sqrt(np.mean(error ** 2))),
                             max_error=float(np.max(np.abs(error))))

    def summary(self) -> dict[str, float | None]:
        """Summary figures: ``rms_error``, ``max_error`` [m], ``omega_d_min``,
        ``omega_d_max`` [rad/s], ``osc_amplitude`` [rad], ``osc_omega`` [rad/s].

        The figures cover the half-open span ``[0, duration)``: the last sample, at
        ``t = duration``, is left out, because a periodic demand starts its next period there
        (a square wave's edge would add a spurious spike of ωd).  The oscillation is that of
        θm over the second half of the run (:func:`measure_oscillation`); ``None`` unless it
        is sustained.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> from eha_lti.simulate import simulate
        >>> s = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.05).summary()
        >>> sorted(s)
        ['max_error', 'omega_d_max', 'omega_d_min', 'osc_amplitude', 'osc_omega', 'rms_error']
        >>> s["max_error"], s["omega_d_max"], s["osc_amplitude"]  # ωd = KposConv·xd at t = 0
        (0.0001, 7.5, None)
        """
        t_end = float(self.t[-1])
        span = (0.0, float(self.t[-2])) if self.t.size > 2 else None
        err = self.tracking_error(span)
        omega_d = self.omega_d[:-1] if self.t.size > 2 else self.omega_d
        osc = measure_oscillation(self, "theta_m", (t_end / 2, t_end))
        return {
            "rms_error": err.rms_error,
            "max_error": err.max_error,
            "omega_d_min": float(np.min(omega_d)),
            "omega_d_max": float(np.max(omega_d)),
            "osc_amplitude": osc.amplitude if osc.sustained else None,
            "osc_omega": osc.omega if osc.sustained else None,
        }


def _window_mask(t: np.ndarray, window: tuple[float, float] | None, name: str) -> np.ndarray:
    if window is None:
        return np.ones(t.shape, dtype=bool)
    try:
        t0, t1 = (float(w) for w in window)
    except (TypeError, ValueError) as err:
        raise _fail(name, "a pair (t_start, t_end) [s]", window) from err
    span = f"a pair (t_start, t_end) [s] with {t[0]:g} <= t_start < t_end <= {t[-1]:g}"
    tol = 1e-9 * max(1.0, abs(float(t[-1])))
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1
            and t0 >= t[0] - tol and t1 <= t[-1] + tol):
        raise _fail(name, span, window)
    mask = (t >= t0 - tol) & (t <= t1 + tol)
    if np.count_nonzero(mask) < 2:
        raise _fail(name, f"{span} holding at least 2 samples", window)
    return mask


# --------------------------------------------------------------------------- packing
def _check_params(params: Any) -> EHAParameters:
    if not isinstance(params, EHAParameters):
        raise _fail("params", "an EHAParameters", params)
    return params


def _check_config(config: Any) -> str:
    if config not in CONFIGS:
        raise _fail("config", f"one of {', '.join(CONFIGS)}", config)
    return config


def _check_nonlinearities(nonlinearities: Any) -> Nonlinearities:
    if nonlinearities is None:
        return Nonlinearities()
    if not isinstance(nonlinearities, Nonlinearities):
        raise _fail("nonlinearities", "a Nonlinearities", nonlinearities)
    return nonlinearities


def _pack(params: EHAParameters, config: str, nl: Nonlinearities
          ) -> tuple[np.ndarray, np.ndarray]:
    """Parameter and flag arrays of the kernel."""
    p = params
    prm = np.zeros(_k.N_PRM)
    prm[_k.P_LC], prm[_k.P_RC], prm[_k.P_KC], prm[_k.P_KW] = p.Lc, p.Rc, p.Kc, p.Kw
    prm[_k.P_KV], prm[_k.P_JPM], prm[_k.P_TDB] = p.Kpvisc + p.Kfric, p.Jpm, p.TDB
    prm[_k.P_DP], prm[_k.P_A], prm[_k.P_X0], prm[_k.P_BETA] = p.Dp, p.A, p.x0, p.beta_e
    prm[_k.P_VLINE] = p.V0 if p.compliance == "printed" else 0.0
    prm[_k.P_LEAK], prm[_k.P_XI], prm[_k.P_PPIPE], prm[_k.P_M] = p.L, p.xi, p.Ppipe, p.M
    prm[_k.P_BLOAD] = p.B if p.B_time_domain else 0.0
    prm[_k.P_A1], prm[_k.P_A2], prm[_k.P_A3], prm[_k.P_BHALF] = p.a1, p.a2, p.a3, p.b
    prm[_k.P_KP], prm[_k.P_KI] = p.Kp, p.KI
    prm[_k.P_KPOS] = p.KposConv if config == "conventional" else p.KposMIL
    prm[_k.P_KB] = p.KB
    if p.ginner == "printed":  # Eq. (25): (Pinner - Kinner s)/s
        prm[_k.P_GINT], prm[_k.P_GDIR] = p.Pinner, -p.Kinner
    elif p.ginner == "pi":
        prm[_k.P_GINT], prm[_k.P_GDIR] = p.Pinner, p.Kinner
    else:
        prm[_k.P_GINT], prm[_k.P_GDIR] = 0.0, p.Kinner
    prm[_k.P_SIGMA] = float(p.inner_sign)
    prm[_k.P_WBAND], prm[_k.P_VBAND] = nl.omega_band, nl.velocity_band
    prm[_k.P_INV_LC], prm[_k.P_INV_JPM], prm[_k.P_INV_M] = 1 / p.Lc, 1 / p.Jpm, 1 / p.M
    prm[_k.P_A_DP] = p.A / p.Dp
    prm[_k.P_BETA_V] = p.beta_e / (prm[_k.P_VLINE] + p.A * p.x0)
    flags = np.zeros(_k.N_FLAGS, dtype=np.int64)
    flags[_k.F_MIL] = config == "mil"
    flags[_k.F_BACKLASH] = nl.backlash
    flags[_k.F_COULOMB] = nl.coulomb
    flags[_k.F_CHINNIAH] = nl.chinniah
    flags[_k.F_VOLUME] = nl.variable_volumes
    return prm, flags


def _bounds(params: EHAParameters) -> np.ndarray:
    bounds = np.array([DIVERGENCE_BOUNDS[n] for n in STATE_NAMES[:_k.N_ODE]])
    bounds[_k.S_X] = params.x0
    return bounds


def _fastest_linear_mode(prm: np.ndarray, flags: np.ndarray) -> float:
    """Largest |eigenvalue| [1/s] of the linear-limit model (its RHS is linear: exact)."""
    lin = flags.copy()
    lin[[_k.F_BACKLASH, _k.F_COULOMB, _k.F_CHINNIAH, _k.F_VOLUME]] = 0
    n = _k.N_ODE
    jac = np.empty((n, n))
    ds = np.zeros(_k.N_STATE)
    base = np.zeros(_k.N_STATE)
    _k.rhs(base, 0.0, 1.0, 0, 0, prm, lin, ds)
    d0 = ds[:n].copy()
    for i in range(n):
        e = np.zeros(_k.N_STATE)
        e[i] = 1.0
        _k.rhs(e, 0.0, 1.0, 0, 0, prm, lin, ds)
        jac[:, i] = ds[:n] - d0
    return float(np.max(np.abs(np.linalg.eigvals(jac))))


def initial_state(params: EHAParameters, nonlinearities: Nonlinearities | None = None,
                  x_init: float | Mapping[str, float] | None = None,
                  theta_m0: float = 0.0) -> np.ndarray:
    """The initial state vector (order :data:`STATE_NAMES`).

    Parameters
    ----------
    params : EHAParameters
    nonlinearities : Nonlinearities, optional
    x_init : float or mapping, optional
        A float is the initial piston position [m] (``|x| < x0``); a mapping gives initial
        values by state name (:data:`STATE_NAMES`, e.g. ``{"x": 1e-4, "omega_m": 5.0}``);
        every state not given starts at 0.
    theta_m0 : float
        Initial motor angle [rad] (the state ``theta_m``; not both).  The pump starts at
        ``θp = 0`` moved by the play operator: ``θp(0) = θm0 - clip(θm0, -b, b)``, so
        ``|θm0| <= b`` puts the motor inside the free play (``θm0 = 0``: in the middle of
        the gap; ``θm0 = ±b``: in contact).  A ``theta_p`` in ``x_init`` must lie within
        ``θm(0) ± b``.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(STATE_NAMES),)``.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import STATE_NAMES, initial_state
    >>> initial_state(EHAParameters(), x_init={"x": 1e-4, "omega_m": 5.0}).tolist()
    [0.0, 5.0, 0.0, 0.0, 0.0, 0.0001, 0.0, 0.0, 0.0, 0.0]
    >>> s = initial_state(EHAParameters(), theta_m0=0.03)  # beyond the free play b = 0.01
    >>> round(float(s[STATE_NAMES.index("theta_p")]), 12)  # the pump pushed along: θm0 - b
    0.02
    """
    params = _check_params(params)
    nl = _check_nonlinearities(nonlinearities)
    s = np.zeros(_k.N_STATE)
    theta_m0 = _finite("theta_m0 [rad]", theta_m0)
    given: dict[str, float] = {}
    if x_init is None:
        pass
    elif isinstance(x_init, Mapping):
        for key, value in x_init.items():
            if key not in STATE_NAMES:
                close = difflib.get_close_matches(str(key), STATE_NAMES, n=3, cutoff=0.5)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise ValueError(f"x_init: unknown state {key!r}; states are "
                                 f"{', '.join(STATE_NAMES)}{hint}")
            unit = _STATE_UNITS[STATE_NAMES.index(key)]
            given[key] = _finite(f"x_init[{key!r}] [{unit}]", value)
        if "theta_m" in given and theta_m0 != 0.0:
            raise ValueError("give the initial motor angle once: x_init['theta_m'] or "
                             "theta_m0, not both")
    else:
        given["x"] = _finite("x_init (initial piston position) [m]", x_init)
    for key, value in given.items():
        s[STATE_NAMES.index(key)] = value
    if "theta_m" not in given:
        s[_k.S_TM] = theta_m0
    b = params.b if nl.backlash else 0.0
    if "theta_p" in given:
        if abs(s[_k.S_TM] - s[_k.S_TP]) > b * (1 + 1e-12):
            raise ValueError(f"x_init: theta_p must lie within theta_m ± b = "
                             f"{s[_k.S_TM]:g} ± {b:g} rad; got {s[_k.S_TP]!r}")
    else:
        s[_k.S_TP] = s[_k.S_TM] - float(np.clip(s[_k.S_TM], -b, b))
    if b == 0.0:
        s[_k.S_TP] = s[_k.S_TM]
    if not abs(s[_k.S_X]) < params.x0:
        raise ValueError(f"initial piston position x must lie within the stroke, "
                         f"|x| < x0 = {params.x0:g} m; got {s[_k.S_X]!r}")
    return s


# --------------------------------------------------------------------------- simulate
def simulate(params: EHAParameters, config: str = "conventional", demand: Any = "step:1e-4",
             duration: float = 1.0, dt: float = 1e-5,
             nonlinearities: Nonlinearities | None = None,
             x_init: float | Mapping[str, float] | None = None, theta_m0: float = 0.0,
             output_dt: float | None = None) -> SimulationResult:
    """Simulate the nonlinear actuator of [1] under one of its controllers.

    The model, its stick models and the integrator are described in the module docstring
    (:mod:`eha_lti.simulate`).

    Parameters
    ----------
    params : EHAParameters
        Parameters; ``params.b`` is the backlash half-width [rad] (total free play ``2 b``;
        assumed, not in the paper).
    config : {"conventional", "mil"}
        Controller: position P loop (Eq. (27)) or multiple inner loop (Fig. 11).
    demand : Demand, str or (t, xd)
        Position demand: a :class:`Demand`, a spec ``"step:A"``, ``"sine:A:f"``,
        ``"square:A:f"`` (A [m], f [Hz]) or a pair of arrays (t [s], xd [m]).
    duration : float
        Simulated time [s], > 0.  The run covers ``floor(duration/dt)`` steps.
    dt : float
        Integration step [s], ``0 < dt <= duration``, and ``|λ|·dt <= 2.5`` for the fastest
        linear-limit mode (RK4 stability; about ``dt <= 7e-4`` s for the paper's values).
        The default 1e-5 s keeps ``|λ| dt <= 0.04``.
    nonlinearities : Nonlinearities, optional
        Defaults to all on (:class:`Nonlinearities`); :meth:`Nonlinearities.none` for the
        linear limit.
    x_init : float or mapping, optional
        Initial piston position [m], or initial states by name: see :func:`initial_state`.
    theta_m0 : float
        Initial motor angle [rad]; with the pump at 0 it sets where the motor starts in the
        free play (see :func:`initial_state`).
    output_dt : float, optional
        Sampling interval of the result [s], a whole multiple of ``dt`` with
        ``dt <= output_dt <= duration``; default: every step.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        A bad argument (the message names it and the allowed range): ``duration`` or ``dt``
        not > 0, ``dt > duration``, ``dt`` beyond the RK4 stability limit, a demand with NaN,
        an unknown waveform, a demand beyond the stroke ``|xd| >= x0``, a frequency at or
        above the step's Nyquist frequency ``1/(2 dt)``.
    SimulationDiverged
        A state left :data:`DIVERGENCE_BOUNDS` (or became NaN); the message gives the time
        and the state.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import simulate
    >>> r = simulate(EHAParameters(), "conventional", "step:1e-4", duration=0.5)
    >>> print(f"{r.x[-1]:.3g} m")  # held 3.5 % short by the Chinniah static friction
    9.65e-05 m
    """
    params = _check_params(params)
    config = _check_config(config)
    nl = _check_nonlinearities(nonlinearities)
    duration = _finite("duration [s]", duration, positive=True)
    dt = _finite("dt [s]", dt, positive=True)
    if dt > duration:
        raise ValueError(f"dt [s] must satisfy 0 < dt <= duration = {duration:g}; got {dt!r}")
    dem = _as_demand(demand)
    if dem.peak() >= params.x0:
        raise ValueError(f"demand must stay within the stroke, |xd| < x0 = {params.x0:g} m; "
                         f"got a peak of {dem.peak():g} m")
    if dem.waveform in ("sine", "square") and dem.frequency >= 0.5 / dt:
        raise ValueError(f"demand frequency [Hz] must be below 1/(2 dt) = {0.5 / dt:g}; "
                         f"got {dem.frequency!r}")
    n_steps = int(math.floor(duration / dt + 1e-9))
    if output_dt is None:
        stride = 1
    else:
        output_dt = _finite("output_dt [s]", output_dt, positive=True)
        if output_dt < dt * (1 - 1e-9) or output_dt > duration * (1 + 1e-9):
            raise ValueError(f"output_dt [s] must satisfy dt = {dt:g} <= output_dt <= "
                             f"duration = {duration:g}; got {output_dt!r}")
        stride = max(1, int(round(output_dt / dt)))
        if abs(stride * dt - output_dt) > 1e-6 * output_dt:
            raise ValueError(f"output_dt [s] must be a whole multiple of dt = {dt:g}; got "
                             f"{output_dt!r}")
    prm, flags = _pack(params, config, nl)
    lam = _fastest_linear_mode(prm, flags)
    if lam * dt > _RK4_LIMIT:
        raise ValueError(f"dt [s] must be <= {_RK4_LIMIT / lam:.3g} for RK4 stability "
                         f"(|λ|·dt <= {_RK4_LIMIT} with the fastest mode |λ| = {lam:.4g} "
                         f"1/s); got {dt!r}")
    s0 = initial_state(params, nl, x_init, theta_m0)
    xd_half = _half_step_samples(dem, 2 * n_steps + 1, 0.5 * dt)
    n_rows = n_steps // stride + 1
    out = np.zeros((_k.N_OUT, n_rows))
    s_end = np.zeros(_k.N_STATE)
    start = _time.perf_counter()
    status, step, state = _k.run(prm, flags, s0, xd_half, dt, n_steps, stride, _bounds(params),
                                out, s_end)
    wall = _time.perf_counter() - start
    meta = {"config": config, "params": params, "nonlinearities": nl, "demand": dem,
            "dt": dt, "wall_time": wall}
    if status != _k.OK:
        t_fail = (step + 1) * dt
        rows = step // stride + 1
        partial = _result(out[:, :rows], meta)
        name = STATE_NAMES[state]
        bound = _bounds(params)[state]
        what = ("the end of stroke |x| >= x0" if name == "x" else f"its bound ±{bound:g}")
        raise SimulationDiverged(
            f"simulation diverged at t = {t_fail:.6g} s: state {name} = {s_end[state]:.4g} "
            f"{_STATE_UNITS[state]} reached {what} ({config} loop, demand "
            f"{dem.describe()}, dt = {dt:g} s)",
            time=t_fail, state=name, value=float(s_end[state]), bound=float(bound),
            partial=partial)
    return _result(out, meta)


def _half_step_samples(dem: Demand, count: int, spacing: float) -> np.ndarray:
    """The demand [m] at ``t = j·spacing``, ``j = 0 … count-1``, as a contiguous float array.

    A step is its amplitude at every ``t >= 0``: filled directly (the same values as
    evaluating it, without the time array and its temporaries, about 1 ms per 1e5 steps).
    """
    if dem.waveform == "step":
        return np.full(count, dem.amplitude)
    t = np.arange(count, dtype=float)
    t *= spacing
    return np.ascontiguousarray(dem(t), dtype=float)


def _result(out: np.ndarray, meta: dict[str, Any]) -> SimulationResult:
    columns = {name: out[i] for i, name in enumerate(_k.OUT_COLUMNS)}
    return SimulationResult(**columns, **meta)


# --------------------------------------------------------------------------- nlsys route
def nonlinear_iosystem(params: EHAParameters, config: str = "conventional",
                       nonlinearities: Nonlinearities | None = None
                       ) -> control.NonlinearIOSystem:
    """The same model as a python-control ``nlsys`` (one ODE, for ``input_output_response``).

    States :data:`STATE_NAMES` (the backlash as the state ``theta_p`` with
    ``dθp/dt = c·ωm``), input ``xd``, outputs ``x, xdot, omega_m, theta_m, theta_p,
    omega_p, P1, P2, Ic, Vc, omega_d``.  The equations are those of :func:`simulate`
    without its between-step projections: no pump-volume correction at contact changes
    (the adaptive solver resolves them), and the stick decisions are the plain Karnopp ones
    (no reversal prediction within a step).  A stuck velocity cannot be set to 0 in an ODE,
    so the right-hand side and the outputs are evaluated with a stuck motor's (load's)
    velocity at 0, as :func:`simulate` sets it (no creep of the position inside the
    Karnopp band), and the residual velocity in the state relaxes to 0 as
    ``dv/dt = -v/τ`` with ``τ = 1e-4`` s (``_kernel.STICK_TAU``).  With every
    nonlinearity on, the two routes then agree to a few 1e-5 of the peak of ``x``
    (measured: 5e-6 conventional and 1.2e-5 MIL over 0.2 s of a 5 Hz sine at rtol 1e-8;
    1.6e-5 and 3.6e-5 over 1 s of a step).  An independent route for checks and
    the speed reference; it is far slower than :func:`simulate`.  Use
    :func:`initial_state` for its initial state.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import initial_state, nonlinear_iosystem
    >>> p = EHAParameters()
    >>> sys = nonlinear_iosystem(p, "mil")
    >>> type(sys).__name__, sys.input_labels, sys.nstates
    ('NonlinearIOSystem', ['xd'], 10)
    >>> sys.output_labels[-3:]
    ['Ic', 'Vc', 'omega_d']
    >>> float(sys.output(0.0, initial_state(p), [1e-4])[-1])  # ωd = KposMIL·xd at rest
    23.0
    """
    params = _check_params(params)
    config = _check_config(config)
    nl = _check_nonlinearities(nonlinearities)
    prm, flags = _pack(params, config, nl)

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, _params: Any) -> np.ndarray:
        return _k.rhs_ode(np.asarray(x, dtype=float), float(np.ravel(u)[0]), prm, flags)

    def outfcn(t: float, x: np.ndarray, u: np.ndarray, _params: Any) -> np.ndarray:
        col = np.zeros((_k.N_OUT, 1))
        at_rest, _, _ = _k.stuck_at_rest(np.asarray(x, dtype=float), prm, flags)
        _k.outputs(at_rest, t, float(np.ravel(u)[0]), prm, flags, col, 0)
        return col[2:, 0]

    return control.nlsys(updfcn, outfcn, inputs=["xd"], outputs=list(_SIGNALS),
                         states=list(STATE_NAMES), name=f"{config}_nonlinear")


# --------------------------------------------------------------------------- oscillation
def measure_oscillation(result: SimulationResult, signal: str = "theta_m",
                        window: tuple[float, float] = (0.5, 1.0),
                        threshold: float | None = None,
                        tolerance: float = 0.1) -> Oscillation:
    """Measure a sustained oscillation of ``signal`` over ``window``.

    The signal's upward zero crossings about its trend are found with a hysteresis of 10 %
    of the amplitude, so that noise or chatter near zero does not count.  The trend is the
    least-squares line through the mean of each cycle (the mean, for a signal without
    drift; a line fitted to the samples themselves would tilt with the oscillation), found
    from a first pass about the plain least-squares line.  ``omega`` is ``2π`` times the
    number of whole cycles between the first and the last crossing over their time span;
    ``amplitude`` is half the peak-to-peak excursion about the trend over those whole
    cycles, and ``growth_ratio`` that of the second half of the span over the first.

    Parameters
    ----------
    result : SimulationResult
    signal : str
        A signal of the result (``"theta_m"``, ``"x"``, ``"omega_m"``, ...).
    window : (float, float)
        Time window [s], after the transients.
    threshold : float, optional
        Amplitude below which there is no oscillation, in the signal's unit.  Default: for
        ``theta_m``/``theta_p`` with backlash on and ``b > 0``, ``0.01·b`` [rad]; otherwise
        ``1e-3`` of the signal's largest excursion from its mean over the whole run.
    tolerance : float
        Relative amplitude change between the halves still counted as sustained [-]
        (default 0.1: within 10 %).

    Returns
    -------
    Oscillation
        ``oscillating`` False when there is no oscillation (amplitude below ``threshold``
        or fewer than two whole cycles in the window); ``sustained`` for a steady one.

    Examples
    --------
    >>> import math
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.simulate import measure_oscillation, simulate
    >>> r = simulate(EHAParameters(), "conventional", "sine:1e-4:5", duration=1.0,
    ...              output_dt=1e-4)
    >>> osc = measure_oscillation(r, "x", (0.4, 1.0))
    >>> osc.sustained, osc.n_cycles, round(osc.omega / (2 * math.pi), 2)
    (True, 2, 5.0)
    >>> round(osc.amplitude * 1e6, 1)  # [µm]: friction and backlash cost 60 % of 100 µm
    38.2
    """
    if not isinstance(result, SimulationResult):
        raise _fail("result", "a SimulationResult", result)
    if signal not in _SIGNALS:
        raise _fail("signal", f"one of {', '.join(_SIGNALS)}", signal)
    tolerance = _finite("tolerance", tolerance, positive=True)
    mask = _window_mask(result.t, window, "window")
    y_all = np.asarray(getattr(result, signal), dtype=float)
    t = result.t[mask]
    y = y_all[mask]
    if threshold is None:
        b = result.params.b if result.nonlinearities.backlash else 0.0
        if signal in ("theta_m", "theta_p") and b > 0:
            threshold = 0.01 * b
        else:
            threshold = 1e-3 * float(np.max(np.abs(y_all - np.mean(y_all))))
    else:
        threshold = _finite("threshold", threshold, nonneg=True)
    r = _detrend(t, y)
    crossings = _upward_crossings(t, r, 0.05 * float(np.ptp(r)))
    if crossings.size >= 3:
        # Trend from the cycle means (a line fitted to the samples themselves tilts with the
        # oscillation), then the crossings again on the signal about that trend.
        trend = _cycle_mean_trend(t, y, crossings)
        r = y - trend(t)
        crossings = _upward_crossings(t, r, 0.05 * float(np.ptp(r)))
    if crossings.size >= 2:
        span = (t >= crossings[0]) & (t <= crossings[-1])
        if np.count_nonzero(span) >= 4:  # whole cycles only
            t, y, r = t[span], y[span], r[span]
        n_cycles = crossings.size - 1
        omega = 2 * math.pi * n_cycles / float(crossings[-1] - crossings[0])
    else:
        n_cycles, omega = 0, math.nan
    mean = float(np.mean(y))
    amplitude = 0.5 * float(np.ptp(r))
    half = t.size // 2
    a1 = 0.5 * float(np.ptp(r[:half])) if half >= 1 else math.nan
    a2 = 0.5 * float(np.ptp(r[half:]))
    growth = a2 / a1 if a1 > 0 else (math.inf if a2 > 0 else math.nan)
    oscillating = bool(amplitude >= threshold and amplitude > 0 and n_cycles >= 2)
    sustained = bool(oscillating and 1 / (1 + tolerance) <= growth <= 1 + tolerance)
    return Oscillation(signal=signal, window=(float(t[0]), float(t[-1])), amplitude=amplitude,
                       omega=omega, mean=mean, n_cycles=n_cycles, growth_ratio=growth,
                       oscillating=oscillating, sustained=sustained,
                       threshold=float(threshold))


def _detrend(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y`` less its least-squares line in ``t``."""
    tc = t - t.mean()
    yc = y - y.mean()
    denom = float(np.dot(tc, tc))
    return yc - (float(np.dot(tc, yc)) / denom) * tc if denom > 0 else yc


def _cycle_mean_trend(t: np.ndarray, y: np.ndarray, crossings: np.ndarray) -> Any:
    """Least-squares line through the mean of ``y`` over each cycle (at its mid-time)."""
    mids, means = [], []
    for t0, t1 in zip(crossings[:-1], crossings[1:], strict=True):
        inside = (t >= t0) & (t < t1)
        if np.any(inside):
            mids.append(0.5 * (t0 + t1))
            means.append(float(np.mean(y[inside])))
    if len(mids) < 2:
        level = float(np.mean(means)) if means else float(np.mean(y))
        return lambda tt: np.full_like(tt, level)
    slope, intercept = np.polyfit(np.asarray(mids), np.asarray(means), 1)
    return lambda tt: intercept + slope * tt


def _upward_crossings(t: np.ndarray, r: np.ndarray, hysteresis: float) -> np.ndarray:
    """Times [s] where ``r`` rises through 0, having been below ``-hysteresis`` before."""
    if hysteresis <= 0:
        return np.array([])
    idx = np.flatnonzero(np.abs(r) > hysteresis)
    if idx.size < 2:
        return np.array([])
    side = r[idx] > 0
    ups = np.flatnonzero(side[1:] & ~side[:-1])  # below -h at idx[k], above +h at idx[k+1]
    times = []
    for k in ups:
        lo, hi = idx[k], idx[k + 1]
        seg = r[lo:hi + 1]
        j = lo + int(np.argmax(seg >= 0.0))  # first sample at or above zero
        r0, r1 = r[j - 1], r[j]
        frac = -r0 / (r1 - r0) if r1 != r0 else 0.0
        times.append(t[j - 1] + frac * (t[j] - t[j - 1]))
    return np.asarray(times)

