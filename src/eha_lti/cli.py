"""Command line: ``eha-lti margins | limit-cycle | sweep | simulate | compare``.

``margins`` prints the stability margins of every loop cut; ``limit-cycle`` the limit
cycles the backlash describing function predicts; ``sweep`` writes the amplitude-dependent
Bode/Nyquist/margin figure; ``simulate`` runs the nonlinear actuator; ``compare`` sets the
describing-function prediction beside the simulation.

A thin layer: parse, build an :class:`EHAParameters`, call the library, format with units.
Bad input gives one line on stderr and exit status 2, never a traceback.  matplotlib and
sympy are imported only by the commands that need them, so the CLI starts fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from .parameters import EHAParameters, readings_summary

__all__ = ["main", "build_parameters"]


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse prints usage)
        raise CLIError(message)


def _add_parameter_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("parameters")
    g.add_argument("--params", metavar="FILE.toml", help="TOML file of parameter values")
    g.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="override one parameter (repeatable), e.g. --set b=0.02")
    g.add_argument("--ginner", choices=["printed", "pi", "gain"], help="reading of Eq. (25)")
    g.add_argument("--inner-sign", choices=["+1", "-1", "1"], help="sign of the inner feedback")
    g.add_argument("--compliance", choices=["printed", "chambers"],
                   help="compliance term of Eq. (12)")


def build_parameters(args: argparse.Namespace) -> EHAParameters:
    """Parameters from ``--params``, then ``--set``, then the reading options."""
    params = EHAParameters.from_toml(args.params) if args.params else EHAParameters()
    values: dict[str, Any] = {}
    for item in args.set:
        if "=" not in item:
            raise CLIError(f"--set expects NAME=VALUE; got {item!r}")
        name, value = item.split("=", 1)
        values[name.strip()] = value.strip()
    for opt, name in (("ginner", "ginner"), ("inner_sign", "inner_sign"),
                      ("compliance", "compliance")):
        if getattr(args, opt) is not None:
            values[name] = getattr(args, opt)
    return EHAParameters.from_mapping(values, base=params) if values else params


def _fmt(v: float, spec: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, spec)


def _dump(records: Any) -> str:
    def clean(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: clean(u) for k, u in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(u) for u in v]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    return json.dumps(clean(records), indent=2, allow_nan=False)


# ----------------------------------------------------------------------------- margins
def _cmd_margins(args: argparse.Namespace, params: EHAParameters) -> int:
    from .loops import cuts_for, margins

    configs = [args.config] if args.config else ["conventional", "mil"]
    results = [margins(params, c, cut, N=args.backlash_gain)
               for c in configs for cut in cuts_for(c)]
    if args.json:
        recs = []
        for m in results:
            r = m.as_record()
            recs.append({k: r[k] for k in ("config", "cut", "gm", "gm_db", "omega_pc", "pm_deg",
                                           "omega_gc", "sm", "verdict", "max_real_pole",
                                           "crossings")})
        print(_dump(recs))
        return 0
    print(readings_summary(params))
    print(f"backlash gain N = {args.backlash_gain:g} (1 = no backlash)")
    head = (f"{'config':<13}{'cut':<10}{'GM [-]':>10}{'GM [dB]':>9}{'w_pc [rad/s]':>14}"
            f"{'PM [deg]':>10}{'w_gc [rad/s]':>14}{'SM [-]':>8}  {'verdict':<9}"
            f"{'max Re(p) [1/s]':>16}")
    print(head)
    print("-" * len(head))
    for m in results:
        print(f"{m.config:<13}{m.cut:<10}{_fmt(m.gm):>10}{_fmt(m.gm_db, '.2f'):>9}"
              f"{_fmt(m.omega_pc):>14}{_fmt(m.pm_deg, '.2f'):>10}{_fmt(m.omega_gc):>14}"
              f"{_fmt(m.sm, '.3f'):>8}  {m.verdict:<9}{_fmt(m.max_real_pole, '.4g'):>16}")
    print()
    print("all crossings (GM [-] @ w_pc [rad/s]; PM [deg] @ w_gc [rad/s]):")
    for m in results:
        gms = ", ".join(f"{_fmt(g)} @ {_fmt(w)}" for g, w in
                        zip(m.crossings["gm"], m.crossings["omega_pc"], strict=True)) or "none"
        pms = ", ".join(f"{_fmt(p, '.2f')} @ {_fmt(w)}" for p, w in
                        zip(m.crossings["pm_deg"], m.crossings["omega_gc"], strict=True)) or "none"
        print(f"  {m.config}/{m.cut}: GM {gms}; PM {pms}; "
              f"unstable open-loop poles {m.open_loop_unstable_poles}")
    return 0


# ----------------------------------------------------------------------------- limit-cycle
def _cmd_limit_cycle(args: argparse.Namespace, params: EHAParameters) -> int:
    from .limit_cycles import limit_cycles

    configs = [args.config] if args.config else ["conventional", "mil"]
    cycles = {c: limit_cycles(params, c, complex_df=not args.real_df) for c in configs}
    if args.json:
        keys = ("config", "amplitude", "amplitude_over_b", "omega", "frequency_hz", "N_real",
                "N_imag", "stable")
        print(_dump([{k: lc.as_record()[k] for k in keys} for c in configs for lc in cycles[c]]))
        return 0
    print(readings_summary(params))
    df = "Eq. (4) Gb (real, no phase lag)" if args.real_df else "complex backlash DF (with lag)"
    print(f"describing function: {df}; loop cut at the backlash, L = -θm/θp")
    for c in configs:
        if not cycles[c]:
            print(f"{c}: no limit cycle predicted")
            continue
        for lc in cycles[c]:
            print(f"{c}: {'stable' if lc.stable else 'unstable'} limit cycle: "
                  f"θm = {lc.amplitude:.4g} rad ({lc.amplitude_over_b:.4g} b), "
                  f"piston {lc.piston_amplitude:.3g} m, ω = {lc.omega:.4g} rad/s "
                  f"({lc.frequency_hz:.4g} Hz), N = {lc.N.real:.4f}{lc.N.imag:+.4f}j, "
                  f"|1+NL| = {lc.residual:.1e}, other roots max Re = "
                  f"{lc.other_roots_max_real:.3g} 1/s")
    return 0


# ----------------------------------------------------------------------------- sweep
def _cmd_sweep(args: argparse.Namespace, params: EHAParameters) -> int:
    if not args.plot and not args.csv:
        raise CLIError("sweep needs --plot FILE.png and/or --csv FILE")
    from .limit_cycles import backlash_sweep

    config = args.config or "conventional"
    if args.csv:
        _check_folder(args.csv, "--csv")
    if args.plot:
        _check_folder(args.plot, "--plot")
    A, w, H, m = backlash_sweep(params, config, complex_df=not args.real_df)
    if args.csv:
        from .io import write_atomic

        lines = ["theta_m_rad,theta_m_over_b,gm,gm_db,omega_pc_rad_s,pm_deg,omega_gc_rad_s"]
        for i, a in enumerate(A):
            gm = m.gm[i]
            gm_db = 20 * math.log10(gm) if math.isfinite(gm) and gm > 0 else math.inf
            lines.append(",".join(_fmt(v, ".8g") for v in (
                a, a / params.b, gm, gm_db, m.omega_pc[i], m.pm_deg[i], m.omega_gc[i])))
        write_atomic(args.csv, "\n".join(lines) + "\n")
        print(f"wrote {args.csv}: margins of N(θm)·L for {len(A)} amplitudes")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from .io import write_atomic_with
        from .plots import sweep_figure

        fig = sweep_figure(params, config, complex_df=not args.real_df)
        write_atomic_with(args.plot, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
        print(f"wrote {args.plot}: Bode family, Nyquist with -1/N(θm), margins vs amplitude")
    return 0


def _check_folder(path: str, option: str) -> None:
    from .io import check_folder

    try:
        check_folder(path)
    except ValueError as err:
        raise CLIError(f"{option}: {err}") from None


# ----------------------------------------------------------------------------- simulate
def _cmd_simulate(args: argparse.Namespace, params: EHAParameters) -> int:
    from .simulate import simulate

    for opt in ("plot", "csv"):
        if getattr(args, opt):
            _check_folder(getattr(args, opt), f"--{opt}")
    res = simulate(params, args.config, args.input, duration=args.duration, dt=args.dt)
    summary = res.summary()
    if args.csv:
        from .io import write_atomic_with

        names = ["t", "xd", "x", "xdot", "omega_m", "theta_m", "theta_p", "omega_p", "P1", "P2",
                 "Ic", "Vc", "omega_d"]
        import numpy as np

        data = np.column_stack([getattr(res, n) for n in names])
        write_atomic_with(args.csv, lambda tmp: np.savetxt(tmp, data, delimiter=",",
                                                           header=",".join(names), comments=""))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from .io import write_atomic_with
        from .plots import simulation_figure

        fig = simulation_figure([res])
        write_atomic_with(args.plot, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    if args.json:
        print(_dump(summary))
        return 0
    print(readings_summary(params))
    print(f"{args.config}, demand {args.input}, {args.duration:g} s at dt = {args.dt:g} s "
          f"(backlash, Coulomb TDB with stiction, Chinniah friction, chamber volumes on)")
    print(f"  rms tracking error  {summary['rms_error']:.4g} m")
    print(f"  max tracking error  {summary['max_error']:.4g} m")
    print(f"  control input ωd    {summary['omega_d_min']:.4g} ... {summary['omega_d_max']:.4g}"
          " rad/s")
    if summary["osc_amplitude"] is None:
        print("  θm oscillation      none sustained in the second half of the run")
    else:
        print(f"  θm oscillation      {summary['osc_amplitude']:.4g} rad at "
              f"{summary['osc_omega']:.4g} rad/s (second half of the run)")
    for opt in ("csv", "plot"):
        if getattr(args, opt):
            print(f"wrote {getattr(args, opt)}")
    return 0


# ----------------------------------------------------------------------------- compare
def _cmd_compare(args: argparse.Namespace, params: EHAParameters) -> int:
    from .compare import compare

    rows = compare(params, args.config, duration=args.duration, n_harmonics=args.harmonics)
    print(readings_summary(params))
    print(f"{args.config}: describing function (complex backlash DF) vs simulation with the "
          f"backlash as the only nonlinearity, {args.duration:g} s from rest, θm(0) = b")
    for r in rows:
        m = r.measured
        sim = (f"{m.amplitude:.4g} rad at {m.omega:.4g} rad/s" if m.sustained
               else "no sustained oscillation")
        if r.prediction is None:
            print(f"  prediction: no limit cycle | simulation: {sim}")
            continue
        p, h = r.prediction, r.refined
        print(f"  {'':<26}{'θm amplitude [rad]':>20}{'ω [rad/s]':>12}")
        print(f"  {'describing function':<26}{p.amplitude:>20.4g}{p.omega:>12.4g}  "
              f"({'stable' if p.stable else 'unstable'})")
        if h is not None and h.converged:
            print(f"  {f'harmonic balance ({len(h.harmonics)} odd)':<26}{h.amplitude:>20.4g}"
                  f"{h.omega:>12.4g}")
        print(f"  {'simulation':<26}{(m.amplitude if m.sustained else math.nan):>20.4g}"
              f"{(m.omega if m.sustained else math.nan):>12.4g}")
        if m.sustained:
            print(f"  relative difference, DF: amplitude {r.amplitude_error:+.1%}, "
                  f"ω {r.omega_error:+.1%}; harmonic balance: amplitude "
                  f"{r.refined_amplitude_error:+.1%}, ω {r.refined_omega_error:+.1%}")
        for note in r.notes:
            print(f"  note: {note}")
    return 0


# ----------------------------------------------------------------------------- figures
def _cmd_figures(args: argparse.Namespace, params: EHAParameters) -> int:
    from .figures import write_gallery

    for path in write_gallery(params, args.folder):
        print(f"wrote {path}")
    return 0


# ----------------------------------------------------------------------------- main
def _parser() -> _Parser:
    parser = _Parser(prog="eha-lti", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True

    pm = sub.add_parser("margins", help="stability margins of every loop cut")
    _add_parameter_options(pm)
    pm.add_argument("--config", choices=["speed", "conventional", "mil"])
    pm.add_argument("--backlash-gain", type=float, default=1.0, metavar="N",
                    help="real backlash gain N (1 = no backlash)")
    pm.add_argument("--json", action="store_true", help="print JSON records")
    pm.set_defaults(func=_cmd_margins)

    pl = sub.add_parser("limit-cycle", help="predicted limit cycles of the backlash loop")
    _add_parameter_options(pl)
    pl.add_argument("--config", choices=["speed", "conventional", "mil"])
    pl.add_argument("--real-df", action="store_true",
                    help="use the paper's real Eq. (4) instead of the complex DF")
    pl.add_argument("--json", action="store_true", help="print JSON records")
    pl.set_defaults(func=_cmd_limit_cycle)

    ps = sub.add_parser("sweep", help="amplitude-dependent Bode/Nyquist/margins figure")
    _add_parameter_options(ps)
    ps.add_argument("--config", choices=["speed", "conventional", "mil"])
    ps.add_argument("--real-df", action="store_true", help="use the paper's real Eq. (4)")
    ps.add_argument("--plot", metavar="FILE.png")
    ps.add_argument("--csv", metavar="FILE")
    ps.set_defaults(func=_cmd_sweep)

    pt = sub.add_parser("simulate", help="nonlinear time-domain simulation")
    _add_parameter_options(pt)
    pt.add_argument("--config", choices=["conventional", "mil"], default="conventional")
    pt.add_argument("--input", default="step:1e-4", metavar="SPEC",
                    help="step:AMP | sine:AMP:HZ | square:AMP:HZ (AMP in m)")
    pt.add_argument("--duration", type=float, default=1.0, metavar="S")
    pt.add_argument("--dt", type=float, default=1e-5, metavar="S", help="integration step")
    pt.add_argument("--plot", metavar="FILE.png")
    pt.add_argument("--csv", metavar="FILE")
    pt.add_argument("--json", action="store_true", help="print the summary as JSON")
    pt.set_defaults(func=_cmd_simulate)

    pc = sub.add_parser("compare", help="describing-function prediction vs simulation")
    _add_parameter_options(pc)
    pc.add_argument("--config", choices=["speed", "conventional", "mil"], default="mil")
    pc.add_argument("--duration", type=float, default=6.0, metavar="S")
    pc.add_argument("--harmonics", type=int, default=5, metavar="K",
                    help="odd harmonics in the harmonic-balance refinement")
    pc.set_defaults(func=_cmd_compare)

    pf = sub.add_parser("figures", help="write the README gallery of figures into a folder")
    _add_parameter_options(pf)
    pf.add_argument("folder", metavar="DIR")
    pf.set_defaults(func=_cmd_figures)

    from . import cli_studies  # parameter studies: study, montecarlo

    cli_studies.add_commands(sub, _add_parameter_options)

    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``eha-lti`` and ``python -m eha_lti``; returns the exit status."""
    try:
        parser = _parser()
        args = parser.parse_args(argv)
        params = build_parameters(args)
        return int(args.func(args, params))
    except (CLIError, ValueError) as err:
        print(f"eha-lti: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
