"""The kink law (Fay & Steele 2000, Secs. 3 and 5; docs/theory.md §2-§5).

``geometry`` (cases (a), (b), (c)) and ``volume`` (the volume integral) <- ``exact``
(the dimensionless law, partitions, crossover) <- ``table`` (KinkTable, its verified
fit) <- ``law`` (KinkLaw, the facade in SI).
"""
from __future__ import annotations

from .exact import PARTITIONS, crossover_angle
from .law import KinkLaw
from .table import KinkTable

__all__ = ["KinkLaw", "KinkTable", "PARTITIONS", "crossover_angle"]
