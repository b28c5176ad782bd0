"""Deployment of a z-folded pressurized tube: a planar chain of rigid segments whose
folds are joints with the kink law of Fay & Steele (2000) (``docs/theory.md §10``).

* :mod:`.model`: :class:`ZFold` (the tube's parameters), :class:`PlanarChain` (the mechanics);
* :mod:`.kernel`: :class:`ChainKernel`, the chain's terms of one master step in Python
  floats, O(n) (quasiseparable mass matrix);
* :mod:`.joints`: the fold laws a master sees: :class:`LibraryJoints`, :class:`FMUJoints`
  (co-simulation), :class:`MEJoints` (model exchange, breakpoints from the event indicators);
* :mod:`.fmu`: :class:`FMU`, the one fmpy loader (co-simulation slaves, model-exchange models);
* :mod:`.master`: :func:`deploy` (the co-simulation master) and :func:`run` (one case from
  a ZFold, a law choice, a step and "deployed" or "settled");
* :mod:`.results`: :class:`Deployment` (histories, energy), :func:`fold_potential`;
* :mod:`.studies`: convergence, regularization, pressure scaling, laws compared.
"""
from __future__ import annotations

from .fmu import FMU
from .joints import FMUJoints, FoldJoints, LibraryJoints, MEJoints, fold_law
from .kernel import ChainKernel
from .master import EVENT_NUDGE, INTERFACES, SETTLE_T_MAX, SETTLE_TOL, LawChoice, deploy, joints_for, run
from .model import DEFAULT_AREAL_DENSITY, PlanarChain, ZFold, check_damping_ratio
from .results import Deployment, fold_potential
from .studies import compare_laws, convergence_study, pressure_scaling, regularization_study

__all__ = [
    "ZFold", "PlanarChain", "ChainKernel", "check_damping_ratio", "DEFAULT_AREAL_DENSITY",
    "FoldJoints", "LibraryJoints", "FMUJoints", "MEJoints", "fold_law", "FMU",
    "deploy", "run", "joints_for", "LawChoice", "INTERFACES", "EVENT_NUDGE", "SETTLE_TOL", "SETTLE_T_MAX",
    "Deployment", "fold_potential",
    "convergence_study", "regularization_study", "pressure_scaling", "compare_laws",
]
