"""eha_lti: models of the electro-hydrostatic actuator of El Sayed & Habibi (ASME DSCC 2009)."""

from .loops import (
    Margins,
    closed_loop,
    closed_loop_poles,
    margins,
    open_loop,
    step_metrics,
)
from .parameters import EHAParameters

__all__ = [
    "EHAParameters",
    "Margins",
    "closed_loop",
    "closed_loop_poles",
    "margins",
    "open_loop",
    "step_metrics",
]
__version__ = "0.1.0"
