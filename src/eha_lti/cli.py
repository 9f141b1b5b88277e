"""Command line: ``eha-lti margins | limit-cycle | sweep | simulate | compare``.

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
from typing import Any

from .parameters import EHAParameters, readings_summary

__all__ = ["main", "build_parameters"]


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's default prints usage)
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
