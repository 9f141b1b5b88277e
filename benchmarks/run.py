"""Benchmark of eha_lti against the route a competent user would write, and the floor.

Run on demand, never from the test suite::

    python benchmarks/run.py            # full run (about 6 minutes on the 2-core machine)
    python benchmarks/run.py --quick    # fewer repetitions, small grids (under 5 minutes)
    python benchmarks/run.py --cases 7,8 --quick

Every case runs both sides in the same process on the same inputs and checks that they give
the same answer.  Each row leads with the route a competent user would write for the same
job (vectorised numpy for the describing function, one ``frequency_response`` and an outer
product for the sweep, scipy's ``solve_ivp`` (DOP853) on the package's own right-hand side
for the simulation, a python-control user's study point), and shows the arithmetic floor
where one can be written (the same numbers computed by the few numpy calls they need, with
nothing else).  Routes a user would not write (a Python loop of ``describing_function``,
``nlsys``) are "info" rows: they are what earlier targets were met against.  Exact orbits
(case 10), harmonic balance (11) and robustness (12) are the rows of
``periodic_bench.py``, ``hb_bench.py`` and ``robust_bench.py`` (their tables go to the
notes).

Timing: ``time.perf_counter``; the garbage collector is collected once before the
repetitions of a route and disabled while they run; eha_lti routes get one untimed warm-up
(numba cache load, first-touch allocations).  The table gives medians, and the ratio of the
minima beside it (the machine is shared: preemption inflates the medians of short calls
more than those of long ones).  The environment is left as it is.  Prints the table and
writes it, with the machine, the versions and the notes, to ``benchmarks/results.md`` (a
full run only); the scaling plot goes to ``benchmarks/scaling.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import gc
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _prototypes as proto  # noqa: E402
import control  # noqa: E402
import numba  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from eha_lti import EHAParameters, _blockalgebra, _loopmatrices, _points  # noqa: E402
from eha_lti import _kernel as kern  # noqa: E402
from eha_lti.describing import PlayOperator, backlash_df, numerical_df  # noqa: E402
from eha_lti.limit_cycles import (  # noqa: E402
    backlash_df_callable,
    find_limit_cycles,
    sweep_response,
)
from eha_lti.loops import open_loop  # noqa: E402
from eha_lti.model import Nonlinearities, initial_state, kernel_arrays  # noqa: E402
from eha_lti.simulate import nonlinear_iosystem, simulate  # noqa: E402

CASES = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "10", "11", "12")


# ----------------------------------------------------------------------------- timing
@dataclass
class Timing:
    times: list[float]

    @property
    def median(self) -> float:
        return statistics.median(self.times)

    @property
    def min(self) -> float:
        return min(self.times)

    @property
    def n(self) -> int:
        return len(self.times)


def bench(fn, repeat: int, warmup: int = 1, arg=None):
    """Timings of ``repeat`` calls of ``fn()`` (or ``fn(arg(i))``, fresh inputs per call),
    gc off throughout; and the last result."""
    out = None
    for i in range(warmup):
        out = fn() if arg is None else fn(arg(-1 - i))
    times = []
    gc.collect()
    gc.disable()
    try:
        for i in range(repeat):
            x = None if arg is None else arg(i)
            t0 = time.perf_counter()
            out = fn() if arg is None else fn(x)
            times.append(time.perf_counter() - t0)
    finally:
        gc.enable()
    return Timing(times), out


def bench_paired(fa, fb, repeat: int, arg_a, arg_b, warmup: int = 1):
    """:func:`bench` of ``fa`` and ``fb`` in turn, call by call (A B A B ...), so that a
    drift of the machine's speed moves both alike; their timings and last results."""
    out_a = out_b = None
    for i in range(warmup):
        out_a, out_b = fa(arg_a(-1 - i)), fb(arg_b(-1 - i))
    ta, tb = [], []
    gc.collect()
    gc.disable()
    try:
        for i in range(repeat):
            x, y = arg_a(i), arg_b(i)
            t0 = time.perf_counter()
            out_a = fa(x)
            t1 = time.perf_counter()
            out_b = fb(y)
            t2 = time.perf_counter()
            ta.append(t1 - t0)
            tb.append(t2 - t1)
    finally:
        gc.enable()
    return Timing(ta), Timing(tb), out_a, out_b


@dataclass
class Row:
    """One line of the table: eha_lti against the competent route (and the floor)."""

    case: str
    ours: Timing | None
    alt: Timing | None
    target: str = ""
    met: bool | None = None
    same: str = "-"
    floor: Timing | None = None
    notes: list[str] = field(default_factory=list)
    info: bool = False

    @property
    def ratio(self) -> float | None:
        return self.alt.median / self.ours.median if self.ours and self.alt else None

    @property
    def ratio_min(self) -> float | None:
        return self.alt.min / self.ours.min if self.ours and self.alt else None

    @property
    def over_floor(self) -> float | None:
        return self.ours.median / self.floor.median if self.ours and self.floor else None

    @property
    def over_floor_min(self) -> float | None:
        return self.ours.min / self.floor.min if self.ours and self.floor else None

    def cells(self) -> list[str]:
        tgt = "info" if self.info else (
            f"{self.target} {'met' if self.met else 'MISSED'}" if self.met is not None
            else self.target)
        return [self.case, _fmt_s(self.ours), _fmt_s(self.alt), _fmt_x(self.ratio),
                _fmt_x(self.ratio_min), _fmt_s(self.floor), _fmt_x(self.over_floor),
                _fmt_x(self.over_floor_min), tgt, self.same]


def _fmt_s(t: Timing | None) -> str:
    return "-" if t is None else f"{t.median:.3g}"


def _fmt_x(r: float | None) -> str:
    return "-" if r is None else f"{r:.3g}x"


def log(msg: str = "") -> None:
    print(msg, flush=True)


def rel_max(a, b) -> float:
    """max |a - b| / |b| over the entries with b != 0."""
    a, b = np.asarray(a), np.asarray(b)
    m = b != 0
    return float(np.max(np.abs(a[m] - b[m]) / np.abs(b[m])))


P0 = EHAParameters()
B = P0.b  # backlash half-width [rad]; python-control takes the total width 2b


# ----------------------------------------------------------------------------- 1-3
def _numpy_backlash_df(A: np.ndarray, b: float) -> np.ndarray:
    """Eq. (4) of [1] and its imaginary part as a user writes them in plain numpy: the
    closed form of Slotine & Li §5.3 (0 in the dead zone A <= b)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.clip(2 * b / A - 1.0, -1.0, 1.0)
        re = (np.pi / 2 - np.arcsin(u) - u * np.sqrt(1 - u * u)) / np.pi
        im = 4 * b / (np.pi * A) * (b / A - 1.0)
    return np.where(A > b, re + 1j * im, 0.0)


def case1(rows: list[Row], q: dict) -> None:
    log("case 1: backlash DF on 1e6 amplitudes")
    A = B * np.geomspace(0.5, 1e4, 10**6)  # 7 % of them in the dead zone A <= b
    t_ours, N = bench(lambda: backlash_df(A, B), repeat=q["fast"])
    t_np, Nn = bench(lambda: _numpy_backlash_df(A, B), repeat=q["fast"])
    live = np.abs(N) > 0
    far = A > 1.01 * B
    r = rel_max(Nn[far], N[far])
    rows.append(Row("1 backlash_df, 1e6 amplitudes, vs plain numpy (Eq. 4)", t_ours, t_np,
                    ">=0.8x (numpy's speed)", t_np.median / t_ours.median >= 0.8,
                    f"yes ({r:.0e} for A >= 1.01b)",
                    notes=[f"1: the numpy route is Eq. (4) and its imaginary part written "
                           f"directly (arcsin, sqrt; {t_np.n} runs): the floor for the "
                           f"formula.  It loses accuracy next to the dead zone (where "
                           f"arcsin(2b/A - 1) cancels): max relative difference "
                           f"{rel_max(Nn[live], N[live]):.1e} over A > b, {r:.1e} for "
                           f"A >= 1.01 b."]))
    F = control.friction_backlash_nonlinearity(2 * B)
    t_pc, Nc = bench(lambda: control.describing_function(F, A), repeat=q["slow"], warmup=0)
    rc = rel_max(Nc[far], N[far])
    rows.append(Row("1b info: vs control.describing_function", t_ours, t_pc, "", None,
                    f"yes ({rc:.0e})", info=True,
                    notes=["1b: python-control's describing_function on the same amplitudes "
                           f"({t_pc.n} run(s)); the earlier '>= 50x' target was met against "
                           "it."]))


def case2(rows: list[Row], q: dict) -> None:
    log("case 2: numerical DF of the play operator, 1000 amplitudes")
    A = B * np.geomspace(1.001, 1e3, 1000)
    exact = backlash_df(A, B)
    t_ours, N = bench(lambda: numerical_df(PlayOperator(B), A), repeat=q["fast"])

    def alt():
        F = control.friction_backlash_nonlinearity(2 * B)  # fresh state every call
        return control.describing_function(F, A, try_method=False)

    t_alt, Nc = bench(alt, repeat=max(2, q["slow"]), warmup=0)
    e_ours = float(np.max(np.abs(N - exact)))
    e_alt = float(np.max(np.abs(Nc - exact)))
    rows.append(Row("2 numerical_df(PlayOperator), 1e3 amplitudes, vs python-control",
                    t_ours, t_alt, ">=100x", t_alt.median / t_ours.median >= 100,
                    f"yes (vs closed form: ours {e_ours:.1e}, python-control {e_alt:.1e})",
                    notes=["2: python-control's describing_function(..., try_method=False) "
                           "is the library route for a numerical DF of a stateful element "
                           f"(num_points 100; ours n_points 256), {t_alt.n} runs."]))


def case3(rows: list[Row], q: dict) -> None:
    log("case 3: N(A)·L(jω) sweep, 200 x 2000")
    L = open_loop(P0, "conventional", "backlash")
    df = backlash_df_callable(B)
    A = B * np.geomspace(1.01, 100.0, 200)
    w = np.logspace(-1, 4, 2000)
    t_ours, H = bench(lambda: sweep_response(L, df, A, w), repeat=q["fast"])
    F = control.friction_backlash_nonlinearity(2 * B)

    def fair():  # one python-control response, one outer product
        return (np.asarray(control.describing_function(F, A))[:, None]
                * control.frequency_response(L, w).complex.ravel()[None, :])

    t_fair, Hf = bench(fair, repeat=q["fast"])
    r = rel_max(Hf, H)
    rows.append(Row("3 sweep_response 200x2000, vs one frequency_response + outer", t_ours,
                    t_fair, ">=5x (restated)", t_fair.median / t_ours.median >= 5,
                    f"yes ({r:.0e})",
                    notes=["3: the competent route is python-control's frequency_response "
                           "once and a numpy outer product with its describing_function "
                           "(ours: L(jω) from the modal form, the DF in blocks).  The earlier "
                           "'>= 20x' was met against a per-amplitude loop (3b)."]))

    def loop():
        return np.array([complex(control.describing_function(F, a)) * L(1j * w) for a in A])

    t_loop, Hl = bench(loop, repeat=1, warmup=0)
    rows.append(Row("3b info: vs a per-amplitude loop", t_ours, t_loop, "", None,
                    f"yes ({rel_max(Hl, H):.0e})", info=True))


# ----------------------------------------------------------------------------- 4
def case4(rows: list[Row], q: dict) -> None:
    log("case 4: limit-cycle search, 1000 x 2000")
    A = B * (1.0 + np.logspace(-3, 2, 1000))  # A > b: python-control needs N != 0
    w = np.logspace(-1, 4, 2000)
    for label, p, cfg in (("conventional, KposConv x6",
                           dataclasses.replace(P0, KposConv=6 * 7.5e4), "conventional"),
                          ("MIL, default", P0, "mil")):
        L = open_loop(p, cfg, "backlash")
        df = backlash_df_callable(B)
        t_ours, cycles = bench(lambda L=L, df=df: find_limit_cycles(L, df, A, w),
                               repeat=q["fast"])
        t_poly, poly = bench(lambda L=L, df=df: find_limit_cycles(L, df, A, w,
                                                                   method="polylines"),
                             repeat=max(3, q["fast"] // 3))
        caught: list = []

        def alt(L=L, caught=caught):
            with warnings.catch_warnings(record=True) as cw:
                warnings.simplefilter("always")
                resp = control.describing_function_response(
                    L, control.friction_backlash_nonlinearity(2 * B), A, omega=w)
            caught[:] = [str(c.message) for c in cw]
            return resp

        t_alt, resp = bench(alt, repeat=q["slow"], warmup=0)
        pcs = [(float(a), float(om)) for a, om in resp.intersections]
        ours = [(c.amplitude, c.omega) for c in cycles]
        worst = max((min(abs(a - x) / x + abs(om - y) / y for x, y in ours) for a, om in pcs),
                    default=0.0) if ours else math.inf
        ok = len(pcs) == len(ours) and worst <= 1e-4
        same_poly = len(poly) == len(cycles) and all(
            abs(c.amplitude - d.amplitude) <= 1e-9 * c.amplitude for c, d in
            zip(cycles, poly, strict=True))
        rows.append(Row(f"4 find_limit_cycles 1e3x2e3, {label}, vs "
                        "describing_function_response", t_ours, t_alt, ">=300x",
                        t_alt.median / t_ours.median >= 300,
                        f"{'yes' if ok else 'no'} (rel {worst:.1e})",
                        notes=[f"4 {label}: ours (amplitude solved per frequency) "
                               + ", ".join(f"A/b = {a / B:.7f}, ω = {om:.6f}" for a, om in ours)
                               + "; python-control " + ", ".join(
                                   f"A/b = {a / B:.7f}, ω = {om:.6f}" for a, om in pcs)
                               + (f" (it warned: {'; '.join(sorted(set(caught)))})"
                                  if caught else "")
                               + f"; the polyline intersection finds the same cycles: "
                                 f"{same_poly}."]))
        rows.append(Row(f"4b info: the polylines route, {label}", t_ours, t_poly, "", None,
                        "yes" if same_poly else "no", info=True))


# ----------------------------------------------------------------------------- 5, 6
SCAN_RTOL = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)


def case5(rows: list[Row], q: dict) -> None:
    log("case 5: one simulated second, full nonlinear actuator")
    for cfg in ("conventional", "mil"):
        t_ours, r = bench(lambda cfg=cfg: simulate(P0, cfg, "step:1e-4", duration=1.0),
                          repeat=q["fast"])
        ref = simulate(P0, cfg, "step:1e-4", duration=1.0, output_dt=1e-4)
        peak = float(np.max(np.abs(ref.x)))
        arrays = kernel_arrays(P0, cfg, Nonlinearities())
        prm, flags = arrays.prm, arrays.flags
        y0 = initial_state(P0, Nonlinearities())
        ix = kern.S_X

        def ivp(rtol, prm=prm, flags=flags, y0=y0, ref=ref):
            return solve_ivp(lambda t, y: kern.rhs_ode(y, 1e-4, prm, flags), (0.0, 1.0), y0,
                             method="DOP853", rtol=rtol, atol=1e-12, t_eval=ref.t)

        scan = []
        for rtol in SCAN_RTOL[:q["scan"]]:
            t_k, sol = bench(lambda rtol=rtol: ivp(rtol), repeat=1, warmup=0)
            scan.append((rtol, t_k, float(np.max(np.abs(sol.y[ix] - ref.x)) / peak)))
        good = [s for s in scan if s[2] <= 1e-4]
        rtol, t_alt, err = good[0] if good else scan[-1]
        if q["slow"] > 1:
            t_alt, sol = bench(lambda rtol=rtol: ivp(rtol), repeat=q["slow"], warmup=0)
        rows.append(Row(f"5 simulate 1 s, {cfg}, vs solve_ivp DOP853 on rhs_ode", t_ours,
                        t_alt, ">=30x (restated)", t_alt.median / t_ours.median >= 30,
                        f"{'yes' if good else 'no'} (x: {err:.1e} of peak)",
                        notes=[f"5 {cfg}: solve_ivp(DOP853) of the package's own right-hand "
                               f"side (_kernel.rhs_ode, the ODE of nonlinear_iosystem), atol "
                               f"1e-12, at the loosest rtol whose x is within 1e-4 of ours' "
                               f"peak: rtol {rtol:g}.  Scan: " + "; ".join(
                                   f"rtol {a:g}: {b.median:.2f} s, {c:.1e}" for a, b, c in scan)
                               + ".  The earlier '>= 50x' was against nlsys (5c)."]))
        rows.append(Row(f"5b abs. wall per simulated s, {cfg}", t_ours, None, "<=0.1 s",
                        t_ours.median <= 0.1))
        if cfg == "mil" or q["slow"] > 1:
            sys_ = nonlinear_iosystem(P0, cfg)
            t_nl, resp = bench(lambda sys_=sys_, y0=y0, ref=ref: control.input_output_response(
                sys_, ref.t, ref.xd, y0, solve_ivp_kwargs={"rtol": 1e-5, "atol": 1e-10}),
                repeat=1, warmup=0)
            e_nl = float(np.max(np.abs(np.asarray(resp.outputs[0]) - ref.x)) / peak)
            rows.append(Row(f"5c info: vs nlsys + input_output_response (RK45, rtol 1e-5), "
                            f"{cfg}", t_ours, t_nl, "", None, f"x: {e_nl:.1e} of peak",
                            info=True))


def case6(q: dict) -> dict:
    log("case 6: scaling")
    L = open_loop(P0, "conventional", "backlash")
    df = backlash_df_callable(B)
    sizes = [(50, 200), (100, 1000), (200, 2500), (400, 2500), (1000, 2000), (1000, 4000)]
    sweep = []
    for na, nw in sizes:
        A = B * np.geomspace(1.01, 100.0, na)
        w = np.logspace(-1, 4, nw)
        t, _ = bench(lambda A=A, w=w: sweep_response(L, df, A, w), repeat=q["fast"])
        sweep.append((na * nw, t.median, t.min))
    sim = []
    for d in (0.25, 0.5, 1.0, 2.0, 4.0):
        t, _ = bench(lambda d=d: simulate(P0, "conventional", "step:1e-4", duration=d),
                     repeat=max(3, q["fast"] // 2))
        sim.append((d, t.median, t.min))

    def slope(pts, col):
        return float(np.polyfit(np.log([p[0] for p in pts]), np.log([p[col] for p in pts]),
                                1)[0])

    return {"sweep": sweep, "sim": sim, "sweep_slope": slope(sweep, 2),
            "sim_slope": slope(sim, 2)}


def plot_scaling(sc: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    for ax, key, xlabel in zip(fig.subplots(1, 2), ("sweep", "sim"),
                               ("grid points (amplitudes x frequencies)",
                                "simulated duration [s]"), strict=True):
        x = np.array([p[0] for p in sc[key]])
        ax.loglog(x, [p[1] for p in sc[key]], "o-", label="median")
        ax.loglog(x, [p[2] for p in sc[key]], "s:", label="minimum")
        ax.loglog(x, sc[key][-1][2] * x / x[-1], "--", color="gray", label="slope 1")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("wall time [s]")
        ax.set_title(f"{key}: log-log slope of the minima {sc[key + '_slope']:.2f}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.savefig(path, dpi=120)


# ----------------------------------------------------------------------------- 7 study points
CUTS = ("speed", "position", "backlash", "inner")


def _fresh(i: int) -> EHAParameters:
    """Parameter sets the package's caches have not seen (a MIL grid, shifted)."""
    return dataclasses.replace(P0, KposMIL=1e4 + 4.9e5 * ((i * 37) % 101) / 101,
                               Kinner=((i * 53) % 97) / 97 + 1e-9 * (i + 10**6))


def _floor_inputs(p: EHAParameters) -> list[tuple]:
    """The closed-form interconnections' inputs of a point (the stacked block matrices and
    connection maps of the closed loop and the four cuts), recorded: not timed."""
    calls: list[tuple] = []
    real = _blockalgebra.close

    def spy(*args):
        calls.append(args)
        return real(*args)

    _blockalgebra.close = spy
    try:
        _loopmatrices.closed_loop_matrices(p, "mil")
        for cut in CUTS:
            _loopmatrices.open_loop_matrices(p, "mil", cut, with_gain=True)
    finally:
        _blockalgebra.close = real
    return calls


def _floor(calls: list[tuple], lc: tuple | None = None) -> None:
    """The arithmetic of a point and nothing else: five closed-form interconnections, the
    closed-loop eigenvalues, per cut an eigendecomposition, its residues, its response on
    the 200-a-decade grid (one division per pole and frequency) and three Newton
    evaluations (L and dL/dω) of six crossings; with ``lc`` = (amplitudes, ω) the
    amplitude search's arithmetic on the backlash cut (the DF on the amplitudes, L on ω,
    the phase inverted by interpolation, the DF at the amplitudes found)."""
    mats = [_blockalgebra.close(*a) for a in calls]
    np.linalg.eigvals(mats[0][0])
    for k, (A, Bm, C, D) in enumerate(mats[1:]):
        lam, V = np.linalg.eig(A)
        r = (C[0] @ V) * np.linalg.solve(V, Bm[:, 0])
        mag = np.abs(lam)
        lo, hi = 1e-4 * mag[mag > 1e-6 * mag.max()].min(), 1e3 * mag.max()
        w = np.logspace(np.log10(lo), np.log10(hi), int(200 * np.log10(hi / lo)) + 1)
        (r[:, None] / (1j * w[None, :] - lam[:, None])).sum(0)
        for _ in range(3):
            qq = 1.0 / (1j * w[:6, None] - lam)
            rq = r * qq
            rq.sum(1), (rq * qq).sum(1)
        if lc is not None and CUTS[k] == "backlash":
            Aa, wa = lc
            N = backlash_df(Aa, B)
            h = (r[:, None] / (1j * wa[None, :] - lam[:, None])).sum(0) + D[0, 0]
            phase = np.angle(-1.0 / h)
            la = np.interp(phase, np.angle(N), np.log(Aa))
            np.log(np.abs(backlash_df(np.exp(la), B)))


def _pc_point(p: EHAParameters, lc: tuple | None = None) -> dict:
    """A python-control user's study point: the loops by control.interconnect on the
    package's named blocks, the poles, stability_margins(returnall=True) per cut; with
    ``lc`` python-control's describing_function_response on the backlash cut."""
    from eha_lti import loops
    from eha_lti.stability import verdict

    with proto.python_control_loops(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = {"verdict": verdict(control.poles(loops.closed_loop(p, "mil"))).verdict}
        for cut in CUTS:
            L = loops.open_loop_with_gain(p, "mil", cut)
            gm, pm, sm, *_ = control.stability_margins(L, returnall=True)
            out[cut] = (np.atleast_1d(gm), np.atleast_1d(pm), float(np.min(sm))
                        if np.size(sm) else math.inf)
        if lc is not None:
            out["lc"] = control.describing_function_response(
                loops.open_loop(p, "mil", "backlash"),
                control.friction_backlash_nonlinearity(2 * p.b), *lc).intersections
    return out


def case7(rows: list[Row], q: dict) -> None:
    log("case 7: a study point (MIL, verdict + margins of 4 cuts), then studies")
    task = _points.PointTask(base=P0, config="mil", names=("KposMIL", "Kinner"), cuts=CUTS,
                             limit_cycles=False, complex_df=True, n_amplitudes=300,
                             n_omega=1500, simulate=None)
    task_lc = dataclasses.replace(task, limit_cycles=True)
    n = q["points"]
    params = [_fresh(i) for i in range(-2, n + 10)]
    values = [(p.KposMIL, p.Kinner) for p in params]
    ins = [_floor_inputs(p) for p in params]
    t_ours, t_floor, row, _ = bench_paired(
        lambda v: _points.evaluate_point(task, 0, v), _floor, n,
        lambda i: values[i + 2], lambda i: ins[i + 2])
    t_pc, pc = bench(_pc_point, repeat=max(3, n // 20), warmup=0, arg=lambda i: params[i + 2])
    # the same answer: every verdict (our route's against python-control's poles)
    same_v = all(_points.evaluate_point(task, 0, values[i])["verdict"]
                 == _pc_point(params[i])["verdict"] for i in range(2, 8))
    gm_ours = [row[f"gm_{c}"] for c in CUTS]
    gm_pc = [pc[c][0] for c in CUTS]
    notes = [f"7: a MIL point of grid_study (evaluate_point: verdict, largest poles, the "
             f"margins of the 4 cuts) on {n} fresh parameter sets (KposMIL x Kinner, new to "
             f"every cache), timed in turn with the floor (ours, floor, ours, ...).  The "
             f"floor: the same arithmetic and nothing else in numpy (_floor: 5 "
             f"closed-form interconnections, the eigenvalues, per cut an eigendecomposition, "
             f"the response on the 200-a-decade grid, 3 Newton evaluations of 6 crossings), "
             f"min {t_floor.min * 1e3:.2f} ms, median {t_floor.median * 1e3:.2f} ms; ours "
             f"(the modal sums, the LU solves where they fail and the Newton iterations by "
             f"the numba kernels of eha_lti._modal_kernel, as in every study) "
             f"min {t_ours.min * 1e3:.2f} ms, median {t_ours.median * 1e3:.2f} ms.",
             f"7: the python-control user's point (control.interconnect of the package's "
             f"blocks, control.poles, control.stability_margins(returnall=True) per cut), "
             f"{t_pc.n} runs: verdicts equal on 6 points: {same_v}; its gain margins at the "
             f"last point " + ", ".join(f"{c} {np.round(g, 4).tolist()}" for c, g in
                                       zip(CUTS, gm_pc, strict=True))
             + " against ours " + ", ".join(f"{g:.4g}" for g in gm_ours)
             + " (its transfer-function route: spurious crossings at ω ≈ 0 on the MIL loops)."]
    rows.append(Row("7 study point, MIL, 4 cuts, vs a python-control user's point", t_ours,
                    t_pc, "<=2x floor", t_ours.median <= 2 * t_floor.median,
                    f"verdicts {'equal' if same_v else 'DIFFER'}", floor=t_floor,
                    notes=notes))
    lc = (P0.b * (1.0 + np.logspace(-8, 4, 300)), np.logspace(-2, 5.5, 1500))
    t_lc, t_floor_lc, row_lc, _ = bench_paired(
        lambda v: _points.evaluate_point(task_lc, 0, v), lambda c: _floor(c, lc), n,
        lambda i: values[i + 2], lambda i: ins[i + 2])
    lc_pc = (P0.b * (1.0 + np.logspace(-3, 4, 300)), np.logspace(-2, 5.5, 1500))
    t_pc_lc, pcl = bench(lambda p: _pc_point(p, lc_pc), repeat=max(2, n // 40), warmup=0,
                         arg=lambda i: params[i + 2])
    rows.append(Row("7b the same with limit cycles (300 x 1500)", t_lc, t_pc_lc, "<=3x floor",
                    t_lc.median <= 3 * t_floor_lc.median,
                    f"{row_lc['lc_count']} cycle(s) at the last point",
                    floor=t_floor_lc,
                    notes=[f"7b: with limit cycles (limit_cycles on the study's 300 x 1500 "
                           f"grids: the amplitude search, the refinement and the cycle's "
                           f"classification); the floor adds the search's arithmetic on the "
                           f"backlash cut.  python-control's describing_function_response "
                           f"(A > b) found {len(pcl['lc'])} intersection(s) at the last point."]))
    t_prev, _ = bench(lambda p: proto.previous_point(p, "mil", CUTS), repeat=max(3, n // 10),
                      warmup=1, arg=lambda i: params[i + 2])
    rows.append(Row("7c info: the previous route (LU grid, Brent's method)", t_ours, t_prev,
                    "", None, "margins within 1e-9 (tests/test_modal.py)", info=True))
    _study_rows(rows, q)


def _study_rows(rows: list[Row], q: dict) -> None:
    from eha_lti.studies import grid_study

    side = q["grid"]
    vary = {"KposMIL": np.linspace(1e4, 5e5, side), "Kinner": np.linspace(0.0, 1.0, side)}
    opts = {"limit_cycles": False, "progress": False}
    grid_study(P0, "mil", {"Kinner": [0.1, 0.2]}, executor="serial", **opts)  # warm-up
    t0 = time.perf_counter()
    serial = grid_study(P0, "mil", vary, executor="serial", **opts)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    pooled = grid_study(P0, "mil", vary, executor=2, **opts)
    t_pool = time.perf_counter() - t0
    rows.append(Row(f"7d grid_study {side}x{side} linear, 2 workers vs serial",
                    Timing([t_pool]), Timing([t_serial]), ">=1.5x",
                    t_serial / t_pool >= 1.5,
                    "yes (bit-identical rows)" if serial == pooled else "no",
                    notes=[f"7d: {side * side} points, serial {t_serial:.1f} s "
                           f"({t_serial / side ** 2 * 1e3:.2f} ms a point), a 2-process "
                           f"spawn pool {t_pool:.1f} s (its start-up included)."]))
    if not q["dask"]:
        return
    from dask.distributed import Client, LocalCluster

    sub = {"KposMIL": vary["KposMIL"][::max(1, side // 40)][:40],
           "Kinner": vary["Kinner"][::max(1, side // 40)][:40]}
    n_pts = len(sub["KposMIL"]) * len(sub["Kinner"])
    t0 = time.perf_counter()
    ref = grid_study(P0, "mil", sub, executor="serial", **opts)
    t_ref = time.perf_counter() - t0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        ex = client.get_executor()
        grid_study(P0, "mil", {"Kinner": [0.1, 0.2]}, executor=ex, **opts)  # imports
        t0 = time.perf_counter()
        dk = grid_study(P0, "mil", sub, executor=ex, **opts)
        t_dask = time.perf_counter() - t0
        chunk = _points.point_seconds(_points.PointTask(
            P0, "mil", ("KposMIL", "Kinner"), CUTS, False, True, 300, 1500, None))
    from eha_lti._executors import chunk_points

    size = chunk_points(n_pts, 2, chunk)
    tasks = math.ceil(n_pts / size)
    eff = t_ref / (2 * t_dask)
    per_task = max(0.0, (2 * t_dask - t_ref) / tasks)
    t_pt = t_ref / n_pts
    big = 10**6
    size_big = chunk_points(big, 100, chunk)
    est = big * t_pt / 100 / max(eff, 1e-3)
    rows.append(Row(f"7e grid_study {n_pts} pts on a Dask LocalCluster (2 processes)",
                    Timing([t_dask]), Timing([t_ref]), "", None,
                    "yes (equal rows)" if dk == ref else "no", info=True,
                    notes=[f"7e: Dask LocalCluster(n_workers=2, threads_per_worker=1, "
                           f"processes=True) through client.get_executor(): {n_pts} points in "
                           f"{tasks} tasks of {size}, {t_dask:.1f} s against {t_ref:.1f} s "
                           f"serially: efficiency {eff:.0%} on 2 workers (the machine's 2 "
                           f"cores are shared), {per_task * 1e3:.0f} ms a task beyond the "
                           f"points.  Estimate for a 1000 x 1000 linear map on 100 cores at "
                           f"this machine's {t_pt * 1e3:.2f} ms a point and this efficiency: "
                           f"{big} x {t_pt * 1e3:.2f} ms / (100 x {eff:.2f}) = {est:.0f} s "
                           f"({math.ceil(big / size_big)} tasks of {size_big})."]))


# ----------------------------------------------------------------------------- 8, 9
def _wall(cmd: list[str], repeat: int) -> Timing:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return Timing(times)


def case8(rows: list[Row], q: dict) -> None:
    log("case 8: CLI start-up")
    py = sys.executable
    env_cmd = [py, "-m", "eha_lti", "margins"]
    t_ctl, t_m, t_sim, t_py, t_np = [], [], [], [], []
    for _ in range(q["cli"]):  # interleaved, so that the load hits both alike
        t_ctl += _wall([py, "-c", "import control"], 1).times
        t_m += _wall(env_cmd, 1).times
        t_sim += _wall([py, "-m", "eha_lti", "simulate", "--duration", "0.01"], 1).times
        t_py += _wall([py, "-c", "pass"], 1).times
        t_np += _wall([py, "-c", "import numpy"], 1).times
    tm, tc = Timing(t_m), Timing(t_ctl)
    rows.append(Row("8 eha-lti margins, vs python -c 'import control'", tm, tc, "<=0.5x",
                    tm.median <= 0.5 * tc.median, "the README's table",
                    floor=Timing(t_np),
                    notes=[f"8: wall times of fresh processes ({tm.n} each, interleaved): "
                           f"`eha-lti margins` (python -m eha_lti margins) min "
                           f"{tm.min:.2f} s, median {tm.median:.2f} s; `python -c 'import "
                           f"control'` {tc.min:.2f} / {tc.median:.2f} s; the floor `python "
                           f"-c 'import numpy'` {min(t_np):.2f} / {statistics.median(t_np):.2f}"
                           f" s, `python -c pass` {min(t_py):.2f} s; `eha-lti simulate "
                           f"--duration 0.01` {min(t_sim):.2f} / {statistics.median(t_sim):.2f}"
                           f" s (numba's cached kernels, no python-control).  margins imports "
                           f"no python-control, scipy, matplotlib, sympy or numba "
                           f"(tests/test_cli.py)."]))


def _peak_rss_mib(code: str) -> float:
    """Peak resident memory [MiB] of a fresh Python process running ``code``: its VmHWM
    (the high-water mark of its own address space; ``getrusage``'s ru_maxrss of a child
    started by vfork/exec also counts the parent's, this process's)."""
    probe = code + ("\nimport sys\nprint(next(int(line.split()[1]) for line in "
                    "open('/proc/self/status') if line.startswith('VmHWM:')), "
                    "file=sys.stderr)\n")
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    return float(res.stderr.strip().splitlines()[-1]) / 1024


def case9(rows: list[Row], q: dict) -> None:
    log("case 9: memory")
    with tempfile.TemporaryDirectory() as d:
        csv = os.path.join(d, "run.csv")
        cli = ("import runpy, sys\nsys.argv = ['eha-lti', 'simulate', '--duration', '100', "
               f"'--output-dt', '1e-3', '--csv', {csv!r}]\ntry:\n    runpy.run_module("
               "'eha_lti', run_name='__main__')\nexcept SystemExit:\n    pass")
        t0 = time.perf_counter()
        sim_mib = _peak_rss_mib(cli)
        t_sim = time.perf_counter() - t0
        size = os.path.getsize(csv) / 2**20
    base_mib = _peak_rss_mib("import numpy, numba\nfrom eha_lti.simulate import simulate\n"
                             "from eha_lti import EHAParameters\n"
                             "simulate(EHAParameters(), duration=0.01)")
    rows.append(Row("9 eha-lti simulate --duration 100 --output-dt 1e-3 --csv: peak RSS",
                    Timing([t_sim]), None, "<200 MB", sim_mib * 2**20 / 1e6 < 200,
                    f"{sim_mib:.0f} MiB",
                    notes=[f"9: peak RSS of the process {sim_mib:.0f} MiB "
                           f"({sim_mib * 2**20 / 1e6:.0f} MB; a {size:.0f} MiB CSV), of which "
                           f"{base_mib:.0f} MiB is python, numpy, numba and the loaded "
                           f"kernels (a 0.01 s run)."]))
    n = q["rows"]
    code = ("import tracemalloc\nfrom eha_lti import EHAParameters\n"
            "from eha_lti._points import PointTask, Rows, evaluate_point\n"
            "t = PointTask(EHAParameters(), 'mil', ('KposMIL', 'Kinner'), ('speed', "
            "'position', 'backlash', 'inner'), True, True, 300, 1500, None)\n"
            "row = evaluate_point(t, 0, (2.3e5, 0.9))\ntracemalloc.start()\n"
            f"rows = Rows(t.columns(), {n})\n"
            f"for i in range({n}):\n    r = dict(row); r['index'] = i; rows.put(i, r)\n"
            "print(tracemalloc.get_traced_memory()[1], file=__import__('sys').stderr)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    per_row = float(res.stderr.strip().splitlines()[-1]) / n
    study_base = _peak_rss_mib("import numpy, scipy.optimize, control\n"
                               "from eha_lti import studies, limit_cycles")
    est = study_base + 1e6 * per_row / 2**20
    rows.append(Row("9b a 1e6-point study's parent: rows held", None, None, "<500 MB",
                    est * 2**20 / 1e6 < 500, f"{per_row:.0f} B/row",
                    notes=[f"9b: a study's rows are held as columns (_points.Rows): "
                           f"{per_row:.0f} bytes a row with every column (4 cuts, limit "
                           f"cycles; tracemalloc over {n} rows), so a 1e6-point study's parent "
                           f"holds {1e6 * per_row / 2**20:.0f} MiB of rows beside its "
                           f"{study_base:.0f} MiB of imports: {est:.0f} MiB (earlier: about "
                           f"2.3 kB a row as a dict, 2.1 GiB).  The grid's points are made a "
                           f"chunk at a time and 4 tasks a worker are in flight."]))


# ----------------------------------------------------------------------------- 10-12
def case10(rows: list[Row], q: dict) -> None:
    log("case 10: exact periodic orbit (periodic_bench.py)")
    import periodic_bench

    m, lines = periodic_bench.measure(quick=q["slow"] == 1)
    rep = m["reps"]
    rows.append(Row("10 exact MIL orbit, vs simulate 6 s + measure_oscillation",
                    Timing([m["t_orbit"]] * rep), Timing([m["t_sim"]] * rep),
                    "≤ 2 s after JIT", m["t_orbit"] <= 2.0,
                    f"ω {m['omega_sim'] / m['omega'] - 1:+.1e}",
                    notes=["10: benchmarks/periodic_bench.py (medians of "
                           f"{rep} run(s)):", *lines]))
    rows.append(Row("10b exact MIL orbit, vs solve_ivp RK45 (rtol 1e-8) of rhs_ode",
                    Timing([m["t_orbit"]]), Timing([m["t_ivp"]]), "", None,
                    f"ω {m['omega_ivp'] / m['omega'] - 1:+.1e}"))
    rows.append(Row("10c exact stick-slip orbit (every nonlinearity, 0.1 mm step), vs "
                    "simulate 6 s + measure_oscillation",
                    Timing([m["t_full"]] * rep), Timing([m["t_full_sim"]] * rep), "", None,
                    f"ω {m['omega_full_sim'] / m['omega_full'] - 1:+.1e}; the DFs' ω "
                    f"{m['omega_sliding'] / m['omega_full'] - 1:+.1%} (sliding), "
                    f"{m['omega_aware'] / m['omega_full'] - 1:+.1%} (stick-aware)"))


def case11(rows: list[Row], q: dict) -> None:
    log("case 11: harmonic balance (hb_bench.py)")
    import hb_bench

    m, lines = hb_bench.measure(quick=q["slow"] == 1)
    w = m["omega_ref"]
    rows.append(Row(f"11 exact HB at {m['n_hb']} harmonics, vs brute-force RK4 cycle",
                    Timing([m["t_hb"]]), Timing([m["t_sim"]]), "≤ 2 s", m["t_hb"] <= 2.0,
                    f"ω {m['omega_hb'] / w - 1:+.2%} vs the simulation",
                    notes=["11: benchmarks/hb_bench.py (one run each):", *lines]))
    rows.append(Row("11b info: the sampled HB at the same count", Timing([m["t_hb"]]),
                    Timing([m["t_old"]]), "", None, f"ω {m['omega_old'] / w - 1:+.2%}",
                    info=True))


def case12(rows: list[Row], q: dict) -> None:
    log("case 12: robustness table (robust_bench.py)")
    import robust_bench

    m, lines = robust_bench.measure("mil", repeat=q["fast"], points=20000)
    rows.append(Row("12 robustness_table(mil), vs python-control (disk_margins, 2e4 pts)",
                    Timing(m["t_ours"]), Timing(m["t_pc"]), "<=50 ms",
                    statistics.median(m["t_ours"]) <= 0.05, "see notes",
                    notes=["12: benchmarks/robust_bench.py:", *lines]))


# ----------------------------------------------------------------------------- output
HEADER = ["case", "eha_lti [s]", "route [s]", "ratio", "ratio of minima", "floor [s]",
          "x floor", "x floor (minima)", "target", "same answer"]


def table_md(rows: list[Row]) -> str:
    out = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    out += ["| " + " | ".join(r.cells()) + " |" for r in rows]
    return "\n".join(out)


def environment() -> dict[str, str]:
    return {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "machine": f"{len(os.sched_getaffinity(0))} cores, {platform.platform()}",
        "versions": f"python {platform.python_version()}, numpy {np.__version__}, scipy "
                    f"{scipy.__version__}, control {control.__version__}, numba "
                    f"{numba.__version__}",
        "load": " ".join(f"{x:.2f}" for x in os.getloadavg()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="fewer repetitions and smaller grids (under 5 minutes)")
    ap.add_argument("--cases", default=",".join(CASES),
                    help="comma-separated cases (default: all; results.md is written only "
                         "for a full run)")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask row (7e)")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    bad = sorted(set(cases) - set(CASES))
    if bad:
        ap.error(f"--cases: unknown case(s) {bad}; allowed {', '.join(CASES)}")
    q = ({"fast": 5, "slow": 1, "scan": 4, "points": 40, "grid": 20, "cli": 3,
          "rows": 100_000, "dask": not args.no_dask} if args.quick else
         {"fast": 15, "slow": 3, "scan": 5, "points": 200, "grid": 100, "cli": 7,
          "rows": 1_000_000, "dask": not args.no_dask})
    full = set(cases) == set(CASES) and not args.quick
    t_start = time.perf_counter()
    env = environment()
    for k, v in env.items():
        log(f"{k}: {v}")
    simulate(P0, "conventional", "step:1e-4", duration=0.01)  # numba: load/compile once
    rows: list[Row] = []
    sc = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for c in cases:
            if c == "6":
                sc = case6(q)
            else:
                globals()[f"case{c}"](rows, q)
    total = time.perf_counter() - t_start
    load_end = " ".join(f"{x:.2f}" for x in os.getloadavg())
    text = table_md(rows)
    log("")
    log(text)
    log("")
    notes = [n for r in rows for n in r.notes]
    for n in notes:
        log(f"- {n}")
    scaling = [] if sc is None else [
        "sweep_response, min [median] per size: " + ", ".join(
            f"{n:.0e} pts {tm * 1e3:.2f} [{t * 1e3:.2f}] ms" for n, t, tm in sc["sweep"])
        + f"; log-log slope of the minima {sc['sweep_slope']:.2f}.",
        "simulate (conventional, dt 1e-5, every step stored), min [median]: " + ", ".join(
            f"{d:g} s {tm * 1e3:.1f} [{t * 1e3:.1f}] ms" for d, t, tm in sc["sim"])
        + f"; log-log slope of the minima {sc['sim_slope']:.2f}."]
    for s in scaling:
        log(s)
    missed = [r.case for r in rows if not r.info and r.met is False]
    log(f"\nmissed targets: {', '.join(missed) if missed else 'none'}")
    log(f"total run time {total:.0f} s; load average {env['load']} at start, {load_end} at "
        f"the end; peak RSS of this process "
        f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    if not full:
        log("a partial or quick run: results.md and scaling.png left as they were")
        return 0
    if sc is not None:
        plot_scaling(sc, HERE / "scaling.png")
    from eha_lti.io import write_atomic

    md = ["# eha_lti benchmark results", "",
          f"Generated by `python benchmarks/run.py` ({total:.0f} s).  See "
          "`benchmarks/README.md` for the method.", "",
          f"- date: {env['date']}", f"- machine: {env['machine']}",
          f"- versions: {env['versions']}",
          f"- load average (1, 5, 15 min): {env['load']} at start, {load_end} at the end",
          "- ratio = route / eha_lti (medians; of the minima beside it); x floor = eha_lti "
          "/ floor", "", text, "", "## Notes", "", *[f"- {n}" for n in notes], "",
          "## Scaling", "", *[f"- {s}" for s in scaling], "", "![scaling](scaling.png)", "",
          f"Missed targets: {', '.join(missed) if missed else 'none'}.", ""]
    write_atomic(HERE / "results.md", "\n".join(md))
    log(f"wrote {HERE / 'results.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
