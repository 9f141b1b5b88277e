"""The loops of :mod:`eha_lti.loops` as plain matrices, without python-control objects.

A parameter study, ``eha-lti margins`` and :func:`eha_lti.stability.margins` need the
matrices of a closed loop and of its cuts, not python-control systems: building the blocks
as python-control objects and converting them costs more than the arithmetic of the loop.
Here every block of :func:`eha_lti.loops.plant_blocks` and
:func:`eha_lti.loops.controller_blocks` is a :class:`Block` of numpy arrays with the same
signal names, in the same order, realised as python-control realises it (a first-order
transfer function ``(n1 s + n0)/(d1 s + d0)`` as ``A = -d0/d1``, ``B = 1``,
``C = n0/d1 - (n1/d1)(d0/d1)``, ``D = n1/d1``: the controllable canonical form of
``scipy.signal.tf2ss`` after its normalisation by ``d1``; a gain ``k/d0`` as ``D``), the
blocks are connected by signal name (:func:`eha_lti._blockalgebra.structure_by_name`) and
closed by the formulas of :mod:`eha_lti._blockalgebra`.  The tests hold every block, every
connection map and every closed matrix bit for bit equal to those of the python-control
route, which :mod:`eha_lti.loops` keeps for the systems it returns.

The block matrices of a parameter set and its closed-loop poles are cached (the last 32
sets), and so are its cuts' matrices (the last 128): a study point asks for them at its
verdict, at every cut and at the limit-cycle search.  The arrays returned are
new ones (the cached ones are read-only).

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic (EHA)
   actuation systems", Proc. ASME Dynamic Systems and Control Conference, DSCC2009-2586,
   Hollywood CA, 2009.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import _blockalgebra
from ._validation import check_number
from .configs import check_config, check_cut, position_gain, reference_signal
from .parameters import EHAParameters, check_params
from .transfer import loop_polynomials

__all__ = ["CUT_POINTS", "Block", "blocks", "check_backlash_gain", "closed_loop_matrices",
           "closed_loop_poles", "cut_matrices", "open_loop_matrices", "stacked"]

#: For each cut: (block whose input is renamed, the signal it consumed, the loop's output).
CUT_POINTS = {
    "speed": ("speed_error", "omega_m", "omega_m"),
    "position": ("position_error", "x", "x"),
    "backlash": ("pump_flow", "omega_p", "omega_m"),
    "inner": ("omega_d_sum", "omega_inner", "omega_inner"),
    # the motor's Coulomb torque enters where the linear model's constant TDB does (Eq. (16))
    "coulomb": ("torque_sum", "TDB", "omega_m"),
    # the load friction F_f(ẋ) of Eqs. (1)-(3) on the load, M ẍ + B ẋ = F - F_f (Eq. (7)):
    # a junction inserted before the load block (the linear loops have no such force)
    "friction": ("load", "F_net", "xdot"),
}


def check_backlash_gain(Gb: object) -> float:
    """The real backlash gain ``Gb`` as a float, finite and in ``[0, 1000]``, else an error.

    ``Gb`` is the real describing function of Eq. (4) of [1] used as a gain,
    ``ωp = Gb·ωm`` (1: no backlash; 0: the gap, the motor turning freely).  Eq. (4) lies in
    ``[0, 1]``; larger gains are accepted up to 1000 for sweeps (beyond, the closed loop's
    matrices reach the limits of floating point: at 1e308 they overflow).

    Examples
    --------
    >>> from eha_lti.loops import check_backlash_gain
    >>> check_backlash_gain(0.5)
    0.5
    >>> check_backlash_gain(-1)
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: backlash gain Gb must be a finite number >= 0 and <= 1000; got -1
    """
    return check_number("backlash gain Gb", Gb, low=0.0, high=1e3)


class Block(NamedTuple):
    """One linear block: ``ẋ = A x + B u``, ``y = C x + D u`` with named signals.

    Attributes
    ----------
    name : str
        The block's name (that of the python-control block it mirrors).
    inputs, outputs : tuple of str
        Signal names of ``u`` and ``y``.
    A, B, C, D : tuple of tuple of float
        Its matrices, row by row (``numpy.array(block.A)``; no rows for a block without
        state): plain numbers, cheap to build for every parameter set.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import blocks
    >>> g1 = next(b for b in blocks(EHAParameters(), "mil") if b.name == "G1")
    >>> g1.inputs, g1.outputs, g1.A, g1.C
    (('V_net',), ('Ic',), ((-125.0,),), ((250.0,),))
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    A: tuple[tuple[float, ...], ...]
    B: tuple[tuple[float, ...], ...]
    C: tuple[tuple[float, ...], ...]
    D: tuple[tuple[float, ...], ...]

    def renamed(self, old: str, new: str) -> Block:
        """The block with its input ``old`` called ``new``."""
        return self._replace(inputs=tuple(new if s == old else s for s in self.inputs))

    @property
    def nstates(self) -> int:
        """The number of states."""
        return len(self.A)


def _gain(name: str, k: float, u: str, y: str) -> Block:
    """``control.tf([k], [1.0])``: the feedthrough ``k``."""
    return Block(name, (u,), (y,), (), (), ((),), ((float(k),),))


def _junction(name: str, inputs: Sequence[str], output: str) -> Block:
    """``control.summing_junction``: a ``-`` before a name subtracts it."""
    signs = tuple(-1.0 if s.startswith("-") else 1.0 for s in inputs)
    names = tuple(s[1:] if s.startswith("-") else s for s in inputs)
    return Block(name, names, (output,), (), (), ((),), (signs,))


def _trimmed(c: np.ndarray) -> list[float]:
    """The coefficients without leading zeros (python-control's and scipy's trimming of
    exact zeros), at least one."""
    out = [float(v) for v in np.atleast_1d(c)]
    while len(out) > 1 and out[0] == 0.0:
        out.pop(0)
    return out


def _transfer(name: str, num: np.ndarray, den: np.ndarray, u: str, y: str) -> Block:
    """A proper transfer function of order <= 1, realised as python-control realises it."""
    nums, dens = _trimmed(num), _trimmed(den)
    if len(dens) == 1 and len(nums) == 1:  # a gain: python-control's num/den
        return Block(name, (u,), (y,), (), (), ((),), ((nums[0] / dens[0],),))
    if len(dens) != 2 or len(nums) > 2:
        raise ValueError(f"block {name}: only proper transfer functions of order <= 1 here")
    n1, n0 = (0.0, nums[0]) if len(nums) == 1 else (nums[0], nums[1])
    d1, d0 = dens
    n1, n0, a = n1 / d1, n0 / d1, d0 / d1  # scipy.signal.normalize
    return Block(name, (u,), (y,), ((-a,),), ((1.0,),), ((n0 - n1 * a,),), ((n1,),))


def _layout(found: Sequence[Block]) -> tuple[tuple[int, int, int], tuple[np.ndarray, ...]]:
    """The stacked matrices' shape ``(n, nu, ny)`` and, for ``A, B, C, D``, the flat
    positions of the blocks' entries in them (row by row, block by block)."""
    n = sum(b.nstates for b in found)
    nu = sum(len(b.inputs) for b in found)
    ny = sum(len(b.outputs) for b in found)
    pos: tuple[list[int], ...] = ([], [], [], [])
    i = j = k = 0  # state, input, output offsets
    for b in found:
        di, dj, dk = b.nstates, len(b.inputs), len(b.outputs)
        for r in range(di):
            pos[0].extend((i + r) * n + i + c for c in range(di))
            pos[1].extend((i + r) * nu + j + c for c in range(dj))
        for r in range(dk):
            pos[2].extend((k + r) * n + i + c for c in range(di))
            pos[3].extend((k + r) * nu + j + c for c in range(dj))
        i, j, k = i + di, j + dj, k + dk
    return (n, nu, ny), tuple(np.array(q, dtype=np.intp) for q in pos)


_LAYOUTS: dict[tuple, tuple[tuple[int, int, int], tuple[np.ndarray, ...]]] = {}


def stacked(found: Sequence[Block]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Block-diagonal ``A, B, C, D`` of the blocks side by side, the entries scattered to
    positions computed once per block pattern: the arrays of
    :func:`eha_lti._blockalgebra.stacked` of the same blocks.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import blocks, stacked
    >>> [m.shape for m in stacked(blocks(EHAParameters(), "conventional"))]
    [(6, 6), (6, 28), (21, 6), (21, 28)]
    """
    key = tuple((b.nstates, len(b.inputs), len(b.outputs)) for b in found)
    layout = _LAYOUTS.get(key)
    if layout is None:
        layout = _LAYOUTS[key] = _layout(found)
    (n, nu, ny), pos = layout
    out = []
    for field, shape, where in zip((0, 1, 2, 3), ((n, n), (n, nu), (ny, n), (ny, nu)), pos,
                                   strict=True):
        m = np.zeros(shape)
        m.flat[where] = [v for b in found for row in b[3 + field] for v in row]
        out.append(m)
    return out[0], out[1], out[2], out[3]


def _plant(p: EHAParameters, Gb: float, position: bool) -> list[Block]:
    """The blocks of :func:`eha_lti.loops.plant_blocks`, in its order."""
    polys = loop_polynomials(p)
    if position:
        load = Block("load", ("F",), ("xdot", "x"), ((0.0, 1.0), (0.0, -p.B / p.M)),
                     ((0.0,), (1.0 / p.M,)), ((0.0, 1.0), (1.0, 0.0)), ((0.0,), (0.0,)))
    else:
        load = Block("load", ("F",), ("xdot",), ((-p.B / p.M,),), ((1.0 / p.M,),), ((1.0,),),
                     ((0.0,),))
    return [
        _junction("emf_sum", ["Vc", "-V_emf"], "V_net"),
        _gain("back_emf", p.Kw, "omega_m", "V_emf"),
        _transfer("G1", *polys["G1"], "V_net", "Ic"),  # Eq. (14)
        _gain("Kc", p.Kc, "Ic", "T_m"),
        _junction("torque_sum", ["T_m", "-TDB", "-T_load", "-T_pipe"], "T_acc"),  # Eq. (16)
        _transfer("inertia", *polys["inertia"], "T_acc", "omega_m"),
        _gain("pipe_torque", 2 * p.Dp, "Ppipe", "T_pipe"),
        _gain("backlash", Gb, "omega_m", "omega_p"),
        _gain("pump_flow", p.Dp, "omega_p", "Q_p"),  # named for the backlash cut
        _junction("flow_sum", ["Q_p", "-Q_x", "-Q_pipe"], "Q_net"),  # Eq. (11)
        _gain("piston_flow", p.A, "xdot", "Q_x"),
        _gain("pipe_leak", 2 * p.xi, "Ppipe", "Q_pipe"),
        _transfer("GH", *polys["GH"], "Q_net", "F"),  # Eq. (12)
        load,  # Eq. (7)
        _gain("load_torque", p.Dp / p.A, "F", "T_load"),
    ]


def _controller(p: EHAParameters, config: str) -> list[Block]:
    """The blocks of :func:`eha_lti.loops.controller_blocks`, in its order."""
    polys = loop_polynomials(p)
    out = [_junction("speed_error", ["omega_d", "-omega_m"], "e_omega"),
           _transfer("Gcs", *polys["Gcs"], "e_omega", "Vc")]  # Eq. (26)
    if config == "speed":
        return out
    out += [_junction("position_error", ["xd", "-x"], "e_x"),
            _gain("Kpos", position_gain(p, config), "e_x", "omega_pos")]  # Eq. (27)
    if config == "conventional":
        return out + [_junction("omega_d_sum", ["omega_pos"], "omega_d")]
    sign = "" if p.inner_sign > 0 else "-"
    return out + [_junction("inner_error", ["omega_m", "-omega_x"], "e_inner"),
                  _gain("load_speed", p.A / p.Dp, "xdot", "omega_x"),
                  _transfer("Ginner", *polys["Ginner"], "e_inner", "omega_inner"),  # Eq. (25)
                  _gain("KB", p.KB, "xdot", "omega_B"),
                  _junction("omega_d_sum", ["omega_pos", f"{sign}omega_inner", "-omega_B"],
                            "omega_d")]


@dataclass(frozen=True, eq=False)
class _Base:
    """A parameter set's blocks and their stacked matrices (read-only, shared)."""

    blocks: tuple[Block, ...]
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    u_start: tuple[int, ...]  # each block's first input in the stacked u
    y_start: tuple[int, ...]  # each block's first output in the stacked y
    static_key: tuple[int, ...]  # each block's number of states (:func:`_static_key`)


@functools.lru_cache(maxsize=32)
def _base(params: EHAParameters, config: str, Gb: float) -> _Base:
    # Cached: a study point asks for the same blocks for its closed loop and every cut.
    found = tuple(_plant(params, Gb, config != "speed") + _controller(params, config))
    matrices = stacked(found)
    for m in matrices:
        m.setflags(write=False)
    u_start, y_start, j, k = [], [], 0, 0
    for b in found:
        u_start.append(j)
        y_start.append(k)
        j, k = j + len(b.inputs), k + len(b.outputs)
    return _Base(found, matrices, tuple(u_start), tuple(y_start), _static_key(found))


def blocks(params: EHAParameters, config: str, Gb: float = 1.0) -> tuple[Block, ...]:
    """The blocks of ``config`` (plant, then controller) as :class:`Block` arrays.

    The same blocks, names and order as python-control's in :mod:`eha_lti.loops` (the pump
    named ``pump_flow``); their arrays are shared and read-only.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import blocks
    >>> [b.name for b in blocks(EHAParameters(), "conventional")][-3:]
    ['position_error', 'Kpos', 'omega_d_sum']
    """
    return _base(check_params(params), check_config(config), check_backlash_gain(Gb)).blocks


_STRUCTURES: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _structure(key: tuple, found: Sequence[Block], inplist: Sequence[str],
               outlist: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The connection maps of ``found``, cached under ``key`` (the configuration, the cut
    and the blocks' orders: the signal names, hence the maps, follow from them)."""
    st = _STRUCTURES.get(key)
    if st is None:
        st = _blockalgebra.structure_by_name([b.inputs for b in found],
                                             [b.outputs for b in found], inplist, outlist)
        for m in st:
            m.setflags(write=False)
        _STRUCTURES[key] = st
    return st


def _static_key(found: Sequence[Block]) -> tuple[int, ...]:
    return tuple(b.nstates for b in found)


def closed_loop_matrices(params: EHAParameters, config: str = "mil", Gb: float = 1.0
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of :func:`eha_lti.loops.closed_loop`, bit for bit.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import closed_loop_matrices
    >>> [m.shape for m in closed_loop_matrices(EHAParameters(), "conventional")]
    [(6, 6), (6, 3), (7, 6), (7, 3)]
    """
    base = _base(check_params(params), check_config(config), check_backlash_gain(Gb))
    outputs = ["xdot", "omega_m", "omega_p", "F", "Vc"]
    if config != "speed":
        outputs = ["x", *outputs[:4], "omega_d", "Vc"]
    st = _structure((config, "closed", base.static_key), base.blocks,
                    [reference_signal(config), "TDB", "Ppipe"], outputs)
    return _blockalgebra.close(*base.matrices, *st)


def open_loop_matrices(params: EHAParameters, config: str = "mil", cut: str = "backlash",
                       Gb: float = 1.0, with_gain: bool = False
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of :func:`eha_lti.loops.open_loop` (SISO ``L``), bit for bit; with
    ``with_gain`` those of :func:`eha_lti.loops.open_loop_with_gain` (``Gb·L`` at the
    backlash cut, python-control's ``L * Gb``: ``B`` and ``D`` scaled).

    The cut's blocks are the configuration's, the backlash block left out at the backlash
    cut, a junction ``F - F_f`` added before the load at the friction cut, and ``-1`` on
    the returned signal: their stacked matrices are those of the configuration's blocks
    with a static block's rows and columns removed or added.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import open_loop_matrices
    >>> A, B, C, D = open_loop_matrices(EHAParameters(), "mil", "backlash")
    >>> A.shape, B.shape, C.shape, D.shape
    ((7, 7), (7, 1), (1, 7), (1, 1))
    """
    check_cut(config, cut)
    return cut_matrices(params, config, (cut,), Gb, with_gain)[0]


def cut_matrices(params: EHAParameters, config: str, cuts: Sequence[str], Gb: float = 1.0,
                 with_gain: bool = False
                 ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`open_loop_matrices` of each of the loop cuts ``cuts`` of ``config`` (checked
    by the caller: :func:`eha_lti.configs.check_cut`), the parameters and the blocks' matrices
    checked and fetched once.

    Examples
    --------
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import cut_matrices, open_loop_matrices
    >>> p = EHAParameters()
    >>> both = cut_matrices(p, "mil", ("speed", "backlash"))
    >>> all(np.array_equal(a, b) for a, b in zip(both[1], open_loop_matrices(p, "mil")))
    True
    """
    Gb = check_backlash_gain(Gb)
    check_params(params)
    check_config(config)
    out = []
    for cut in cuts:
        A_cut, B_cut, C_cut, D_cut = (m.copy() for m in _cut_cached(params, config, cut, Gb))
        if with_gain and cut == "backlash":
            B_cut, D_cut = B_cut * Gb, D_cut * Gb
        out.append((A_cut, B_cut, C_cut, D_cut))
    return out


@functools.lru_cache(maxsize=128)
def _cut_cached(params: EHAParameters, config: str, cut: str, Gb: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    # Cached: a study point asks for its backlash cut for the margins and the limit cycles.
    base = _base(params, config, Gb)
    A, B, C, D = base.matrices
    n = A.shape[0]
    t = _cut_template(base, config, cut)
    nu, ny = t.u_keep.size, t.y_keep.size
    B2 = np.zeros((n, nu + t.D_added.shape[1]))
    C2 = np.zeros((ny + t.D_added.shape[0], n))
    D2 = np.zeros((ny + t.D_added.shape[0], nu + t.D_added.shape[1]))
    if nu == B.shape[1] and ny == C.shape[0]:  # every input and output kept, in order
        B2[:, :nu], C2[:ny], D2[:ny, :nu] = B, C, D
    else:
        B2[:, :nu] = B[:, t.u_keep]
        C2[:ny] = C[t.y_keep]
        D2[:ny, :nu] = D[t.y_keep[:, None], t.u_keep]
    D2[ny:, nu:] = t.D_added
    out = _blockalgebra.close(A, B2, C2, D2, *t.structure)
    for m in out:
        m.setflags(write=False)
    return out


class _CutTemplate(NamedTuple):
    """What a cut does to the stacked matrices of a configuration's blocks: the inputs and
    outputs kept, the feedthrough of the static blocks appended, the connection maps."""

    u_keep: np.ndarray
    y_keep: np.ndarray
    D_added: np.ndarray
    structure: tuple[np.ndarray, np.ndarray, np.ndarray]


_TEMPLATES: dict[tuple, _CutTemplate] = {}


def _cut_template(base: _Base, config: str, cut: str) -> _CutTemplate:
    """The :class:`_CutTemplate` of ``cut``, cached under the configuration, the cut and the
    blocks' orders (as the connection maps: the signal names follow from them)."""
    key = (config, cut, base.static_key)
    t = _TEMPLATES.get(key)
    if t is not None:
        return t
    found = list(base.blocks)
    ny, nu = base.matrices[3].shape
    u_keep, y_keep = np.arange(nu), np.arange(ny)
    block_name, signal, returned = CUT_POINTS[cut]
    if cut == "backlash":  # leave out the static backlash block: its input and output
        k = next(i for i, b in enumerate(found) if b.name == "backlash")
        u_keep, y_keep = np.delete(u_keep, base.u_start[k]), np.delete(y_keep, base.y_start[k])
        del found[k]
    added = [_gain("minus", -1.0, returned, f"L_{cut}")]
    if cut == "friction":  # F_net = F - F_f into the load, F_f injected
        found = [b.renamed("F", "F_net") if b.name == "load" else b for b in found]
        added.insert(0, _junction("load_force", ["F", "-F_f_in"], "F_net"))
        cut_in = "F_f_in"
    else:
        cut_in = f"{signal}_in"
        found = [b.renamed(signal, cut_in) if b.name == block_name else b for b in found]
    # static blocks appended: rows and columns of D (and zero ones of B, C)
    D_added = np.zeros((sum(len(b.outputs) for b in added), sum(len(b.inputs) for b in added)))
    i = j = 0
    for b in added:
        D_added[i:i + len(b.outputs), j:j + len(b.inputs)] = b.D
        i, j = i + len(b.outputs), j + len(b.inputs)
    found += added
    st = _structure((config, cut, _static_key(found)), found, [cut_in], [f"L_{cut}"])
    for m in (u_keep, y_keep, D_added):
        m.setflags(write=False)
    t = _TEMPLATES[key] = _CutTemplate(u_keep, y_keep, D_added, st)
    return t


def closed_loop_poles(params: EHAParameters, config: str = "mil", Gb: float = 1.0
                      ) -> np.ndarray:
    """Poles of the closed loop of ``config`` [1/s], sorted by real part (largest first).

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti._loopmatrices import closed_loop_poles
    >>> poles = closed_loop_poles(EHAParameters(), "conventional")
    >>> poles.size, round(float(poles[0].real), 3)
    (6, -2.404)
    """
    check_config(config)
    return _poles_cached(check_params(params), config, check_backlash_gain(Gb)).copy()


@functools.lru_cache(maxsize=32)
def _poles_cached(params: EHAParameters, config: str, Gb: float) -> np.ndarray:
    poles = np.linalg.eigvals(closed_loop_matrices(params, config, Gb)[0])
    poles = poles[np.argsort(-poles.real, kind="stable")]
    poles.setflags(write=False)
    return poles
