"""``eha-lti continue``: a limit-cycle branch in one parameter (:mod:`eha_lti.continuation`)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

from ..configs import CONFIGS, NONLINEARITY_CUTS
from ..parameters import EHAParameters, parameter_field, readings_summary
from .common import (
    CLIError,
    add_max_time_option,
    add_parameter_options,
    add_progress_option,
    check_outputs,
    check_seconds,
    config_option,
    emit_json,
    fmt,
    positive_int,
)

__all__ = ["add_commands", "parse_orbit_start", "parse_range"]

_SHOWN_ROWS = 12
_METHOD_TEXT = {"df": "describing function", "hb": "harmonic balance",
                "exact": "exact periodic orbits"}


def parse_range(spec: str) -> tuple[str, float, float]:
    """``FIELD=START:STOP`` -> ``(field, start, stop)`` (the field numeric; the range's
    other checks are :func:`eha_lti.continuation.continuation`'s).

    Examples
    --------
    >>> from eha_lti.cli.continuation import parse_range
    >>> parse_range("KposMIL=1e5:3e5")
    ('KposMIL', 100000.0, 300000.0)
    """
    if "=" not in spec:
        raise CLIError(f"--vary expects FIELD=START:STOP; got {spec!r}")
    name, text = (s.strip() for s in spec.split("=", 1))
    f = parameter_field(name, "--vary", numeric=True)
    parts = text.split(":")
    if len(parts) != 2:
        raise CLIError(f"--vary {name}: expected START:STOP [{f.metadata['unit']}]; got "
                       f"{text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise CLIError(f"--vary {name}: START and STOP must be numbers "
                       f"[{f.metadata['unit']}]; got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise CLIError(f"--vary {name}: START and STOP must be finite; got {text!r}")
    return name, start, stop


def parse_orbit_start(spec: str) -> Any:
    """``df``, ``simulation`` or ``NAME=VALUE,...`` (states of
    :data:`eha_lti.model.STATE_NAMES`, the others 0) -> the ``orbit_start`` of
    :func:`eha_lti.continuation.continuation`.

    Examples
    --------
    >>> from eha_lti.cli.continuation import parse_orbit_start
    >>> parse_orbit_start("x=1e-3")
    {'x': 0.001}
    >>> parse_orbit_start("df")
    'df'
    """
    from ..model import STATE_NAMES

    spec = spec.strip()
    if spec in ("df", "simulation"):
        return spec
    out: dict[str, float] = {}
    for part in spec.split(","):
        name, eq, value = (t.strip() for t in part.partition("="))
        if not eq or name not in STATE_NAMES:
            raise CLIError(f"--orbit-start expects df, simulation or NAME=VALUE,... with "
                           f"NAME one of {', '.join(STATE_NAMES)}; got {part.strip()!r}")
        try:
            out[name] = float(value)
        except ValueError:
            raise CLIError(f"--orbit-start {name}: the value must be a number (SI units); got "
                           f"{value!r}") from None
        if not math.isfinite(out[name]):
            raise CLIError(f"--orbit-start {name}: the value must be finite; got {value!r}")
    return out


class _Progress:
    """The estimate after the first step, the refusal of a run estimated to exceed
    ``--max-time``, and (unless ``quiet``) progress lines on stderr for a run estimated to
    take more than 5 s."""

    def __init__(self, expected: int, max_time: float, quiet: bool):
        self.expected, self.max_time, self.quiet = expected, max_time, quiet
        self.times: list[float] = []
        self.start = time.perf_counter()
        self.last = self.start
        self.long = False

    def __call__(self, n: int, value: float) -> None:
        now = time.perf_counter()
        self.times.append(now)
        if len(self.times) == 2:
            per_point = self.times[1] - self.times[0]
            estimate = per_point * max(self.expected - 2, 0)
            check_seconds(estimate, self.max_time, f"continue ({self.expected} points at "
                          f"{per_point:.3g} s each, from the first step)", "use fewer --points")
            self.long = estimate > 5.0
            if self.long and not self.quiet:
                print(f"eha-lti: continue: at least {self.expected} points, ~{estimate:.0f} s "
                      "or more (from the first step; folds and steep parts add points)",
                      file=sys.stderr, flush=True)
        if self.long and not self.quiet and now - self.last > 5.0:
            self.last = now
            print(f"eha-lti: continue: {n} points, at {value:.6g} ({now - self.start:.0f} s)",
                  file=sys.stderr, flush=True)


def _short(label: str) -> str:
    return label.split(":")[0].split(" (")[0]


def _cmd_continue(args: argparse.Namespace, params: EHAParameters) -> int:
    from ..continuation import continuation

    if not args.vary:
        raise CLIError("continue needs --vary FIELD=START:STOP")
    field, start, stop = parse_range(args.vary)
    check_outputs(("--csv", args.csv), ("--plot", args.plot))
    if args.points is not None and args.max_step is not None:
        raise CLIError("give --points or --max-step, not both")
    if args.method != "exact" and args.nonlinearities is not None:
        raise CLIError(f"--nonlinearities applies to --method exact; --method {args.method} "
                       "takes the nonlinearity at its --cut")
    if args.method != "exact" and args.orbit_start is not None:
        raise CLIError("--orbit-start applies to --method exact")
    if args.method != "hb" and args.harmonics is not None:
        raise CLIError("--harmonics applies to --method hb")
    if args.method != "df" and (args.cut or args.real_df):
        raise CLIError(f"--cut and --real-df apply to --method df; --method {args.method} "
                       "follows the backlash")
    nl = None
    if args.nonlinearities is not None:
        from ..model import Nonlinearities

        nl = Nonlinearities.only(args.nonlinearities)
    points = args.points if args.points is not None else (
        100 if args.max_step is None else max(2, int(round(1.0 / args.max_step)) + 1))
    show = bool(args.progress) or (args.progress is None and not args.json
                                   and sys.stderr.isatty())
    progress = _Progress(points, args.max_time, quiet=not show)
    options: dict[str, Any] = {"points": points, "max_step": args.max_step,
                               "max_points": args.max_points, "which": args.which,
                               "progress": progress}
    if args.method == "df":
        options.update(cut=args.cut or "backlash", complex_df=not args.real_df)
    if args.method == "hb":
        options.update(n_harmonics=args.harmonics)
    if args.method == "exact":
        options.update(nonlinearities=nl, orbit_start=None if args.orbit_start is None
                       else parse_orbit_start(args.orbit_start))
    branch = continuation(params, args.config, field, start, stop, args.method, **options)
    if args.csv and branch.found:
        branch.to_csv(args.csv)
    if args.plot and branch.found:
        import matplotlib

        matplotlib.use("Agg")
        from ..io import write_atomic_with

        fig = branch.plot()
        write_atomic_with(args.plot, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    if args.json:
        emit_json(params, branch.as_record())
        return 0
    _print(branch, params, args)
    return 0


def _print(branch: Any, params: EHAParameters, args: argparse.Namespace) -> None:
    print(readings_summary(params))
    what = _METHOD_TEXT[branch.method]
    if branch.method == "df":
        df = ("Eq. (4) Gb, real" if args.real_df else "complex DF") if branch.cut == "backlash" \
            else "sliding Chinniah DF" if branch.cut == "friction" else "relay DF"
        what += f" ({df}) at the {branch.cut} cut"
    elif branch.method == "hb":
        what += " of the backlash loop" + (f", {branch.n_harmonics} odd harmonics"
                                           if branch.n_harmonics else "")
    else:
        what += f", nonlinearities: {branch.nonlinearities or 'none'}"
    scale = "log" if branch.log_scale else "linear"
    print(f"{branch.config}: {what}; {branch.field} from {branch.start:g} to {branch.stop:g} "
          f"[{branch.unit}] ({scale} steps)")
    for n in branch.notes:
        print(f"start: {n}")
    if not branch.found:
        print(branch.reason)
        return
    head = (f"{branch.field + ' [' + branch.unit + ']':>22}{'ω [rad/s]':>12}"
            f"{'θm |c1| [rad]':>15}{'θm ½ptp [rad]':>15}{'residual':>10}  stability")
    print(head)
    pts = branch.points
    step = max(1, math.ceil((len(pts) - 1) / (_SHOWN_ROWS - 1)))
    shown = list(range(0, len(pts), step))
    if shown[-1] != len(pts) - 1:
        shown.append(len(pts) - 1)
    for i in shown:
        pt = pts[i]
        print(f"{pt.value:>22.6g}{pt.omega:>12.5g}{pt.amplitude_first_harmonic:>15.5g}"
              f"{fmt(pt.amplitude_half_ptp, '.5g'):>15}{pt.residual:>10.1e}  "
              f"{_short(pt.stability)}")
    if len(shown) < len(pts):
        print(f"({len(shown)} of {len(pts)} points shown; --csv or --json for all)")
    labels = sorted({pt.stability for pt in pts if ":" in pt.stability
                     and not pt.stability.startswith("not assessed")})
    for label in labels:
        print(f"  {_short(label)}: {label.split(': ', 1)[1]}")
    checks = [pt.extra["count_check"] for pt in pts if "count_check" in pt.extra]
    if checks:
        moves = [c["omega_change"] for c in checks if c["omega_change"] is not None]
        ok = sum(1 for m in moves if m < 1e-3)
        worst = f"; ω moves at most {100 * max(moves):.2g} %" if moves else ""
        print(f"harmonic count re-checked at {len(checks)} points (from {branch.n_harmonics} "
              f"to {checks[0]['n']} odd harmonics): converged at {ok}{worst}")
    print("events:" if branch.events else "events: none")
    for e in branch.events:
        print(f"  {e.kind}: {e.description}")
    print(f"end: {branch.reason}")
    print(f"{len(pts)} points in {branch.wall_time:.2g} s")
    if args.csv:
        print(f"wrote {args.csv}")
    if args.plot:
        print(f"wrote {args.plot}")


def add_commands(sub: Any) -> None:
    """Add ``continue`` to the subparsers."""
    pc = sub.add_parser("continue", help="a limit-cycle branch in one parameter "
                                         "(pseudo-arclength continuation)")
    add_parameter_options(pc)
    config_option(pc, CONFIGS, "mil")
    pc.add_argument("--vary", metavar="FIELD=START:STOP",
                    help="the numeric field and its range; the branch starts at START")
    pc.add_argument("--method", choices=["df", "hb", "exact"], default="df",
                    help="describing function (default), harmonic balance, exact orbits")
    pc.add_argument("--cut", choices=list(NONLINEARITY_CUTS),
                    help="the describing function's cut (default backlash)")
    pc.add_argument("--real-df", action="store_true",
                    help="the paper's real Eq. (4) instead of the complex backlash DF")
    pc.add_argument("--nonlinearities", metavar="LIST",
                    help="exact orbits: the nonlinearities on, e.g. backlash,chinniah "
                         "(default all)")
    pc.add_argument("--orbit-start", metavar="SPEC",
                    help="exact orbits: the start at START, df, simulation or NAME=VALUE,... "
                         "of the states, SI units (default df, then simulation)")
    pc.add_argument("--which", type=int, default=0, metavar="K",
                    help="which cycle at START to follow (0 = the smallest amplitude)")
    pc.add_argument("--points", type=positive_int, metavar="N",
                    help="points across the range (default 100; folds and steep parts add "
                         "more)")
    pc.add_argument("--max-step", type=float, metavar="F",
                    help="the largest step as a fraction of the range, instead of --points")
    pc.add_argument("--max-points", type=positive_int, metavar="N",
                    help="the most points (default 10 x --points, at least 50)")
    pc.add_argument("--harmonics", type=positive_int, metavar="K",
                    help="harmonic balance: continue at K odd harmonics (default: the count "
                         "converged at START)")
    pc.add_argument("--plot", metavar="FILE.png")
    pc.add_argument("--csv", metavar="FILE")
    pc.add_argument("--json", action="store_true", help="print the branch as JSON")
    add_max_time_option(pc)
    add_progress_option(pc)
    pc.set_defaults(func=_cmd_continue)
