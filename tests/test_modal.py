"""The numeric loops (``_loopmatrices``), the modal frequency response (``_modal``) and the
margins computed on them, against python-control, 40-digit arithmetic, closed forms and
the previous route (LU solves on the grid, Brent's method)."""

import dataclasses
import math

import control
import mpmath
import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from eha_lti import _blockalgebra, _loopmatrices, _modal, configs, loops, stability
from eha_lti.parameters import EHAParameters

P = EHAParameters()
NAMES = ["B", "M", "A", "x0", "L", "beta_e", "xi", "Dp", "Rc", "Lc", "Kc", "Kw", "Kpvisc",
         "Kfric", "Jpm", "Kp", "KI", "KposConv", "KposMIL", "Kinner", "Pinner", "KB"]
VARIANTS = [{}, {"ginner": "pi"}, {"ginner": "gain"}, {"ginner": "gain", "inner_sign": -1},
            {"compliance": "chambers"}, {"Kinner": 0.0}, {"Kp": 0.0}, {"KB": 0.0}]


@pytest.fixture(params=[False, True], ids=["numpy", "compiled"])
def compiled(request):
    """Both routes of the modal sums: numpy array expressions and the numba kernels."""
    return request.param


def _params(seed, variant):
    p = P
    if seed is not None:
        rng = np.random.default_rng(seed)
        p = dataclasses.replace(P, **{n: getattr(P, n) * rng.uniform(0.5, 2.0) for n in NAMES})
    return dataclasses.replace(p, **variant)


# ------------------------------------------------------------------ the numeric loops
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("seed", [None, 3])
def test_blocks_are_python_controls_bit_for_bit(variant, seed):
    p = _params(seed, variant)
    for config in configs.CONFIGS:
        ours = _loopmatrices.blocks(p, config, 0.37)
        theirs = loops._blocks(p, config, 0.37)
        assert [b.name for b in ours] == [b.name for b in theirs]
        for b, ref in zip(ours, theirs, strict=True):
            assert list(b.inputs) == ref.input_labels and list(b.outputs) == ref.output_labels
            for name in "ABCD":
                mine, other = np.array(getattr(b, name), float), getattr(ref, name)
                assert mine.size == other.size
                assert np.array_equal(mine.reshape(other.shape), other), (b.name, name)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("seed", [None, 3])
@pytest.mark.parametrize("Gb", [1.0, 0.37])
def test_loop_matrices_are_the_python_control_loops_bit_for_bit(variant, seed, Gb):
    # The same blocks, the same connection maps and the same closed-form formulas: the same
    # floating-point numbers, so every result computed on them is the one of the systems.
    p = _params(seed, variant)
    for config in configs.CONFIGS:
        ref = loops.closed_loop(p, config, Gb)
        for name, mine in zip("ABCD", _loopmatrices.closed_loop_matrices(p, config, Gb),
                              strict=True):
            assert np.array_equal(mine, getattr(ref, name)), (config, name)
        assert np.array_equal(np.sort_complex(_loopmatrices.closed_loop_poles(p, config, Gb)),
                              np.sort_complex(np.linalg.eigvals(ref.A)))
        for cut in configs.cuts_for(config, linear=False):
            ref = loops.open_loop_with_gain(p, config, cut, Gb)
            mine = _loopmatrices.open_loop_matrices(p, config, cut, Gb, with_gain=True)
            for name, m in zip("ABCD", mine, strict=True):
                assert np.array_equal(m, getattr(ref, name)), (config, cut, name)


def test_connection_maps_are_control_interconnects():
    # structure_by_name against the maps python-control derives from the same names
    for config in configs.CONFIGS:
        blocks = loops._blocks(P, config, 1.0)
        ref = control.interconnect(blocks, inplist=["xd" if config != "speed" else "omega_d",
                                                    "TDB", "Ppipe"], outlist=["omega_m", "F"])
        K, E, Pm = _blockalgebra.structure_by_name(
            [b.input_labels for b in blocks], [b.output_labels for b in blocks],
            ["xd" if config != "speed" else "omega_d", "TDB", "Ppipe"], ["omega_m", "F"])
        assert np.array_equal(K, ref.connect_map)
        assert np.array_equal(E, ref.input_map)
        assert np.array_equal(Pm, ref.output_map)


def test_results_do_not_depend_on_the_caches():
    first = _loopmatrices.open_loop_matrices(P, "mil", "inner")
    _loopmatrices.open_loop_matrices(dataclasses.replace(P, Kinner=0.3), "mil", "inner")
    _loopmatrices._base.cache_clear()
    _loopmatrices._cut_cached.cache_clear()
    _loopmatrices._STRUCTURES.clear()
    again = _loopmatrices.open_loop_matrices(P, "mil", "inner")
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    poles = _loopmatrices.closed_loop_poles(P, "mil")
    poles[0] = 1e9  # a copy: the cache is untouched
    assert _loopmatrices.closed_loop_poles(P, "mil")[0] != 1e9


# ------------------------------------------------------------------ the modal form
def _exact(A, B, C, D, w):
    """L(jω) in 40-digit arithmetic (mpmath's LU solve of the same matrices)."""
    with mpmath.workdps(40):
        Am, Bm, Cm = (mpmath.matrix(M.tolist()) for M in (A, B, C))
        n = A.shape[0]
        return np.array([complex((Cm * mpmath.lu_solve(mpmath.mpc(0, x) * mpmath.eye(n) - Am,
                                                       Bm))[0] + D[0, 0]) for x in w])


@pytest.mark.parametrize("params", [P, dataclasses.replace(P, KposMIL=5e5, Kinner=1.0),
                                    dataclasses.replace(P, ginner="gain", inner_sign=-1)])
def test_modal_response_is_as_accurate_as_the_lu_solve(params, compiled):
    # Against 40 digits at 12 frequencies over each grid and the 4 where the two routes
    # differ most: the modal form is within 10x of the LU solve's own error, or within 1e-9
    # (the low-frequency pole-zero pairs make L itself ill-conditioned to about 1e-8 for both).
    for config in configs.CONFIGS:
        for cut in configs.cuts_for(config, linear=False):
            A, B, C, D = _loopmatrices.open_loop_matrices(params, config, cut, with_gain=True)
            loop = _modal.ModalLoops([(A, B, C, D)], compiled)
            w = stability._grid(loop.poles[0])
            ours = loop.response(w, np.zeros(w.size, int))
            lu = stability.frequency_response(control.ss(A, B, C, D), w)
            gap = np.abs(ours - lu) / np.abs(lu)
            idx = np.unique(np.r_[np.linspace(0, w.size - 1, 12).astype(int),
                                  np.argsort(gap)[-4:]])
            exact = _exact(A, B, C, D, w[idx])
            err_ours = np.abs(ours[idx] - exact) / np.abs(exact)
            err_lu = np.abs(lu[idx] - exact) / np.abs(exact)
            assert np.all(err_ours <= np.maximum(10 * err_lu, 1e-9)), (config, cut)


def test_deflated_form_where_the_partial_fractions_cancel(compiled):
    # 1/(s + 1)^5 is 1e-20 at ω = 1e4 while its residues are O(1): the plain partial-fraction
    # sum is lost in rounding there, the structural deflation (m = 4) is not.
    A = np.diag([-1.0, -2.0, -3.0, -4.0, -5.0]) + np.diag(np.ones(4), 1)
    B = np.zeros((5, 1))
    B[-1] = 1.0
    C = np.zeros((1, 5))
    C[0, 0] = 1.0
    loop = _modal.ModalLoops([(A, B, C, np.zeros((1, 1)))], compiled)
    assert loop.m.tolist() == [4]
    w = np.array([0.1, 3.0, 1e2, 1e4, 1e6])
    s = 1j * w
    exact = 1 / ((s + 1) * (s + 2) * (s + 3) * (s + 4) * (s + 5))
    np.testing.assert_allclose(loop.response(w, np.zeros(5, int)), exact, rtol=1e-12)


def test_cancelling_sum_falls_back_to_lu_solves(compiled):
    # s/((s + 1)(s + 2)) near s = 0: the residues' terms are O(1), the sum O(ω)
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B, C, D = np.array([[0.0], [1.0]]), np.array([[0.0, 1.0]]), np.zeros((1, 1))
    loop = _modal.ModalLoops([(A, B, C, D)], compiled)
    w = np.array([1e-9, 1e-6, 1.0])
    s = 1j * w
    np.testing.assert_allclose(loop.response(w, np.zeros(3, int)), s / ((s + 1) * (s + 2)),
                               rtol=1e-12)
    h, dh, d2h = loop.derivatives(w, np.zeros(3, int))
    # d/dω of s/((s + 1)(s + 2)) = j (2 - s²)/((s + 1)(s + 2))²
    np.testing.assert_allclose(dh, 1j * (2 - s * s) / ((s + 1) * (s + 2)) ** 2, rtol=1e-9)


def test_defective_matrix_is_evaluated_by_lu_solves(compiled):
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])  # a Jordan block: 1/(s + 1)² from B = e2, C = e1
    loop = _modal.ModalLoops([(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]),
                               np.zeros((1, 1)))], compiled)
    assert loop.condition[0] == math.inf
    w = np.array([0.5, 2.0])
    np.testing.assert_allclose(loop.response(w, np.zeros(2, int)), 1 / (1j * w + 1) ** 2,
                               rtol=1e-14)
    h, dh, d2h = loop.derivatives(w, np.zeros(2, int))
    s = 1j * w
    np.testing.assert_allclose(dh, -2j / (s + 1) ** 3, rtol=1e-12)
    np.testing.assert_allclose(d2h, -6 / (s + 1) ** 4, rtol=1e-12)


def test_zero_loop_without_a_modal_form_is_zero(compiled):
    # a loop identically zero (C = 0) on a defective A: no modal form (κ = inf) and zero
    # sums; the response is the LU solve's 0, without a warning (filterwarnings = error)
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    loop = _modal.ModalLoops([(A, np.array([[0.0], [1.0]]), np.zeros((1, 2)),
                               np.zeros((1, 1)))], compiled)
    assert loop.condition[0] == math.inf
    w = np.array([0.5, 2.0])
    assert np.all(loop.response(w, np.zeros(2, int)) == 0)


def test_real_poles_are_held_as_complex(compiled):
    # numpy's eig returns real arrays when every pole is real; the LU fallback of a loop
    # may put complex poles beside them
    A = np.diag([-1.0, -2.0])
    loop = _modal.ModalLoops([(A, np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))],
                             compiled)
    assert loop.poles.dtype == complex
    s = 1j * np.array([0.3, 3.0])
    np.testing.assert_allclose(loop.response(s.imag, np.zeros(2, int)),
                               1 / (s + 1) + 1 / (s + 2), rtol=1e-14)


def test_derivatives_match_finite_differences(compiled):
    A, B, C, D = _loopmatrices.open_loop_matrices(P, "mil", "position", with_gain=True)
    loop = _modal.ModalLoops([(A, B, C, D)], compiled)
    for w0 in (3.0, 180.0, 4e4):  # below and above the switch to the deflated form
        h = 1e-5 * w0
        w = np.array([w0 - h, w0, w0 + h])
        L = loop.response(w, np.zeros(3, int))
        _, dL, d2L = loop.derivatives(np.array([w0]), np.zeros(1, int))
        # central differences: truncation O(h²) relative, rounding eps/h
        assert abs(dL[0] - (L[2] - L[0]) / (2 * h)) <= 1e-6 * abs(dL[0])
        assert abs(d2L[0] - (L[2] - 2 * L[1] + L[0]) / h ** 2) <= 1e-3 * abs(d2L[0])


# ------------------------------------------------------------------ margins: previous route
def _previous_margins(L):
    """The margins as the package computed them before the modal form: the stacked LU
    response on the same grid, Brent's method on each crossing, scipy's bounded
    minimisation for the stability margin."""
    w = stability._grid(np.linalg.eigvals(L.A))
    h = stability.frequency_response(L, w)

    def f(x):
        return complex(stability.frequency_response(L, np.array([x]))[0])

    with np.errstate(divide="ignore"):
        mag = np.log(np.abs(h))
    gc = [brentq(lambda x: np.log(abs(f(x))), w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-15)
          for i in np.nonzero(np.sign(mag[:-1]) * np.sign(mag[1:]) < 0)[0]]
    im = h.imag
    pc = [brentq(lambda x: f(x).imag, w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-15)
          for i in np.nonzero((np.sign(im[:-1]) * np.sign(im[1:]) < 0) & (h.real[:-1] < 0)
                              & (h.real[1:] < 0))[0]]
    if h[0].real < 0 and abs(h[0].imag) < 1e-6 * abs(h[0]) and \
            abs(h[200] - h[0]) < 1e-3 * abs(h[0]):
        pc = [0.0, *pc]
    k = int(np.argmin(np.abs(1 + h)))
    a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    res = minimize_scalar(lambda x: abs(1 + f(x)), bounds=(a, b), method="bounded",
                          options={"xatol": 1e-12 * a})
    sm = min(res.fun, abs(1 + h[k]))
    gms = [1 / abs(f(x)) if x > 0 else 1 / abs(h[0]) for x in pc]
    pms = [(np.degrees(np.angle(f(x))) + 360.0) % 360.0 - 180.0 for x in gc]
    gm = gms[int(np.argmin(np.abs(np.log(gms))))] if gms else math.inf
    pm = pms[int(np.argmin(np.abs(pms)))] if pms else math.inf
    return {"gm": gm, "pm_deg": pm, "sm": sm, "n_gc": len(gc), "n_pc": len(pc)}


def _rel(a, b):
    return 0.0 if a == b else abs(a - b) / abs(b)


def test_margins_equal_the_previous_route_on_a_grid(compiled):
    # A study's rows before and after: the same verdicts, the same crossings, the margins
    # within 1e-9 relative (both routes converge to machine precision on the same function;
    # their evaluations of L differ by its conditioning, at most about 1e-8 at the lowest
    # frequencies of the MIL loops; measured worst 1e-10 on a 10 x 10 grid).
    grid = [("mil", dataclasses.replace(P, KposMIL=kp, Kinner=ki))
            for kp in np.linspace(1e4, 5e5, 5) for ki in np.linspace(0.0, 3.0, 5)]
    grid += [("conventional", dataclasses.replace(P, KposConv=kc, B=b))
             for kc in np.geomspace(1e3, 1e6, 4) for b in (500.0, 2000.0, 8000.0)]
    for config, p in grid:
        table = stability.cut_margins(p, config, configs.cuts_for(config, linear=False),
                                      compiled=compiled)
        poles = np.linalg.eigvals(loops.closed_loop(p, config).A)
        assert {m.verdict for m in table} == {stability.verdict(poles).verdict}
        for m in table:
            old = _previous_margins(loops.open_loop_with_gain(p, config, m.cut))
            assert (len(m.crossings.omega_gc), len(m.crossings.omega_pc)) == (
                old["n_gc"], old["n_pc"]), (config, m.cut)
            for name in ("gm", "pm_deg", "sm"):
                assert _rel(getattr(m, name), old[name]) <= 1e-9, (config, m.cut, name)


def test_cut_margins_are_the_margins_of_each_cut():
    table = stability.cut_margins(P, "conventional", ("backlash", "speed"))
    assert [m.cut for m in table] == ["backlash", "speed"]
    assert table == (stability.margins(P, "conventional", "backlash"),
                     stability.margins(P, "conventional", "speed"))
    with pytest.raises(ValueError, match="cut must be one of"):
        stability.cut_margins(P, "conventional", ("inner",))


_DIP = dataclasses.replace(P, KposMIL=282222.22222222225, Kinner=4 / 3)


@pytest.fixture(scope="module")
def dip_minimum():
    """The smallest |1 + L| of the dip below, on 200001 points of python-control's L."""
    L = loops.open_loop_with_gain(_DIP, "mil", "friction")
    return float(np.min(np.abs(1 + L(1j * np.linspace(162.9, 164.9, 200001)))))


def test_stability_margin_finds_a_dip_narrower_than_the_grid(compiled, dip_minimum):
    # A lightly damped open-loop resonance at 163.4 rad/s (damping 7e-2 1/s) leaves a dip of
    # |1 + L| between two grid points: the dense sample finds it (the grid alone: 0.964).
    [m] = stability.cut_margins(_DIP, "mil", ("friction",), compiled=compiled)
    assert m.sm == pytest.approx(dip_minimum, rel=1e-6)
    assert m.sm < 0.75


def test_remembered_loops_are_new_reductions_bit_for_bit():
    # A loop found again by its matrices (ModalLoops.of after remember) carries the arrays
    # of a reduction of that loop alone: no result depends on what was reduced before.
    fields = ("poles", "residues", "deflated", "m", "switch", "condition", "norm", "d")
    for config in configs.CONFIGS:
        for p in (P, dataclasses.replace(P, KposMIL=3e5, Kinner=0.7)):
            cuts = configs.cuts_for(config, linear=False)
            systems = _loopmatrices.cut_matrices(p, config, cuts, with_gain=True)
            by_order = {}
            for s in systems:
                by_order.setdefault(s[0].shape[0], []).append(s)
            for members in by_order.values():
                _modal.ModalLoops(members).remember()
                for s in members:
                    found, alone = _modal.ModalLoops.of(s), _modal.ModalLoops([s])
                    for name in fields:
                        assert np.array_equal(getattr(found, name), getattr(alone, name)), \
                            (config, name)
                    w = stability._grid(alone.poles[0])
                    assert np.array_equal(found.response(w, np.zeros(w.size, int)),
                                          alone.response(w, np.zeros(w.size, int)))


def test_slope_at_is_the_vectorised_derivative():
    # one frequency in scalar arithmetic against the arrays' evaluation, on both forms
    # (below and above the switch) and where the LU solve takes over (near s = 0 of
    # s/((s + 1)(s + 2)), test_cancelling_sum_falls_back_to_lu_solves); rounding apart
    A, B, C, D = _loopmatrices.open_loop_matrices(P, "mil", "position", with_gain=True)
    loop = _modal.ModalLoops([(A, B, C, D)])
    for w0 in (3.0, 180.0, 4e4):
        h, dh, _ = loop.derivatives(np.array([w0]), np.zeros(1, int))
        L, dL = loop.slope_at(w0)
        assert abs(L - h[0]) <= 1e-13 * abs(h[0]) and abs(dL - dh[0]) <= 1e-12 * abs(dh[0])
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    small = _modal.ModalLoops([(A, np.array([[0.0], [1.0]]), np.array([[0.0, 1.0]]),
                                np.zeros((1, 1)))])
    s = 1e-9j
    L, dL = small.slope_at(1e-9)
    assert abs(L - s / ((s + 1) * (s + 2))) <= 1e-12 * abs(L)
    assert abs(dL - 1j * (2 - s * s) / ((s + 1) * (s + 2)) ** 2) <= 1e-9 * abs(dL)


def test_compiled_route_agrees_with_the_numpy_route():
    # The numba kernels against the numpy array expressions, each evaluated independently,
    # on every loop cut of 3 configurations at 16 parameter sets (random, the Table values,
    # the variants; with Ginner = Kinner = 0 the inner cut's loop is identically zero, where
    # the kernels divide by L = 0 as numpy does): the same crossings, the margins to the
    # rounding of the sums.
    for seed in (None, 1, 2, 4):
        for variant in ({}, {"ginner": "gain", "inner_sign": -1}, {"compliance": "chambers"},
                        {"ginner": "gain", "inner_sign": -1, "Kinner": 0.0}):
            p = _params(seed, variant)
            for config in configs.CONFIGS:
                cuts = configs.cuts_for(config, linear=False)
                ref = stability.cut_margins(p, config, cuts)
                ours = stability.cut_margins(p, config, cuts, compiled=True)
                for a, b in zip(ref, ours, strict=True):
                    assert a.verdict == b.verdict
                    assert (len(a.crossings.omega_gc), len(a.crossings.omega_pc)) == (
                        len(b.crossings.omega_gc), len(b.crossings.omega_pc)), (config, a.cut)
                    for name in ("gm", "pm_deg", "sm", "omega_pc", "omega_gc", "omega_sm"):
                        x, y = getattr(a, name), getattr(b, name)
                        assert (math.isnan(x) and math.isnan(y)) or _rel(y, x) <= 1e-11, \
                            (seed, config, a.cut, name, x, y)


def test_compiled_lu_solves_are_numpys():
    # the kernel's solves (LAPACK's gesv through numba) against numpy's, on the MIL speed
    # cut from 1e-6 rad/s (jωI - A nearly singular: its pole at the origin) to 1e6 rad/s
    A, B, C, D = _loopmatrices.open_loop_matrices(P, "mil", "speed", with_gain=True)
    w = np.geomspace(1e-6, 1e6, 41)
    ours = _modal._Resolvent(A, B, C, D, compiled=True).derivatives(w)
    ref = _modal._Resolvent(A, B, C, D).derivatives(w)
    for x, y in zip(ours, ref, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-11, atol=0)


def test_compiled_route_agrees_on_random_parameters():
    # 60 random parameter sets (6 fields each scaled by 0.1-10, some Ginner = gain, some
    # gains 0) on every cut of the three configurations: the same verdicts and crossings as
    # the numpy route, the margins within 1e-8 (the accuracy of L on the ill-conditioned
    # ones, as between the numpy route and the LU grid: test_margins_equal_the_previous_route)
    rng = np.random.default_rng(7)
    for _ in range(60):
        kw = {n: getattr(P, n) * rng.uniform(0.1, 10.0)
              for n in rng.choice(NAMES, 6, replace=False)}
        if rng.random() < 0.3:
            kw.update({"ginner": "gain", "inner_sign": int(rng.choice([-1, 1]))})
        if rng.random() < 0.15:
            kw[str(rng.choice(["Kinner", "Kp", "KB", "KI"]))] = 0.0
        p = dataclasses.replace(P, **kw)
        for config in configs.CONFIGS:
            cuts = configs.cuts_for(config, linear=False)
            for a, b in zip(stability.cut_margins(p, config, cuts),
                            stability.cut_margins(p, config, cuts, compiled=True), strict=True):
                assert a.verdict == b.verdict
                assert (len(a.crossings.omega_gc), len(a.crossings.omega_pc)) == (
                    len(b.crossings.omega_gc), len(b.crossings.omega_pc)), (kw, config, a.cut)
                for name in ("gm", "pm_deg", "sm"):
                    x, y = getattr(a, name), getattr(b, name)
                    assert (math.isnan(x) and math.isnan(y)) or _rel(y, x) <= 1e-8, \
                        (kw, config, a.cut, name, x, y)
