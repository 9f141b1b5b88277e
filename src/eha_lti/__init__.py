"""eha_lti: models of the electro-hydrostatic actuator of El Sayed & Habibi (ASME DSCC 2009).

Modules: :mod:`~eha_lti.parameters` (the parameter object), :mod:`~eha_lti.transfer` (every
transfer function of the paper), :mod:`~eha_lti.loops` (closed loops, cuts, margins),
:mod:`~eha_lti.symbolic` (closed forms), :mod:`~eha_lti.describing` (describing functions),
:mod:`~eha_lti.limit_cycles` (sweeps and limit-cycle prediction), :mod:`~eha_lti.simulate`
(the nonlinear time-domain model) and :mod:`~eha_lti.cli`.

The top-level names are imported lazily, so ``import eha_lti`` (and the CLI's start) does not
pay for python-control or sympy until they are used.
"""

from __future__ import annotations

import importlib
from typing import Any

from .parameters import EHAParameters

__version__ = "0.1.0"

_LAZY = {
    "Margins": "loops",
    "closed_loop": "loops",
    "closed_loop_poles": "loops",
    "margins": "loops",
    "open_loop": "loops",
    "step_metrics": "loops",
}

__all__ = ["EHAParameters", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'eha_lti' has no attribute {name!r}")
