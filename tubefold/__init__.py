"""tubefold: kink and pinch laws of pressurized inflatable tubes.

Fay & Steele, "Bending and symmetric pinching of pressurized tubes",
Int. J. Solids Structures (2000).  The kink law (Secs. 3, 5) is `KinkLaw` (its verified
table `KinkTable`); the symmetric blade pinch (Sec. 4) is `PinchLaw` (`PinchTable`); the
signed, regularized law of one fold joint is `JointLaw`; the simpler models and the
paper's conversions are in `tubefold.classic`.  How the paper is read: docs/theory.md §1 (conventions) to §11.
"""
from __future__ import annotations

__version__ = "0.1.0"

from .tube import Tube
from .kink import PARTITIONS, KinkLaw, KinkTable, crossover_angle
from .pinch import PinchLaw, PinchTable
from .joint import JointLaw
from . import classic
from .classic import (
    end_displacement_factor,
    lukasiewicz_glockner_force_factor,
    lukasiewicz_glockner_moment_factor,
    moment_factor_from_force,
)

__all__ = [
    "Tube",
    "KinkLaw",
    "KinkTable",
    "PinchLaw",
    "PinchTable",
    "JointLaw",
    "PARTITIONS",
    "crossover_angle",
    "classic",
    "end_displacement_factor",
    "lukasiewicz_glockner_force_factor",
    "lukasiewicz_glockner_moment_factor",
    "moment_factor_from_force",
    "__version__",
]
