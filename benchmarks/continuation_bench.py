"""Limit-cycle branches: cost against the obvious alternative, and the exact branch's checks.

Run on demand (standalone, not part of the test suite)::

    python benchmarks/continuation_bench.py            # about 2 minutes (the exact branch)
    python benchmarks/continuation_bench.py --no-exact # the describing-function rows only

Rows:

* ``DF branch, 200 points``: :func:`eha_lti.continuation.continuation` of the MIL loop's
  describing-function cycle over KposMIL = 1e5 ... 3e5 (``points=200``), every point
  labelled (frozen-root and Loeb criteria, the other roots, the validity check); against
  :func:`eha_lti.limit_cycles.limit_cycles` (the polyline search and its refinement, also
  labelling every cycle) at the branch's own 200 values of KposMIL, measured in the same
  run.  The answers are compared point by point.
* ``DF branch with a fold``: the conventional loop from 6 x KposConv down, through the fold
  where its first cycle appears to the birth at the gain margin; against
  :func:`eha_lti.limit_cycles.smallest_gain_with_limit_cycle` (a scan and bisection of
  grid searches, to 1e-4), which gives the fold's gain alone.
* ``exact branch, 51 points``: the exact MIL orbits with the backlash alone over the same
  range (``points=51``: steps of t at most 1/50), after one untimed orbit (numba's compile
  or cache load); against :func:`eha_lti.periodic.periodic_orbit` from the describing
  function's cycle at 51 evenly spaced gains (what a user would loop, attracting orbits
  only).  Every point's shooting residual; five stable points checked against simulations
  of 40 periods from the orbit's section state at dt = 1e-5 and 5e-6 s (ω from
  :func:`eha_lti.oscillation.measure_oscillation` over the last 30 periods, within 0.1 %);
  three unstable points by one simulated period from their section state.
* ``one-time set-up``: the closed forms (sympy) that the describing-function corrector
  evaluates, built once per process, configuration and reading.

Timer ``time.perf_counter``; one run of each (the rows take seconds); the garbage collector
is disabled while a route runs.  The table is printed, not written.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np  # noqa: E402

from eha_lti import EHAParameters  # noqa: E402
from eha_lti.continuation import continuation  # noqa: E402
from eha_lti.limit_cycles import limit_cycles, smallest_gain_with_limit_cycle  # noqa: E402
from eha_lti.model import STATE_NAMES, Nonlinearities  # noqa: E402
from eha_lti.oscillation import measure_oscillation  # noqa: E402
from eha_lti.simulate import simulate  # noqa: E402

P = EHAParameters()
BACKLASH = Nonlinearities.only("backlash")


def timed(f):
    gc.collect()
    gc.disable()
    try:
        t = time.perf_counter()
        out = f()
        return out, time.perf_counter() - t
    finally:
        gc.enable()


def setup_row() -> tuple[str, float]:
    from eha_lti.continuation import _loop_coefficients  # noqa: PLC0415 - the cache itself

    _, t = timed(lambda: (_loop_coefficients("mil", "backlash", "printed"),
                          _loop_coefficients("conventional", "backlash", "printed")))
    return "one-time set-up (closed forms of the MIL and conventional loops)", t


def df_rows() -> list[tuple[str, str, str, str]]:
    rows = []
    br, t_br = timed(lambda: continuation(P, "mil", "KposMIL", 1e5, 3e5, points=200))
    values = br.values

    def grid():
        return [limit_cycles(dataclasses.replace(P, KposMIL=float(v)), "mil") for v in values]

    cycles, t_grid = timed(grid)
    worst = 0.0
    for pt, cs in zip(br.points, cycles, strict=True):
        c = min(cs, key=lambda c: abs(c.omega - pt.omega))
        worst = max(worst, abs(c.amplitude / pt.amplitude_first_harmonic - 1),
                    abs(c.omega / pt.omega - 1))
        assert c.stability == pt.stability
    rows.append((f"DF branch, {len(br.points)} points, MIL, KposMIL 1e5...3e5",
                 f"{t_br:.3g}", f"{t_grid:.3g} (limit_cycles at the same values)",
                 f"{t_grid / t_br:.3g}x; largest difference {worst:.1e}, labels equal"))
    conv, t_conv = timed(lambda: continuation(P, "conventional", "KposConv", 4.5e5, 2.5e5,
                                              points=100))
    fold = conv.events_of("fold")[0].value / P.KposConv
    sg, t_sg = timed(lambda: smallest_gain_with_limit_cycle(P, "conventional"))
    rows.append((f"DF branch with a fold, {len(conv.points)} points, conventional",
                 f"{t_conv:.3g}", f"{t_sg:.3g} (smallest_gain_with_limit_cycle)",
                 f"{t_sg / t_conv:.3g}x; fold {fold:.6f} x KposConv vs {sg:.6f} "
                 f"({abs(sg / fold - 1):.1e}); birth "
                 f"{conv.events_of('birth')[0].value / P.KposConv:.6f}"))
    return rows


def simulated_omega(pt, dt: float, periods: int = 40) -> float:
    T = 2 * math.pi / pt.omega
    q = dataclasses.replace(P, KposMIL=pt.value)
    dt = T / round(T / dt)
    r = simulate(q, "mil", "step:0.0", duration=periods * T, dt=dt, nonlinearities=BACKLASH,
                 x_init=dict(zip(STATE_NAMES, [pt.extra["state"][n] for n in STATE_NAMES],
                                 strict=True)))
    return measure_oscillation(r, "theta_m", window=(10 * T, periods * T)).omega


def one_period_defect(pt, n_steps: int) -> float:
    """One simulated period from an orbit's section state: how far θm lands from its start,
    relative to θm's half peak-to-peak (an unstable orbit returns too, to the simulation's
    accuracy)."""
    T = 2 * math.pi / pt.omega
    q = dataclasses.replace(P, KposMIL=pt.value)
    r = simulate(q, "mil", "step:0.0", duration=T, dt=T / n_steps, nonlinearities=BACKLASH,
                 x_init={n: pt.extra["state"][n] for n in STATE_NAMES})
    return abs(float(r.theta_m[-1]) - pt.extra["state"]["theta_m"]) / pt.amplitude_half_ptp


def exact_rows() -> list[tuple[str, str, str, str]]:
    from eha_lti.periodic import periodic_orbit

    periodic_orbit(P, "mil", BACKLASH)  # compile / load the kernels: not timed
    br, t = timed(lambda: continuation(P, "mil", "KposMIL", 1e5, 3e5, "exact",
                                       nonlinearities=BACKLASH, points=51))
    res = max(pt.residual for pt in br.points)
    stable = [pt for pt in br.points if pt.stable]
    unstable = [pt for pt in br.points if pt.stable is False]
    picks = [stable[i] for i in np.linspace(0, len(stable) - 1, 5).round().astype(int)]
    checks = []
    for pt in picks:
        w1, w2 = simulated_omega(pt, 1e-5), simulated_omega(pt, 5e-6)
        checks.append((pt.value, pt.omega, w1, w2))
    worst = max(abs(w2 / w - 1) for _, w, _, w2 in checks)
    for v, w, w1, w2 in checks:
        print(f"  exact KposMIL = {v:.6g}: ω = {w:.7g} rad/s; simulated {w1:.7g} (dt 1e-5), "
              f"{w2:.7g} (dt 5e-6): {abs(w1 / w - 1):.1e}, {abs(w2 / w - 1):.1e}")
    # unstable orbits: a simulated period returns to the section state, closer at a finer dt
    mild = sorted(unstable, key=lambda pt: pt.extra["largest_multiplier"])[:3]
    for pt in mild:
        d = [one_period_defect(pt, n) for n in (4000, 16000)]
        print(f"  unstable KposMIL = {pt.value:.6g} (|μ| = {pt.extra['largest_multiplier']:.4g})"
              f": one simulated period returns within {d[0]:.1e} (T/4000), {d[1]:.1e} "
              f"(T/16000) of θm's half range")
    for e in br.events:
        print(f"  {e.kind}: {e.description}")
    print(f"  {br.notes[-1]}")
    # the obvious alternative: periodic_orbit at each of 51 gains, from the DF's cycle
    values = np.linspace(1e5, 3e5, 51)
    orbits, t_alt = timed(lambda: [periodic_orbit(dataclasses.replace(P, KposMIL=v), "mil",
                                                  BACKLASH) for v in values])
    found = sum(o.found for o in orbits)
    modes = len(br.events_of("mode"))
    folds = len(br.events_of("fold"))
    return [(f"exact branch, {len(br.points)} points, MIL, backlash only", f"{t:.3g}",
             f"{t_alt:.3g}",
             f"alternative: periodic_orbit from the DF's cycle at 51 gains ({found} found, "
             f"attracting ones only); largest residual {res:.1e}; {len(stable)} stable, "
             f"{len(unstable)} unstable points; {folds} folds, {modes} mode events; 5 stable "
             f"points vs simulation at dt 5e-6: ω within {worst:.1e}; {br.reason}")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-exact", action="store_true", help="skip the exact branch")
    args = ap.parse_args()
    print(f"{platform.system()} {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; load average {os.getloadavg()[0]:.2f}")
    name, t_setup = setup_row()
    rows = [(name, f"{t_setup:.3g}", "-", "excluded from the rows below")]
    rows += df_rows()
    if not args.no_exact:
        rows += exact_rows()
    print()
    print("| case | eha_lti [s] | alternative [s] | notes |")
    print("| --- | --- | --- | --- |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
