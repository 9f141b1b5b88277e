"""The loops of [1] closed by block algebra on named signals, their cuts and margins.

Three configurations:

``"speed"``
    The motor-speed loop of Fig. 10: ``ωd -> Gcs -> Kc·G1 -> G2 -> ωm`` with the pump,
    hydraulics and load attached (the load torque ``(Dp/A)·F`` acts on the motor), no
    position loop.  Input ``omega_d``.
``"conventional"``
    Figs. 9-10: a P position loop, ``ωd = KposConv·(xd - x)`` (Eq. (27)), around the speed
    loop.  Input ``xd``.
``"mil"``
    The multiple-inner-loop controller of Fig. 11:
    ``ωd = KposMIL·(xd - x) + σ·Ginner·(ωm - (A/Dp)·ẋ) - KB·ẋ`` with ``σ = params.inner_sign``
    (+1 in the paper) and Ginner per ``params.ginner``.  Input ``xd``.

In every configuration the backlash between motor and pump enters as a real gain ``N``
(``ωp = N·ωm``; ``N = 1`` means no backlash, a describing-function value otherwise), and
``TDB`` [N·m] and ``Ppipe`` [Pa] are disturbance inputs (Eqs. (16)-(17), (11)).

Loop-breaking points (``cut``), each giving ``L`` such that the loop is ``1 + L = 0``:

``"speed"``
    the ωm measurement into the speed error; ``L = -ωm/ωm,in``.
``"position"``
    the x measurement into the position error; ``L = -x/x_in``.
``"backlash"``
    the backlash output; ``L = -ωm/ωp = -θm/θp``, the loop the describing function closes
    (``1 + N(A)·L(jω) = 0``).  ``N`` is not part of this ``L``.
``"inner"`` (MIL only)
    Ginner's output into the ωd junction; ``L = -ω_inner/ω_inner,in``.

The blocks are python-control systems with named signals, and the connections are the ones
``control.interconnect`` derives from the names; the closed matrices are formed in closed
form on python-control's connection maps (:mod:`eha_lti._blockalgebra`: under 1 ms a loop
instead of the 16-23 ms of python-control's numerical linearisation, plus about 3 ms to
build the blocks, ``python benchmarks/run.py`` case 7c; the tests compare both on every
loop and cut).  A point's blocks and closed-loop poles are cached (the last 32 parameter
sets), since the margins of every cut need them; the returned systems are always new
objects.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME DSCC 2009, DSCC2009-2586.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from . import _blockalgebra, transfer
from .parameters import EHAParameters

__all__ = [
    "CONFIGS",
    "CUTS",
    "ClosedLoopVerdict",
    "Margins",
    "StepMetrics",
    "closed_loop",
    "closed_loop_poles",
    "cuts_for",
    "frequency_response",
    "kpos",
    "margins",
    "open_loop",
    "plant_blocks",
    "step_metrics",
    "verdict",
]

CONFIGS = ("speed", "conventional", "mil")
CUTS = ("speed", "position", "backlash", "inner")
_CUTS_BY_CONFIG = {
    "speed": ("speed", "backlash"),
    "conventional": ("speed", "position", "backlash"),
    "mil": ("speed", "position", "backlash", "inner"),
}

# For each cut: (block whose input is renamed, the signal it consumed, the loop's output).
_CUT_POINTS = {
    "speed": ("speed_error", "omega_m", "omega_m"),
    "position": ("position_error", "x", "x"),
    "backlash": ("pump_flow", "omega_p", "omega_m"),
    "inner": ("omega_d_sum", "omega_inner", "omega_inner"),
}


def _check_config(config: str) -> None:
    if config not in CONFIGS:
        raise ValueError(f"config must be one of {', '.join(CONFIGS)}; got {config!r}")


def cuts_for(config: str) -> tuple[str, ...]:
    """Loop-breaking points available in ``config``.

    Examples
    --------
    >>> from eha_lti.loops import cuts_for
    >>> cuts_for("conventional")
    ('speed', 'position', 'backlash')
    >>> cuts_for("mil")
    ('speed', 'position', 'backlash', 'inner')
    """
    _check_config(config)
    return _CUTS_BY_CONFIG[config]


def _check_cut(config: str, cut: str) -> None:
    if cut not in _CUTS_BY_CONFIG[config]:
        raise ValueError(f"cut must be one of {', '.join(_CUTS_BY_CONFIG[config])} for "
                         f"config {config!r}; got {cut!r}")


def _check_params(params: EHAParameters) -> EHAParameters:
    if not isinstance(params, EHAParameters):
        raise ValueError(f"params must be an EHAParameters; got {type(params).__name__}")
    return params


def _check_N(N: float) -> float:
    if isinstance(N, bool) or not isinstance(N, (int, float, np.floating, np.integer)):
        raise ValueError(f"backlash gain N must be a real number in [0, inf); got {N!r}")
    value = float(N)
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"backlash gain N must be a finite number >= 0; got {N!r}")
    return value


def kpos(params: EHAParameters, config: str) -> float:
    """Position gain of ``config``: ``KposConv``, ``KposMIL``, or 0 for the speed loop.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.loops import kpos
    >>> p = EHAParameters()
    >>> kpos(p, "conventional"), kpos(p, "mil"), kpos(p, "speed")
    (75000.0, 230000.0, 0.0)
    """
    _check_config(config)
    return {"speed": 0.0, "conventional": params.KposConv, "mil": params.KposMIL}[config]


def plant_blocks(params: EHAParameters, N: float = 1.0, position: bool = True) -> list[Any]:
    """The actuator's blocks as named python-control systems (no controller).

    Motor (back-emf junction, ``G1``, ``Kc``, the torque junction of Eq. (16) and the inertia
    ``1/(Jpm s + Kpvisc + Kfric)``: together ``ωm = G2·(Kc G1 V_c - ...)`` of Eq. (17)),
    the backlash gain ``N`` (``omega_m -> omega_p``), the pump-flow junction (Eq. (11)),
    ``GH``, the load ``M ẍ + B ẋ = F`` (outputs ``xdot``, ``x``; ``xdot`` alone with
    ``position=False``, for the speed loop, where ``x`` feeds nothing back and would only add
    a pole at 0) and the load torque ``(Dp/A)·F``.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.loops import plant_blocks
    >>> blocks = plant_blocks(EHAParameters())
    >>> len(blocks), blocks[2].name, blocks[12].name
    (15, 'G1', 'GH')
    >>> next(b for b in blocks if b.name == "load").output_labels
    ['xdot', 'x']
    >>> speed_only = plant_blocks(EHAParameters(), position=False)
    >>> next(b for b in speed_only if b.name == "load").output_labels
    ['xdot']
    """
    N = _check_N(N)
    p = params
    # Motor in its physical form (Eqs. (13)-(16)): the same transfer as Kc·G1 followed by G2
    # of Eq. (17), without the extra mode at -Rc/Lc that the cascade Kc·G1·G2 carries.
    emf = control.summing_junction(inputs=["V_c", "-V_emf"], output="V_net", name="emf_sum")
    k_w = control.tf([p.Kw], [1.0], inputs="omega_m", outputs="V_emf", name="back_emf")
    k_c = control.tf([p.Kc], [1.0], inputs="I_c", outputs="T_m", name="Kc")
    torque = control.summing_junction(
        inputs=["T_m", "-TDB", "-T_load", "-T_pipe"], output="T_acc", name="torque_sum")
    inertia = control.tf([1.0], [p.Jpm, p.Kpvisc + p.Kfric], inputs="T_acc", outputs="omega_m",
                         name="inertia")
    t_pipe = control.tf([2 * p.Dp], [1.0], inputs="Ppipe", outputs="T_pipe", name="pipe_torque")
    backlash = control.tf([N], [1.0], inputs="omega_m", outputs="omega_p", name="backlash")
    pump = control.tf([p.Dp], [1.0], inputs="omega_p", outputs="Q_p", name="pump")
    flow = control.summing_junction(inputs=["Q_p", "-Q_x", "-Q_pipe"], output="Q_net",
                                    name="flow_sum")
    q_x = control.tf([p.A], [1.0], inputs="xdot", outputs="Q_x", name="piston_flow")
    q_pipe = control.tf([2 * p.xi], [1.0], inputs="Ppipe", outputs="Q_pipe", name="pipe_leak")
    if position:
        load = control.ss([[0.0, 1.0], [0.0, -p.B / p.M]], [[0.0], [1.0 / p.M]],
                          [[0.0, 1.0], [1.0, 0.0]], [[0.0], [0.0]],
                          inputs="F", outputs=["xdot", "x"], states=["x", "xdot"], name="load")
    else:
        load = control.ss([[-p.B / p.M]], [[1.0 / p.M]], [[1.0]], [[0.0]],
                          inputs="F", outputs=["xdot"], states=["xdot"], name="load")
    t_load = control.tf([p.Dp / p.A], [1.0], inputs="F", outputs="T_load", name="load_torque")
    return [emf, k_w, transfer.G1(p), k_c, torque, inertia, t_pipe, backlash, pump, flow, q_x,
            q_pipe, transfer.GH(p), load, t_load]


def _controller_blocks(params: EHAParameters, config: str) -> list[Any]:
    p = params
    speed_err = control.summing_junction(inputs=["omega_d", "-omega_m"], output="e_omega",
                                         name="speed_error")
    blocks = [speed_err, transfer.Gcs(p)]
    if config == "speed":
        return blocks
    pos_err = control.summing_junction(inputs=["xd", "-x"], output="e_x", name="position_error")
    kp = control.tf([kpos(p, config)], [1.0], inputs="e_x", outputs="omega_pos", name="Kpos")
    blocks += [pos_err, kp]
    if config == "conventional":
        blocks.append(control.summing_junction(inputs=["omega_pos"], output="omega_d",
                                               name="omega_d_sum"))
        return blocks
    inner_err = control.summing_junction(inputs=["omega_m", "-omega_x"], output="e_inner",
                                         name="inner_error")
    omega_x = control.tf([p.A / p.Dp], [1.0], inputs="xdot", outputs="omega_x",
                         name="load_speed")
    kb = control.tf([p.KB], [1.0], inputs="xdot", outputs="omega_B", name="KB")
    sign = "" if p.inner_sign > 0 else "-"
    omega_d = control.summing_junction(inputs=["omega_pos", f"{sign}omega_inner", "-omega_B"],
                                       output="omega_d", name="omega_d_sum")
    return blocks + [inner_err, omega_x, transfer.Ginner(p), kb, omega_d]


def _blocks(params: EHAParameters, config: str, N: float) -> list[Any]:
    return list(_blocks_cached(_check_params(params), config, _check_N(N)))


@functools.lru_cache(maxsize=32)
def _blocks_cached(params: EHAParameters, config: str, N: float) -> tuple[Any, ...]:
    # Cached: a study point asks for the same blocks for its closed loop and every cut.  The
    # blocks are shared, never modified (cuts rename inputs on copies).
    blocks = plant_blocks(params, N, position=config != "speed")
    blocks += _controller_blocks(params, config)
    # Name the block that consumes omega_p so that the backlash cut can find it.
    blocks = [b.copy(name="pump_flow") if b.name == "pump" else b for b in blocks]
    return tuple(b if isinstance(b, control.StateSpace) else control.ss(b, name=b.name)
                 for b in blocks)


def _rename_input(block: Any, old: str, new: str) -> Any:
    """A copy of ``block`` whose input ``old`` is called ``new`` (for a loop cut)."""
    names = [new if n == old else n for n in block.input_labels]
    if names == list(block.input_labels):
        raise RuntimeError(f"block {block.name} has no input {old}")  # internal error
    sys = control.ss(block) if not isinstance(block, control.StateSpace) else block
    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=names, outputs=block.output_labels,
                      name=block.name)


def closed_loop(params: EHAParameters, config: str = "mil", N: float = 1.0
                ) -> control.StateSpace:
    """The closed loop of ``config`` as a state space with named signals.

    Inputs: ``xd`` [m] (``omega_d`` [rad/s] for ``"speed"``), ``TDB`` [N·m], ``Ppipe`` [Pa].
    Outputs: ``x`` [m], ``xdot`` [m/s], ``omega_m`` [rad/s], ``omega_p`` [rad/s], ``F`` [N],
    ``omega_d`` [rad/s], ``V_c`` [V]; for ``"speed"`` neither ``x`` (the load position
    feeds nothing back there) nor ``omega_d`` (the input).

    Parameters
    ----------
    params : EHAParameters
    config : {"speed", "conventional", "mil"}
    N : float
        Real backlash gain ``ωp = N·ωm`` (1 = no backlash).

    Returns
    -------
    control.StateSpace

    Examples
    --------
    >>> from eha_lti import EHAParameters, closed_loop
    >>> cl = closed_loop(EHAParameters(), "conventional")
    >>> cl.input_labels, cl.nstates
    (['xd', 'TDB', 'Ppipe'], 6)
    >>> cl.output_labels
    ['x', 'xdot', 'omega_m', 'omega_p', 'F', 'omega_d', 'V_c']
    >>> round(float(cl["x", "xd"].dcgain()), 9)  # the position loop has no steady error
    1.0
    """
    _check_config(config)
    ref = "omega_d" if config == "speed" else "xd"
    outputs = ["xdot", "omega_m", "omega_p", "F", "V_c"]
    if config != "speed":
        outputs = ["x", *outputs[:4], "omega_d", "V_c"]
    return _blockalgebra.interconnect(_blocks(params, config, N), name=f"{config}_closed_loop",
                                      inplist=[ref, "TDB", "Ppipe"], outlist=outputs,
                                      inputs=[ref, "TDB", "Ppipe"], outputs=outputs)


def open_loop(params: EHAParameters, config: str = "mil", cut: str = "backlash",
              N: float = 1.0) -> control.StateSpace:
    """Open-loop transfer ``L`` at a loop-breaking point, all other loops closed.

    Sign convention: the loop closes as ``1 + L = 0`` (negative feedback), i.e. ``L`` is
    minus the transfer from the signal injected at the cut to the signal returned there.
    For ``cut="backlash"``, ``L = -θm/θp`` and the backlash gain ``N`` is left out of it
    (the describing function closes ``1 + N·L = 0``); for other cuts the backlash is the
    gain ``N``.

    Returns
    -------
    control.StateSpace
        SISO, input ``<signal>_in``, output ``L_<cut>``.

    Examples
    --------
    >>> from eha_lti import EHAParameters, open_loop
    >>> L = open_loop(EHAParameters(), "conventional", "position")
    >>> L.input_labels, L.output_labels
    (['x_in'], ['L_position'])
    >>> open_loop(EHAParameters(), "mil", "backlash").input_labels
    ['omega_p_in']
    """
    _check_config(config)
    _check_cut(config, cut)
    block_name, signal, returned = _CUT_POINTS[cut]
    blocks = _blocks(params, config, N)
    if cut == "backlash":
        blocks = [b for b in blocks if b.name != "backlash"]
    cut_in = f"{signal}_in"
    blocks = [_rename_input(b, signal, cut_in) if b.name == block_name else b for b in blocks]
    neg = control.tf([-1.0], [1.0], inputs=returned, outputs=f"L_{cut}", name="minus")
    return _blockalgebra.interconnect(blocks + [neg], name=f"L_{config}_{cut}",
                                      inplist=[cut_in], outlist=[f"L_{cut}"],
                                      inputs=[cut_in], outputs=[f"L_{cut}"],
                                      check_unused=False)


# --------------------------------------------------------------------------- margins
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
    >>> from eha_lti.loops import ClosedLoopVerdict, verdict
    >>> v = verdict([-1.0, -2.0 + 3.0j, -2.0 - 3.0j])
    >>> isinstance(v, ClosedLoopVerdict), v.verdict, v.max_real_pole
    (True, 'stable', -1.0)
    """

    verdict: str
    max_real_pole: float
    poles: np.ndarray = field(repr=False)


def closed_loop_poles(params: EHAParameters, config: str = "mil", N: float = 1.0
                      ) -> np.ndarray:
    """Poles of the closed loop of ``config`` [1/s], sorted by real part (largest first).

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters, closed_loop_poles
    >>> poles = closed_loop_poles(EHAParameters(), "conventional")
    >>> poles.size, round(float(poles[0].real), 3)
    (6, -2.404)
    >>> bool(np.all(np.diff(poles.real) <= 0))
    True
    """
    _check_config(config)
    return _closed_loop_poles_cached(_check_params(params), config, _check_N(N)).copy()


@functools.lru_cache(maxsize=32)
def _closed_loop_poles_cached(params: EHAParameters, config: str, N: float) -> np.ndarray:
    poles = np.linalg.eigvals(closed_loop(params, config, N).A)
    poles = poles[np.argsort(-poles.real, kind="stable")]
    poles.setflags(write=False)
    return poles


def verdict(poles: np.ndarray, rtol: float = 1e-9) -> ClosedLoopVerdict:
    """Classify poles: unstable if any real part > tol, marginal if within tol of 0.

    ``tol = rtol·max(1, max|p|)`` absorbs the rounding of the eigenvalue solver on poles that
    span several decades.

    Examples
    --------
    >>> from eha_lti import EHAParameters, closed_loop_poles
    >>> from eha_lti.loops import verdict
    >>> verdict([-1.0, 1j, -1j]).verdict
    'marginal'
    >>> v = verdict([-1.0, 2.0])
    >>> v.verdict, v.max_real_pole
    ('unstable', 2.0)
    >>> verdict(closed_loop_poles(EHAParameters(), "mil")).verdict  # its pole at s = 0
    'marginal'
    """
    poles = np.asarray(poles, complex)
    if poles.size == 0:
        return ClosedLoopVerdict("stable", -math.inf, poles)
    tol = rtol * max(1.0, float(np.max(np.abs(poles))))
    max_re = float(np.max(poles.real))
    word = "unstable" if max_re > tol else "marginal" if max_re >= -tol else "stable"
    return ClosedLoopVerdict(word, max_re, poles)


@dataclass(frozen=True)
class Margins:
    """Stability margins of one loop cut, and the closed-loop verdict from its poles.

    Attributes
    ----------
    config, cut : str
        Configuration and loop-breaking point.
    N : float
        Backlash gain used.
    gm : float
        Gain margin as a ratio [-] (``inf`` when the phase never crosses -180°).
    gm_db : float
        Gain margin [dB].
    omega_pc : float
        Phase-crossover frequency [rad/s] (where ∠L = -180°), ``nan`` if none.
    pm_deg : float
        Phase margin [deg] (``inf`` when |L| never crosses 1).
    omega_gc : float
        Gain-crossover frequency [rad/s] (where |L| = 1), ``nan`` if none.
    sm : float
        Stability margin: smallest distance of L(jω) from -1 [-].
    omega_sm : float
        Frequency of the stability margin [rad/s].
    crossings : dict
        Every crossing, as ``stability_margins(..., returnall=True)`` gives:
        ``gm``, ``omega_pc``, ``pm_deg``, ``omega_gc`` (lists).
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
    >>> round(m.gm, 4), round(m.pm_deg, 2), len(m.crossings["omega_gc"])
    (1.0088, 2.69, 3)
    """

    config: str
    cut: str
    N: float
    gm: float
    gm_db: float
    omega_pc: float
    pm_deg: float
    omega_gc: float
    sm: float
    omega_sm: float
    crossings: dict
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

        def clean(v: Any) -> Any:
            if isinstance(v, (list, tuple)):
                return [clean(u) for u in v]
            if isinstance(v, dict):
                return {k: clean(u) for k, u in v.items()}
            if isinstance(v, (float, np.floating)):
                return float(v) if math.isfinite(v) else None
            return v

        return clean({
            "config": self.config, "cut": self.cut, "N": self.N, "gm": self.gm,
            "gm_db": self.gm_db, "omega_pc": self.omega_pc, "pm_deg": self.pm_deg,
            "omega_gc": self.omega_gc, "sm": self.sm, "omega_sm": self.omega_sm,
            "verdict": self.verdict, "max_real_pole": self.max_real_pole,
            "open_loop_unstable_poles": self.open_loop_unstable_poles,
            "crossings": self.crossings,
        })


def frequency_response(sys: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    """``L(jω)`` of a SISO state space on a frequency grid, in one batched solve.

    ``C (jωI - A)⁻¹ B + D`` for all ω at once (numpy's stacked ``solve``); accurate where
    the polynomial (transfer-function) form is ill-conditioned.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.loops import frequency_response
    >>> L = open_loop(EHAParameters(), "conventional", "position")
    >>> w = np.array([1.0, 10.0, 100.0])
    >>> h = frequency_response(L, w)
    >>> h.shape, h.dtype
    ((3,), dtype('complex128'))
    >>> bool(np.allclose(h, [complex(L(1j * wk)) for wk in w]))
    True
    """
    omega = np.asarray(omega, float)
    if sys.nstates == 0:
        return np.full(omega.shape, complex(sys.D[0, 0]))
    n = sys.nstates
    M = 1j * omega.reshape(-1, 1, 1) * np.eye(n) - sys.A
    rhs = np.broadcast_to(sys.B[:, :1].astype(complex), (omega.size, n, 1))
    x = np.linalg.solve(M, rhs)[..., 0]
    # C x for every ω: einsum, not ``x @ C``.  The (n_ω × n) complex matrix-vector product
    # goes to OpenBLAS (zgemv), which above a few hundred rows wakes a worker thread; on a
    # busy machine that costs a scheduler tick (8-12 ms measured for 2000 × 6, against
    # 0.02 ms for einsum, which does not call BLAS; the same values to rounding: bit-identical
    # on six of the seven loop cuts, 5e-16 relative on the seventh).
    return (np.einsum("ij,j->i", x, sys.C[0].astype(complex)) + sys.D[0, 0]).reshape(
        omega.shape)


def _crossings(L: control.StateSpace) -> dict[str, Any]:
    """Every gain and phase crossing of ``L(jω)``, refined by Brent's method.

    The grid spans 1e-4 times the smallest non-zero pole magnitude to 1e3 times the largest,
    200 points a decade; sign changes of ``|L| - 1`` (gain crossings) and of ``Im L`` with
    ``Re L < 0`` (phase crossings at -180°) are refined to machine precision.  A phase
    crossing at ω = 0 is reported when ``L(0)`` is finite, real and negative.
    """
    from scipy.optimize import brentq, minimize_scalar

    poles = np.abs(np.linalg.eigvals(L.A)) if L.nstates else np.array([1.0])
    nz = poles[poles > 1e-9 * max(1.0, poles.max())]
    lo = 1e-4 * (nz.min() if nz.size else 1.0)
    hi = 1e3 * max(1.0, poles.max())
    w = np.logspace(np.log10(lo), np.log10(hi), int(200 * np.log10(hi / lo)) + 1)
    h = frequency_response(L, w)

    def f(x: float) -> complex:
        return complex(frequency_response(L, np.array([x]))[0])

    with np.errstate(divide="ignore"):  # |L| = 0 (e.g. a cut whose gain is 0): log -> -inf
        mag = np.log(np.abs(h))
    gc = [brentq(lambda x: np.log(abs(f(x))), w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-15)
          for i in np.nonzero(np.sign(mag[:-1]) * np.sign(mag[1:]) < 0)[0]]
    im = h.imag
    idx = np.nonzero((np.sign(im[:-1]) * np.sign(im[1:]) < 0)
                     & (h.real[:-1] < 0) & (h.real[1:] < 0))[0]
    pc = [brentq(lambda x: f(x).imag, w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-15)
          for i in idx]
    # A finite, real, negative L(0): the phase sits at -180° at DC.
    dc = h[0]
    if (dc.real < 0 and abs(dc.imag) < 1e-6 * abs(dc)
            and abs(h[200] - dc) < 1e-3 * abs(dc)):
        pc = [0.0, *pc]
    k = int(np.argmin(np.abs(1 + h)))
    a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    res = minimize_scalar(lambda x: abs(1 + f(x)), bounds=(a, b), method="bounded",
                          options={"xatol": 1e-12 * a})
    w_sm, sm = (res.x, res.fun) if res.fun < abs(1 + h[k]) else (w[k], abs(1 + h[k]))
    wpc = np.array(pc, float)
    lpc = np.array([abs(f(x)) if x > 0 else abs(dc) for x in pc])
    wgc = np.array(gc, float)
    pm = np.array([(np.degrees(np.angle(f(x))) + 180.0 + 180.0) % 360.0 - 180.0 for x in gc])
    return {"omega_pc": wpc, "gm": 1.0 / lpc if lpc.size else lpc, "omega_gc": wgc,
            "pm_deg": pm, "sm": float(sm), "omega_sm": float(w_sm)}


def margins(params: EHAParameters, config: str = "mil", cut: str = "backlash",
            N: float = 1.0) -> Margins:
    """Stability margins at a loop cut and the closed-loop verdict from the poles.

    Every crossing of ``L(jω)`` (the open loop of :func:`open_loop`) is found on a dense
    logarithmic grid of the state-space frequency response and refined by Brent's method;
    this is python-control's ``stability_margins(..., returnall=True)`` information without
    its transfer-function route, whose polynomial roots are ill-conditioned for these loops
    (coefficients spanning 30 decades, near-cancelling pole-zero pairs at s = 0 that leave
    spurious crossings).  The headline gain margin is the crossing nearest 1 in dB
    (smallest ``|log gm|``), the headline phase margin the one of smallest ``|pm|``.  The
    verdict is read from the closed-loop poles, never from the margins: loops with several
    crossings or an unstable ``L`` make margins alone misleading.

    For ``cut="backlash"`` the backlash gain ``N`` multiplies ``L`` (so the margins are those
    of ``N·L``, and ``gm`` is the factor by which ``N`` may grow).

    Examples
    --------
    >>> from eha_lti import EHAParameters, margins
    >>> m = margins(EHAParameters(), "conventional", "position")
    >>> m.verdict, round(m.gm, 2), round(m.omega_pc, 1)
    ('stable', 4.06, 197.9)
    """
    _check_config(config)
    _check_cut(config, cut)
    N = _check_N(N)
    L = open_loop(params, config, cut, N)
    if cut == "backlash":
        L = L * N
    c = _crossings(L)
    gm_all, wpc_all, pm_all, wgc_all = c["gm"], c["omega_pc"], c["pm_deg"], c["omega_gc"]
    if gm_all.size:
        i = int(np.argmin(np.abs(np.log(gm_all))))
        gm, omega_pc = float(gm_all[i]), float(wpc_all[i])
    else:
        gm, omega_pc = math.inf, math.nan
    if pm_all.size:
        j = int(np.argmin(np.abs(pm_all)))
        pm, omega_gc = float(pm_all[j]), float(wgc_all[j])
    else:
        pm, omega_gc = math.inf, math.nan
    gm_db = 20 * math.log10(gm) if gm > 0 else -math.inf
    v = verdict(closed_loop_poles(params, config, N))
    ol_poles = np.linalg.eigvals(L.A) if L.nstates else np.array([])
    tol = 1e-9 * max(1.0, float(np.max(np.abs(ol_poles)))) if ol_poles.size else 0.0
    return Margins(
        config=config, cut=cut, N=N, gm=gm, gm_db=gm_db, omega_pc=omega_pc, pm_deg=pm,
        omega_gc=omega_gc, sm=c["sm"], omega_sm=c["omega_sm"],
        crossings={"gm": gm_all.tolist(), "omega_pc": wpc_all.tolist(),
                   "pm_deg": pm_all.tolist(), "omega_gc": wgc_all.tolist()},
        verdict=v.verdict, max_real_pole=v.max_real_pole,
        open_loop_unstable_poles=int(np.sum(ol_poles.real > tol)),
    )


# --------------------------------------------------------------------------- step response
@dataclass(frozen=True)
class StepMetrics:
    """Step response of the position (or speed) loop to its reference.

    Attributes
    ----------
    rise_time : float
        10-90 % rise time [s].
    settling_time : float
        2 % settling time [s].
    overshoot : float
        Percent overshoot [%].
    steady_state_error : float
        ``1 - y(∞)/r`` from the DC gain of the closed loop [-].
    peak : float
        Peak of the unit-step response [-].

    Examples
    --------
    >>> from eha_lti import EHAParameters, step_metrics
    >>> from eha_lti.loops import StepMetrics
    >>> s = step_metrics(EHAParameters(), "conventional")
    >>> isinstance(s, StepMetrics), round(s.peak, 4)
    (True, 1.0006)
    """

    rise_time: float
    settling_time: float
    overshoot: float
    steady_state_error: float
    peak: float


def step_metrics(params: EHAParameters, config: str = "mil", N: float = 1.0) -> StepMetrics:
    """Rise time, overshoot, settling time and steady-state error of x/xd (ωm/ωd for speed).

    Uses :func:`control.step_info` on the closed loop; the steady-state error comes from
    the DC gain.  Unstable loops raise ``ValueError``.

    Examples
    --------
    >>> from eha_lti import EHAParameters, step_metrics
    >>> s = step_metrics(EHAParameters(), "conventional")
    >>> round(s.rise_time * 1e3, 1), round(s.overshoot, 3), s.steady_state_error
    (78.0, 0.062, 0.0)
    >>> step_metrics(EHAParameters(), "mil")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    ValueError: the mil loop is marginal (largest real pole ...): no step response to measure
    """
    cl = closed_loop(params, config, N)
    ref = "omega_d" if config == "speed" else "xd"
    out = "omega_m" if config == "speed" else "x"
    v = verdict(np.linalg.eigvals(cl.A))
    if v.verdict != "stable":
        raise ValueError(f"the {config} loop is {v.verdict} (largest real pole "
                         f"{v.max_real_pole:.4g} 1/s): no step response to measure")
    siso = cl[out, ref]
    # Horizon: ten time constants of the slowest pole, sampled finely enough for the fastest.
    re = np.abs(v.poles.real)
    t_final = 10.0 / max(float(re.min()), 1e-3)
    T = np.linspace(0.0, t_final, int(min(2e5, max(2e4, t_final * float(np.abs(v.poles).max())))))
    info = control.step_info(siso, T=T)
    dc = float(np.real(control.dcgain(siso)))
    return StepMetrics(rise_time=float(info["RiseTime"]),
                       settling_time=float(info["SettlingTime"]),
                       overshoot=float(info["Overshoot"]), steady_state_error=1.0 - dc,
                       peak=float(info["Peak"]))
