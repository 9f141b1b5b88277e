"""Figures: amplitude-dependent Bode and Nyquist plots, margins versus amplitude.

Every function accepts ``ax=`` (a matplotlib Axes, or a pair for the Bode plot) and returns
the matplotlib objects it drew, following python-control's plotting conventions.  Units
at the edges: magnitude in dB, phase in degrees, frequency in rad/s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .limit_cycles import AmplitudeMargins, LimitCycle

__all__ = ["amplitude_bode", "nyquist_with_locus", "margins_vs_amplitude_plot",
           "sweep_figure", "simulation_figure", "step_figure"]


def _pyplot() -> Any:
    import matplotlib.pyplot as plt

    return plt


def amplitude_bode(omega: np.ndarray, H: np.ndarray, amplitudes_over_b: np.ndarray,
                   ax: Any = None, cmap: str = "viridis") -> dict[str, Any]:
    """Bode family of ``N(θm)·L(jω)``: one curve per amplitude, coloured by θm/b.

    Parameters
    ----------
    omega : array, shape (n_ω,)
        Frequencies [rad/s].
    H : array, shape (n_A, n_ω)
        ``N(A)·L(jω)`` (from :func:`eha_lti.limit_cycles.backlash_sweep`).
    amplitudes_over_b : array, shape (n_A,)
        θm/b of each row (colour scale, logarithmic).
    ax : (Axes, Axes), optional
        Magnitude and phase axes; a new figure when omitted.

    Returns
    -------
    dict
        ``figure``, ``axes`` (mag, phase), ``collections`` (two LineCollections),
        ``colorbar``.

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import backlash_sweep
    >>> from eha_lti.plots import amplitude_bode
    >>> p = EHAParameters()
    >>> A, w, H, _ = backlash_sweep(p, "mil", amplitudes_over_b=[1.5, 3.0, 10.0],
    ...                             omega=np.logspace(0, 3, 200))
    >>> out = amplitude_bode(w, H, A / p.b)
    >>> sorted(out), [type(c).__name__ for c in out["collections"]]
    (['axes', 'collections', 'colorbar', 'figure'], ['LineCollection', 'LineCollection'])
    >>> len(out["collections"][0].get_segments())  # one curve per amplitude
    3
    >>> plt.close(out["figure"])
    """
    plt = _pyplot()
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm

    if ax is None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax_mag, ax_ph = ax
    fig = ax_mag.figure
    r = np.asarray(amplitudes_over_b, float)
    norm = LogNorm(vmin=r.min(), vmax=max(r.max(), r.min() * 1.0001))
    with np.errstate(divide="ignore"):
        mag = 20 * np.log10(np.abs(H))
    phase = np.degrees(np.unwrap(np.angle(H), axis=1))
    segs_m = [np.column_stack([omega, m]) for m in mag]
    segs_p = [np.column_stack([omega, p]) for p in phase]
    lc_m = LineCollection(segs_m, array=r, cmap=cmap, norm=norm, linewidths=1)
    lc_p = LineCollection(segs_p, array=r, cmap=cmap, norm=norm, linewidths=1)
    ax_mag.add_collection(lc_m)
    ax_ph.add_collection(lc_p)
    for a, data in ((ax_mag, mag), (ax_ph, phase)):
        a.set_xscale("log")
        a.set_xlim(omega.min(), omega.max())
        finite = data[np.isfinite(data)]
        a.set_ylim(finite.min() - 5, finite.max() + 5)
        a.grid(True, which="both", alpha=0.3)
    ax_mag.axhline(0, color="k", lw=0.8)
    ax_ph.axhline(-180, color="k", lw=0.8)
    ax_mag.set_ylabel("|N·L| [dB]")
    ax_ph.set_ylabel("∠N·L [deg]")
    ax_ph.set_xlabel("ω [rad/s]")
    cb = fig.colorbar(lc_m, ax=[ax_mag, ax_ph], label="θm / b")
    return {"figure": fig, "axes": (ax_mag, ax_ph), "collections": (lc_m, lc_p), "colorbar": cb}


def nyquist_with_locus(omega: np.ndarray, L_jw: np.ndarray, amplitudes: np.ndarray,
                       N: np.ndarray, cycles: list[LimitCycle] | None = None,
                       b: float | None = None, ax: Any = None, limit: float = 5.0
                       ) -> dict[str, Any]:
    """Nyquist curve of ``L(jω)`` with the ``-1/N(A)`` locus marked in amplitude.

    Parameters
    ----------
    omega, L_jw : arrays
        Frequencies [rad/s] and ``L(jω)`` (positive frequencies; the mirror is drawn too).
    amplitudes, N : arrays
        Amplitudes and ``N(A)`` (entries with ``N = 0`` are skipped).
    cycles : list of LimitCycle, optional
        Predicted limit cycles, marked (filled: stable, open: unstable).
    b : float, optional
        Backlash half-width [rad] for labelling amplitudes as θm/b.
    limit : float
        Half-width of the square view around the origin.

    Returns
    -------
    dict
        ``figure``, ``axes``, ``nyquist`` (Line2D), ``locus`` (PathCollection), ``cycles``.

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import numpy as np
    >>> from eha_lti import EHAParameters, open_loop
    >>> from eha_lti.limit_cycles import backlash_df_callable, limit_cycles
    >>> from eha_lti.loops import frequency_response
    >>> from eha_lti.plots import nyquist_with_locus
    >>> p = EHAParameters()
    >>> w = np.logspace(0, 3, 300)
    >>> A = p.b * (1 + np.logspace(-2, 2, 50))
    >>> L_jw = frequency_response(open_loop(p, "mil", "backlash"), w)
    >>> out = nyquist_with_locus(w, L_jw, A, backlash_df_callable(p.b)(A),
    ...                          limit_cycles(p, "mil"), b=p.b)
    >>> type(out["nyquist"]).__name__, type(out["locus"]).__name__, len(out["cycles"])
    ('Line2D', 'PathCollection', 1)
    >>> out["locus"].get_offsets().shape  # one point of -1/N per amplitude
    (50, 2)
    >>> plt.close(out["figure"])
    """
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 6))
    fig = ax.figure
    (line,) = ax.plot(L_jw.real, L_jw.imag, color="C0", label="L(jω)")
    ax.plot(L_jw.real, -L_jw.imag, color="C0", ls="--", lw=0.8)
    keep = np.abs(N) > 0
    z = -1.0 / N[keep]
    a = amplitudes[keep]
    lab = a / b if b else a
    from matplotlib.colors import LogNorm

    sc = ax.scatter(z.real, z.imag, c=lab, cmap="plasma", s=8, norm=LogNorm(), zorder=3,
                    label="-1/N(A)")
    fig.colorbar(sc, ax=ax, label="θm / b" if b else "A")
    marks = []
    for c in cycles or []:
        zc = -1.0 / c.N
        marks.append(ax.plot(zc.real, zc.imag, "o", ms=9, mfc="C3" if c.stable else "none",
                             mec="C3", zorder=4)[0])
        ax.annotate(f"{'stable' if c.stable else 'unstable'} LC\n"
                    f"θm/b={c.amplitude_over_b:.3g}, ω={c.omega:.3g} rad/s",
                    (zc.real, zc.imag), textcoords="offset points", xytext=(8, 8), fontsize=8)
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-limit, limit)
    ax.set_ylim(-limit, limit)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.legend(loc="upper right", fontsize=8)
    return {"figure": fig, "axes": ax, "nyquist": line, "locus": sc, "cycles": marks}


def margins_vs_amplitude_plot(m: AmplitudeMargins, b: float, ax: Any = None,
                              label: str = "") -> dict[str, Any]:
    """Gain margin [dB] and phase margin [deg] against θm/b.

    Returns
    -------
    dict
        ``figure``, ``axes`` (gm, pm), ``lines``.

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> import numpy as np
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.limit_cycles import backlash_sweep
    >>> from eha_lti.plots import margins_vs_amplitude_plot
    >>> p = EHAParameters()
    >>> m = backlash_sweep(p, "mil", amplitudes_over_b=[1.5, 3.0, 10.0])[3]
    >>> out = margins_vs_amplitude_plot(m, p.b, label="mil")
    >>> [line.get_label() for line in out["lines"]]
    ['mil', 'mil']
    >>> np.round(out["lines"][0].get_xdata(), 9).tolist()  # θm/b
    [1.5, 3.0, 10.0]
    >>> plt.close(out["figure"])
    """
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    ax_gm, ax_pm = ax
    r = m.amplitudes / b
    with np.errstate(divide="ignore"):
        gm_db = 20 * np.log10(m.gm)
    l1 = ax_gm.semilogx(r, np.where(np.isfinite(gm_db), gm_db, np.nan), label=label)[0]
    l2 = ax_pm.semilogx(r, np.where(np.isfinite(m.pm_deg), m.pm_deg, np.nan), label=label)[0]
    ax_gm.axhline(0, color="k", lw=0.8)
    ax_pm.axhline(0, color="k", lw=0.8)
    ax_gm.set_ylabel("GM [dB]")
    ax_pm.set_ylabel("PM [deg]")
    ax_pm.set_xlabel("θm / b")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    return {"figure": ax_gm.figure, "axes": (ax_gm, ax_pm), "lines": (l1, l2)}


def sweep_figure(params: Any, config: str = "conventional", complex_df: bool = True
                 ) -> Any:
    """The ``eha-lti sweep`` figure: Bode family, Nyquist with locus, margins vs amplitude.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.plots import sweep_figure
    >>> fig = sweep_figure(EHAParameters(), "mil")
    >>> type(fig).__name__, len(fig.axes)  # five plots and two colour bars
    ('Figure', 7)
    >>> fig.axes[0].get_title()
    'mil: N(θm)·L(jω), complex DF'
    >>> plt.close(fig)
    """
    plt = _pyplot()
    from .limit_cycles import backlash_df_callable, backlash_sweep, limit_cycles
    from .loops import frequency_response, open_loop

    A, w, H, m = backlash_sweep(params, config, complex_df=complex_df)
    fig = plt.figure(figsize=(14, 9), layout="constrained")
    gs = fig.add_gridspec(2, 2)
    ax_mag = fig.add_subplot(gs[0, 0])
    ax_ph = fig.add_subplot(gs[1, 0], sharex=ax_mag)
    amplitude_bode(w, H, A / params.b, ax=(ax_mag, ax_ph))
    ax_mag.set_title(f"{config}: N(θm)·L(jω), {'complex DF' if complex_df else 'Eq. (4) Gb'}")
    ax_ny = fig.add_subplot(gs[0, 1])
    L = open_loop(params, config, "backlash")
    wn = np.logspace(-1, 4.5, 3000)
    Aloc = params.b * (1 + np.logspace(-3, 3, 400))
    cycles = limit_cycles(params, config, complex_df)
    nyquist_with_locus(wn, frequency_response(L, wn), Aloc,
                       backlash_df_callable(params.b, complex_df)(Aloc), cycles, params.b,
                       ax=ax_ny)
    ax_ny.set_title("Nyquist of L = -θm/θp with -1/N(θm)")
    sub = gs[1, 1].subgridspec(2, 1)
    ax_gm = fig.add_subplot(sub[0])
    ax_pm = fig.add_subplot(sub[1], sharex=ax_gm)
    margins_vs_amplitude_plot(m, params.b, ax=(ax_gm, ax_pm))
    ax_gm.set_title("margins of N(θm)·L versus amplitude")
    return fig


def simulation_figure(results: list[Any], axes: Any = None) -> Any:
    """Position and demand, control input ωd and tracking error of simulation runs.

    The analogue of Figs. 13-14 of the paper for one or several runs (e.g. the conventional
    and the multiple-inner-loop controller on the same demand).

    Parameters
    ----------
    results : list of eha_lti.simulate.SimulationResult
    axes : sequence of three Axes, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.plots import simulation_figure
    >>> from eha_lti.simulate import simulate
    >>> runs = [simulate(EHAParameters(), c, "step:1e-4", duration=0.05)
    ...         for c in ("conventional", "mil")]
    >>> fig = simulation_figure(runs)
    >>> len(fig.axes), [line.get_label() for line in fig.axes[0].get_lines()]
    (3, ['demand xd', 'original controller', 'multiple inner loop'])
    >>> plt.close(fig)
    """
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8), layout="constrained")
    ax_x, ax_w, ax_e = axes
    ax_x.plot(results[0].t, results[0].xd * 1e6, "k--", lw=1, label="demand xd")
    for r in results:
        label = {"conventional": "original controller", "mil": "multiple inner loop"}.get(
            r.config, r.config)
        ax_x.plot(r.t, r.x * 1e6, label=label)
        ax_w.plot(r.t, r.omega_d, label=label)
        ax_e.plot(r.t, (r.xd - r.x) * 1e6, label=label)
    ax_x.set_ylabel("position [µm]")
    ax_w.set_ylabel("control input ωd [rad/s]")
    ax_e.set_ylabel("tracking error [µm]")
    ax_e.set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    return ax_x.figure


def step_figure(params: Any, configs: tuple[str, ...] = ("conventional", "mil"),
                ax: Any = None, t_final: float = 1.0) -> dict[str, Any]:
    """Linear step responses x/xd of the closed loops, annotated with their metrics.

    Unstable loops are drawn over a short horizon; unstable and marginal loops are labelled
    as such, without metrics.

    Returns
    -------
    dict
        ``figure``, ``axes``, ``lines`` and ``metrics`` (config -> StepMetrics or None).

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.plots import step_figure
    >>> out = step_figure(EHAParameters(), ("conventional",), t_final=0.5)
    >>> sorted(out), type(out["metrics"]["conventional"]).__name__
    (['axes', 'figure', 'lines', 'metrics'], 'StepMetrics')
    >>> out["lines"][0].get_label()
    'conventional: rise 78.0 ms, overshoot 0.1 %, ss error 0.0e+00'
    >>> plt.close(out["figure"])
    """
    import control

    from .loops import closed_loop, step_metrics, verdict

    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    lines, metrics = [], {}
    for config in configs:
        cl = closed_loop(params, config)
        v = verdict(np.linalg.eigvals(cl.A))
        t = np.linspace(0.0, t_final, 5001)
        if v.verdict == "stable":
            m = step_metrics(params, config)
            label = (f"{config}: rise {m.rise_time * 1e3:.1f} ms, overshoot {m.overshoot:.1f} %,"
                     f" ss error {m.steady_state_error:.1e}")
        else:
            m = None
            if v.verdict == "unstable":
                t = np.linspace(0.0, min(t_final, 0.05), 2001)
            label = f"{config}: {v.verdict} (max Re p = {v.max_real_pole:.3g} 1/s), no metrics"
        y = control.forced_response(cl["x", "xd"], t, np.ones_like(t)).outputs
        lines.append(ax.plot(t, np.clip(y, -3, 3), label=label)[0])
        metrics[config] = m
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("x / xd (linear, N = 1)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return {"figure": ax.figure, "axes": ax, "lines": lines, "metrics": metrics}
