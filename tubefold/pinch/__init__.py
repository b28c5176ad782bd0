"""The symmetric blade pinch (Fay & Steele 2000, Sec. 4; docs/theory.md §7).

``solve`` (the exact volume solution) <- ``table`` (PinchTable, its verified fit) <-
``law`` (PinchLaw, the facade).
"""
from __future__ import annotations

from .law import ESTIMATE_WINDOW, HERTZ_CONSTANT, METHODS, PinchLaw, fixed_end_stiffness
from .solve import SERIES_ANGLE_SLOPE, SERIES_SLOPE
from .table import PINCH_MAX_STIFFNESS, PinchTable

__all__ = ["PinchLaw", "PinchTable", "fixed_end_stiffness", "HERTZ_CONSTANT", "SERIES_SLOPE",
           "SERIES_ANGLE_SLOPE", "ESTIMATE_WINDOW", "METHODS", "PINCH_MAX_STIFFNESS"]
