"""The parameter object of the actuator: every value of Tables 1 and 2 of [1], in SI units.

One frozen dataclass, :class:`EHAParameters`, holds the physical and controller
parameters and the reading variants of the paper's ambiguous equations.  Each
field records its unit, the paper's symbol and its source in the dataclass field
metadata (``dataclasses.fields(EHAParameters)[i].metadata``).  Values are
validated at construction; variants are made with :func:`dataclasses.replace`.

References
----------
.. [1] M. A. El Sayed and S. Habibi, "Inner-loop control for electro-hydraulic
   (EHA) actuation systems", Proc. ASME Dynamic Systems and Control Conference,
   DSCC2009-2586, Hollywood CA, 2009.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import stat
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._validation import UserInputError, did_you_mean, file_kind, short_repr

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "EHAParameters",
    "MAX_TOML_BYTES",
    "GINNER_READINGS",
    "COMPLIANCE_READINGS",
    "INNER_SIGNS",
    "accepted_range",
    "check_params",
    "field_info",
    "invalid_values",
    "parameter_field",
    "readings_summary",
]

#: Largest parameter file :meth:`EHAParameters.from_toml` reads [bytes].
MAX_TOML_BYTES = 1 << 20

GINNER_READINGS = ("printed", "pi", "gain")
COMPLIANCE_READINGS = ("printed", "chambers")
INNER_SIGNS = (1, -1)

# Kinds of numeric constraint checked at construction.
_POSITIVE = "positive"  # finite and > 0
_NONNEG = "nonnegative"  # finite and >= 0
_FINITE = "finite"  # any finite real


def _p(default: float, unit: str, symbol: str, source: str, kind: str, doc: str,
       bounds: tuple[float, float], smallest: float | None = None) -> Any:
    """A numeric field with its metadata (unit, symbol, source, constraint, description).

    ``bounds = (low, high)`` is the range accepted [the field's unit]: orders of magnitude
    around Tables 1-2 of [1], wide enough for any study of this actuator and narrow enough
    that no computation overflows or underflows.  ``smallest``: the smallest accepted value
    other than 0 (a field that may be switched off with 0 but not made vanishingly small).
    """
    low, high = bounds
    if not low <= default <= high:  # pragma: no cover - a definition error
        raise AssertionError(f"default {default} outside {bounds}")
    return field(
        default=default,
        metadata={"unit": unit, "symbol": symbol, "source": source, "kind": kind, "doc": doc,
                  "low": float(low), "high": float(high), "smallest": smallest},
    )


def _v(default: Any, allowed: tuple, source: str, doc: str) -> Any:
    """A reading-variant field with its allowed values."""
    return field(
        default=default,
        metadata={
            "unit": "-",
            "symbol": "-",
            "source": source,
            "kind": "choice",
            "allowed": allowed,
            "doc": doc,
        },
    )


T1 = "Table 1"
T2 = "Table 2"
ASSUMED = "assumed: not in the paper"


@dataclass(frozen=True)
class EHAParameters:
    """Physical and controller parameters of the actuator of [1], SI units.

    Every field's unit, paper symbol and source are in its metadata; see
    :func:`field_info`.  Defaults are the paper's Table 1 and Table 2, the
    Chinniah friction coefficients of Eqs. (1)-(3), and values labelled
    ``"assumed: not in the paper"`` where the paper gives none (the backlash
    half-width ``b``).

    Parameters
    ----------
    B : float
        Load viscous damping [N·s/m] (Table 1).
    M : float
        Load mass [kg] (Table 1).
    A : float
        Piston area [m²] (Table 1).
    V0 : float
        Chamber volume at mid-stroke [m³] (Table 1; ``V0 = A·x0``).  Used as the
        line volume per side in the time-domain model with ``compliance="printed"``.
    x0 : float
        Half stroke, piston position of mid-stroke [m] (Table 1).
    L : float
        Actuator (cylinder) leakage coefficient [m³/(s·Pa)] (Table 1).
    beta_e : float
        Effective bulk modulus of the oil [Pa] (Table 1).
    xi : float
        Pump cross-port leakage coefficient [m³/(s·Pa)] (Table 1).
    Dp : float
        Pump volumetric displacement [m³/rad] (Table 1).
    Ppipe : float
        Pipe (case-drain) pressure [Pa] (Table 1; a disturbance input of the linear model).
    Rc, Lc : float
        Motor armature resistance [Ω] and inductance [H] (Table 1).
    Kc : float
        Motor torque constant [N·m/A] (Table 1).
    Kw : float
        Motor back-emf constant Kω [V·s/rad] (Table 1).
    Kpvisc, Kfric : float
        Pump viscous and motor friction coefficients [N·m·s/rad] (Table 1).
    Jpm : float
        Inertia of motor and pump [kg·m²] (Table 1).
    TDB : float
        Motor dead-band (Coulomb) torque [N·m] (Table 1).
    Kp, KI : float
        Motor-speed PI gains, Eq. (26) [V·s/rad], [V/rad] (Table 2).
    KposConv, KposMIL : float
        Position P gains, Eq. (27), conventional and multiple-inner-loop [(rad/s)/m] (Table 2).
    Kinner : float
        Ginner gain, Eq. (25) [-] (Table 2).
    Pinner : float
        Ginner integral coefficient, Eq. (25) [1/s] (Table 2).
    KB : float
        Load-velocity feedback gain [rad/m] (Table 2).
    a1, a2, a3 : float
        Chinniah load-friction coefficients, Eqs. (1)-(3):
        ``F = sign(xdot)(a1 xdot² + a3) + a2 xdot`` [N·s²/m², N·s/m, N].
    b : float
        Backlash half-width between motor angle θm and pump angle θp [rad]
        (assumed: not in the paper; total free play is ``2 b``).
    ginner : {"printed", "pi", "gain"}
        Reading of Eq. (25): ``(Pinner - Kinner s)/s`` as printed (default),
        ``Kinner + Pinner/s``, or ``Kinner`` alone (what Eq. (24) suggests).
    inner_sign : {1, -1}
        Sign with which ``Ginner·(ωm - (A/Dp)ẋ)`` enters ωd; +1 is the paper's
        positive feedback (default).
    compliance : {"printed", "chambers"}
        Compliance term of Eq. (12): ``x0/βe`` as printed (default) or ``x0/(2βe)``,
        the chamber compliance of Eqs. (5)-(6) alone.
    B_time_domain : bool
        Whether the viscous damping B acts in the time-domain model in addition to
        the Chinniah friction (default True; READING.md variant).

    Examples
    --------
    >>> import dataclasses
    >>> from eha_lti import EHAParameters
    >>> p = EHAParameters()
    >>> p.Kp, p.KposMIL, p.b, p.ginner
    (41.87, 230000.0, 0.01, 'printed')
    >>> dataclasses.replace(p, ginner="pi").ginner
    'pi'
    >>> EHAParameters(M=-1.0)
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: parameter M [kg] must be a finite number > 0; got -1.0
    """

    # --- Table 1: physical parameters -----------------------------------------------------
    # The last pair is the accepted range [low, high] (orders of magnitude around Table 1-2).
    B: float = _p(2000.0, "N·s/m", "B", T1, _POSITIVE, "load viscous damping", (1e-2, 1e8))
    M: float = _p(20.0, "kg", "M", T1, _POSITIVE, "load mass", (1e-3, 1e5))
    A: float = _p(5.05e-4, "m²", "A", T1, _POSITIVE, "piston area", (1e-7, 1.0))
    V0: float = _p(6.85e-5, "m³", "V0", T1, _POSITIVE, "chamber volume at mid-stroke",
                   (1e-10, 1.0))
    x0: float = _p(0.1356, "m", "x0", T1, _POSITIVE, "half stroke (mid-stroke position)",
                   (1e-4, 10.0))
    L: float = _p(5e-13, "m³/(s·Pa)", "L", T1, _NONNEG, "actuator leakage coefficient",
                  (0.0, 1e-6))
    beta_e: float = _p(2.1e8, "Pa", "βe", T1, _POSITIVE, "effective bulk modulus", (1e5, 1e11))
    xi: float = _p(2.5e-13, "m³/(s·Pa)", "ξ", T1, _NONNEG, "pump cross-port leakage",
                   (0.0, 1e-6))
    Dp: float = _p(1.7e-7, "m³/rad", "Dp", T1, _POSITIVE, "pump displacement", (1e-11, 1e-3))
    Ppipe: float = _p(0.0, "Pa", "Ppipe", T1, _FINITE, "pipe pressure", (-1e8, 1e8))
    Rc: float = _p(0.5, "Ω", "Rc", T1, _POSITIVE, "armature resistance", (1e-4, 1e3))
    Lc: float = _p(0.004, "H", "Lc", T1, _POSITIVE, "armature inductance", (1e-7, 10.0))
    Kc: float = _p(1.0, "N·m/A", "Kc", T1, _POSITIVE, "motor torque constant", (1e-4, 1e3))
    Kw: float = _p(0.6, "V·s/rad", "Kω", T1, _NONNEG, "back-emf constant", (0.0, 1e3))
    Kpvisc: float = _p(2e-4, "N·m·s/rad", "Kpvisc", T1, _NONNEG, "pump viscous coefficient",
                       (0.0, 1e2))
    Kfric: float = _p(2e-4, "N·m·s/rad", "Kfric", T1, _NONNEG, "motor friction coefficient",
                      (0.0, 1e2))
    Jpm: float = _p(1.6e-3, "kg·m²", "Jpm", T1, _POSITIVE, "motor + pump inertia", (1e-8, 10.0))
    TDB: float = _p(0.001, "N·m", "TDB", T1, _NONNEG, "motor dead-band torque", (0.0, 1e3))
    # --- Table 2: controller parameters ---------------------------------------------------
    Kp: float = _p(41.87, "V·s/rad", "Kp", T2, _NONNEG, "speed PI proportional gain",
                   (0.0, 1e6))
    KI: float = _p(100.488, "V/rad", "KI", T2, _NONNEG, "speed PI integral gain", (0.0, 1e8))
    KposConv: float = _p(7.5e4, "(rad/s)/m", "KposConv", T2, _NONNEG, "conventional P gain",
                         (0.0, 1e10))
    KposMIL: float = _p(2.3e5, "(rad/s)/m", "KposMIL", T2, _NONNEG, "MIL position P gain",
                        (0.0, 1e10))
    Kinner: float = _p(0.9, "-", "Kinner", T2, _NONNEG, "Ginner gain", (0.0, 1e4))
    Pinner: float = _p(100.0, "1/s", "Pinner", T2, _NONNEG, "Ginner integral coefficient",
                       (0.0, 1e6))
    KB: float = _p(2500.0, "rad/m", "KB", T2, _NONNEG, "load-velocity feedback gain",
                   (0.0, 1e8))
    # --- Eqs. (1)-(3): Chinniah load friction -----------------------------------------------
    a1: float = _p(2.1e4, "N·s²/m²", "a1", "Eqs. (1)-(3)", _NONNEG, "quadratic friction",
                   (0.0, 1e9))
    a2: float = _p(-1450.0, "N·s/m", "a2", "Eqs. (1)-(3)", _FINITE, "linear friction",
                   (-1e8, 1e8))
    a3: float = _p(46.0, "N", "a3", "Eqs. (1)-(3)", _NONNEG, "static friction", (0.0, 1e7))
    # --- Not in the paper ---------------------------------------------------------------------
    # b: 0 (no backlash) or at least 1e-8 rad (a describing-function grid scaled by b must
    # stay far from underflow).
    b: float = _p(0.01, "rad", "b", ASSUMED, _NONNEG, "backlash half-width (free play 2b)",
                  (0.0, 10.0), smallest=1e-8)
    # --- Reading variants (READING.md) ----------------------------------------------------------
    ginner: str = _v("printed", GINNER_READINGS, "reading of Eq. (25)", "form of Ginner")
    inner_sign: int = _v(1, INNER_SIGNS, "reading of Fig. 11", "sign of the inner feedback")
    compliance: str = _v("printed", COMPLIANCE_READINGS, "reading of Eq. (11)-(12)",
                         "compliance term of GH")
    B_time_domain: bool = _v(True, (True, False), "reading of Eq. (7)",
                             "viscous B in the nonlinear model besides Chinniah friction")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_field(f, getattr(self, f.name))

    # ------------------------------------------------------------------ I/O
    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: EHAParameters | None = None
                     ) -> EHAParameters:
        """Build parameters from a mapping of field names to values.

        Unknown keys raise ``ValueError`` naming the closest valid field names.

        Parameters
        ----------
        values : mapping
            Field name -> value.  Numeric strings are accepted (``"2e8"``).
        base : EHAParameters, optional
            Parameters the values replace (defaults: the paper's values).

        Returns
        -------
        EHAParameters

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> p = EHAParameters.from_mapping({"beta_e": "2e8", "ginner": "pi"})
        >>> p.beta_e, p.ginner
        (200000000.0, 'pi')
        >>> EHAParameters.from_mapping({"bet_e": 1.0})
        Traceback (most recent call last):
            ...
        eha_lti.UserInputError: unknown parameter 'bet_e'; did you mean beta_e?
        """
        if not isinstance(values, Mapping):
            raise UserInputError("values must be a mapping of parameter names to values (e.g. "
                                 f"{{'beta_e': 2e8}}); got a {type(values).__name__}")
        base = check_params(cls() if base is None else base, "base")
        names = [f.name for f in dataclasses.fields(cls)]
        changes: dict[str, Any] = {}
        for key, value in values.items():
            if not isinstance(key, str):
                raise UserInputError(f"parameter names must be strings; got {short_repr(key)} "
                                     f"of type {type(key).__name__}")
            if key not in names:
                raise UserInputError(f"unknown parameter {short_repr(key)}"
                                     f"{did_you_mean(key, names)}")
            changes[key] = _coerce(key, value)
        return dataclasses.replace(base, **changes)

    @classmethod
    def from_toml(cls, path: str | Path) -> EHAParameters:
        """Load parameters from a TOML file of ``name = value`` pairs.

        Keys may sit at the top level or under a ``[parameters]`` table; any key not
        given keeps the paper's default.  Unknown keys are refused with the closest
        valid names suggested.

        The file must be a regular file of at most :data:`MAX_TOML_BYTES` (a parameter file
        is a few kilobytes; a device such as ``/dev/zero`` or a huge file is refused before
        it is read).

        Raises
        ------
        ValueError
            The file cannot be read or parsed (or is nested too deeply), is not a regular
            file or is too large, has an unknown key, a key both at the top level and under
            ``[parameters]``, or a value out of range.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from eha_lti import EHAParameters
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "variant.toml"
        ...     _ = path.write_text("[parameters]\\nb = 0.02\\nginner = 'gain'\\n")
        ...     p = EHAParameters.from_toml(path)
        >>> p.b, p.ginner, p.Kp
        (0.02, 'gain', 41.87)
        """
        path = Path(path)
        what = f"parameter file {str(path)!r}"
        try:
            with open(path, "rb") as f:
                mode = os.fstat(f.fileno()).st_mode
                if not stat.S_ISREG(mode):
                    raise UserInputError(f"{what} is not a regular file (a "
                                         f"{file_kind(mode)})")
                raw = f.read(MAX_TOML_BYTES + 1)
        except OSError as err:
            raise UserInputError(f"cannot read {what}: {err.strerror}") from err
        if len(raw) > MAX_TOML_BYTES:
            raise UserInputError(f"{what} is larger than {MAX_TOML_BYTES} bytes; a parameter "
                                 "file holds a few dozen 'name = value' lines")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise UserInputError(f"{what} is not UTF-8 text: byte {err.start} cannot be "
                                 "decoded") from err
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise UserInputError(f"{what} is not valid TOML: {err}") from err
        except RecursionError:
            raise UserInputError(f"{what} is not a parameter file: its arrays or tables are "
                                 "nested too deeply to parse") from None
        except ValueError as err:  # e.g. an integer beyond Python's digit limit
            raise UserInputError(f"{what} is not valid TOML: {err}") from err
        if "parameters" in data and isinstance(data["parameters"], dict):
            table = data["parameters"]
            for key in table:
                if key in data:
                    raise UserInputError(f"{what}: {key} is given both at the top level and "
                                         "under [parameters]")
            data = {**{k: v for k, v in data.items() if k != "parameters"}, **table}
        return cls.from_mapping(data)

    def to_toml(self, path: str | Path | None = None) -> str:
        """Return (and optionally write) the parameters as TOML with units as comments.

        The file is written whole or not at all (a temporary file renamed into place).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from eha_lti import EHAParameters
        >>> EHAParameters().to_toml().splitlines()[2]
        'B = 2000.0  # [N·s/m] load viscous damping; Table 1; accepted [0.01, 1e+08]'
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "params.toml"
        ...     _ = EHAParameters(b=0.02).to_toml(path)
        ...     EHAParameters.from_toml(path) == EHAParameters(b=0.02)
        True
        """
        lines = ["# eha_lti parameters (SI units); unit, source and accepted range in each "
                 "comment", ""]
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = f'"{value}"'
            elif isinstance(value, int):
                text = str(value)
            else:
                text = repr(float(value))
            meta = f.metadata
            accepted = (", ".join(map(str, meta["allowed"])) if meta["kind"] == "choice"
                        else accepted_range(f.name))
            lines.append(f"{f.name} = {text}  # [{meta['unit']}] {meta['doc']}; {meta['source']}"
                         f"; accepted {accepted}")
        out = "\n".join(lines) + "\n"
        if path is not None:
            from .io import write_atomic

            write_atomic(Path(path), out)
        return out

    def replace(self, **changes: Any) -> EHAParameters:
        """``dataclasses.replace(self, **changes)``, only the changed fields checked (the
        others were when ``self`` was made): a study's point changes two or three of them.

        Raises
        ------
        UserInputError
            An unknown field name (with the closest names) or a value out of its range,
            as ``EHAParameters(...)`` says it.

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> p = EHAParameters().replace(Kinner=0.5)
        >>> p.Kinner, p == EHAParameters(Kinner=0.5)
        (0.5, True)
        >>> EHAParameters().replace(Kiner=0.5)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
            ...
        eha_lti.UserInputError: parameter: unknown parameter 'Kiner'...
        """
        out = copy.copy(self)
        for name, value in changes.items():
            f = _FIELDS.get(name) or parameter_field(name)
            _check_field(f, value)
            object.__setattr__(out, name, value)
        return out

    def readings(self) -> dict[str, Any]:
        """The reading variants in use, as a dict (for printing above results).

        Examples
        --------
        >>> from eha_lti import EHAParameters
        >>> EHAParameters(inner_sign=-1).readings()
        {'ginner': 'printed', 'inner_sign': -1, 'compliance': 'printed', 'B_time_domain': True}
        """
        return {name: getattr(self, name)
                for name in ("ginner", "inner_sign", "compliance", "B_time_domain")}


def field_info() -> list[dict[str, Any]]:
    """Name, default, unit, symbol, source and accepted range of every parameter field.

    Returns
    -------
    list of dict
        One dict per field with keys ``name, default, unit, symbol, source, doc, range``
        (``range``: the text of :func:`accepted_range`, or the allowed values of a reading
        variant).

    Examples
    --------
    >>> from eha_lti.parameters import field_info
    >>> info = field_info()
    >>> len(info), info[0]["name"], info[0]["unit"], info[0]["source"]
    (33, 'B', 'N·s/m', 'Table 1')
    >>> next(f for f in info if f["name"] == "b")["source"]
    'assumed: not in the paper'
    >>> info[1]["range"], info[-1]["range"]
    ('[0.001, 100000]', 'True, False')
    """
    defaults = EHAParameters()
    return [
        {"name": f.name, "default": getattr(defaults, f.name), "unit": f.metadata["unit"],
         "symbol": f.metadata["symbol"], "source": f.metadata["source"],
         "doc": f.metadata["doc"],
         "range": (", ".join(map(str, f.metadata["allowed"])) if f.metadata["kind"] == "choice"
                   else accepted_range(f.name))}
        for f in dataclasses.fields(EHAParameters)
    ]


def check_params(params: Any, name: str = "params") -> EHAParameters:
    """``params`` if it is an :class:`EHAParameters`, else :class:`UserInputError`.

    Examples
    --------
    >>> from eha_lti.parameters import check_params
    >>> check_params(None)
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: params must be an EHAParameters; got None
    """
    if not isinstance(params, EHAParameters):
        got = (repr(params) if params is None or isinstance(params, (str, int, float))
               else f"a {type(params).__name__}")
        raise UserInputError(f"{name} must be an EHAParameters; got {got}")
    return params


_FIELDS = {f.name: f for f in dataclasses.fields(EHAParameters)}


def parameter_field(name: Any, what: str = "parameter", numeric: bool = False
                    ) -> dataclasses.Field:
    """The :class:`EHAParameters` field ``name``, or :class:`UserInputError` with close names.

    Parameters
    ----------
    name : str
        A field name.
    what : str
        The argument or option being checked, for the message (``"vary"``, ``"--tol"``).
    numeric : bool
        Refuse the reading variants (``ginner``, ``inner_sign``, ...), which are not numbers.

    Examples
    --------
    >>> from eha_lti.parameters import parameter_field
    >>> parameter_field("beta_e").metadata["unit"]
    'Pa'
    >>> parameter_field("betae", "--tol")
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: --tol: unknown parameter 'betae'; did you mean beta_e?
    >>> parameter_field("ginner", "field", numeric=True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    eha_lti.UserInputError: field: ginner is a reading variant, not a number; ...
    """
    if not isinstance(name, str) or name not in _FIELDS:
        raise UserInputError(f"{what}: unknown parameter {name!r}"
                             f"{did_you_mean(name, list(_FIELDS))}")
    f = _FIELDS[name]
    if numeric and f.metadata["kind"] == "choice":
        numbers = [n for n, g in _FIELDS.items() if g.metadata["kind"] != "choice"]
        raise UserInputError(f"{what}: {name} is a reading variant, not a number; a numeric "
                             f"field is expected ({', '.join(numbers)})")
    return f


def readings_summary(params: EHAParameters) -> str:
    """One line naming the reading variants in use and the assumed backlash.

    Examples
    --------
    >>> from eha_lti import EHAParameters
    >>> from eha_lti.parameters import readings_summary
    >>> print(readings_summary(EHAParameters(ginner="gain")))  # doctest: +NORMALIZE_WHITESPACE
    readings: ginner=gain, inner_sign=+1, compliance=printed, B_time_domain=True;
    backlash half-width b=0.01 rad (assumed: not in the paper)
    """
    r = params.readings()
    return (f"readings: ginner={r['ginner']}, inner_sign={r['inner_sign']:+d}, "
            f"compliance={r['compliance']}, B_time_domain={r['B_time_domain']}; "
            f"backlash half-width b={params.b:g} rad (assumed: not in the paper)")


_RANGES = {
    _POSITIVE: "a finite number > 0",
    _NONNEG: "a finite number >= 0",
    _FINITE: "a finite number",
}


def accepted_range(name: str) -> str:
    """The range a numeric field accepts, as text (for messages and the README's table).

    Examples
    --------
    >>> from eha_lti.parameters import accepted_range
    >>> accepted_range("M"), accepted_range("a2")
    ('[0.001, 100000]', '[-1e+08, 1e+08]')
    >>> accepted_range("b")
    '0 or [1e-08, 10]'
    """
    meta = parameter_field(name, numeric=True).metadata
    text = f"[{meta['low']:g}, {meta['high']:g}]"
    if meta["smallest"] is not None:
        text = f"0 or [{meta['smallest']:g}, {meta['high']:g}]"
    return text


def invalid_values(name: str, values: Any) -> Any:
    """Positions of the ``values`` the numeric field ``name`` refuses (its kind and range).

    The vectorised form of the check :class:`EHAParameters` makes at construction, for
    grids and samples of one field (a value refused here is refused there, with its
    message).

    Returns
    -------
    numpy.ndarray
        Increasing indices into ``values`` (flattened), empty when every value is accepted.

    Examples
    --------
    >>> from eha_lti.parameters import invalid_values
    >>> invalid_values("b", [0.0, 1e-12, 0.01, 20.0, float("nan")]).tolist()
    [1, 3, 4]
    """
    import numpy as np

    meta = parameter_field(name, numeric=True).metadata
    v = np.asarray(values, dtype=float).ravel()
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(v) & (v >= meta["low"]) & (v <= meta["high"])
        if meta["kind"] == _POSITIVE:
            ok &= v > 0
        if meta["smallest"] is not None:
            ok &= (v == 0) | (v >= meta["smallest"])
    return np.flatnonzero(~ok)


def _check_field(f: dataclasses.Field, value: Any) -> None:
    kind = f.metadata["kind"]
    if kind == "choice":
        allowed = f.metadata["allowed"]
        # bool is an int subclass: compare types too so True is not accepted as 1.
        ok = any(value == a and type(value) is type(a) for a in allowed)
        if not ok:
            raise UserInputError(
                f"parameter {f.name} must be one of {', '.join(map(repr, allowed))}; "
                f"got {short_repr(value)}")
        return
    label = f"parameter {f.name} [{f.metadata['unit']}]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserInputError(f"{label} must be {_RANGES[kind]}; got {short_repr(value)} of type "
                             f"{type(value).__name__}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range: out of range, said so below
        v = 1e308 if value > 0 else -1e308
    bad = not math.isfinite(v) or (kind == _POSITIVE and v <= 0) or (kind == _NONNEG and v < 0)
    if bad:
        raise UserInputError(f"{label} must be {_RANGES[kind]}; got {short_repr(value)}")
    meta = f.metadata
    smallest = meta["smallest"]
    if not (meta["low"] <= v <= meta["high"]) or (smallest is not None and 0 < v < smallest):
        raise UserInputError(f"{label} must be in {accepted_range(f.name)} (orders of "
                             f"magnitude around the default {f.default:g}); got "
                             f"{short_repr(value)}")


def _coerce(name: str, value: Any) -> Any:
    """Convert a TOML/CLI value to the field's type (numbers from strings, choices)."""
    f = _FIELDS[name]
    kind = f.metadata["kind"]
    if kind == "choice":
        allowed = f.metadata["allowed"]
        if isinstance(value, str):
            for a in allowed:
                if value.strip().lower() == str(a).lower() or (
                        isinstance(a, int) and not isinstance(a, bool)
                        and value.strip() in (f"{a:+d}", str(a))):
                    return a
        return value
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError as err:
            raise UserInputError(
                f"parameter {name} [{f.metadata['unit']}] must be {_RANGES[kind]}; "
                f"got {short_repr(value)}") from err
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            return value  # refused with its range by the field check
    return value
