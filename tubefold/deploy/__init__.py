"""Deployment of a z-folded pressurized tube: a planar chain of rigid segments whose
folds are joints with the kink law of Fay & Steele (2000), driven by a constant
pressure or a gas, under gravity if given (``docs/theory.md §10``, §13).

One owner per concept, dependencies one way (scene <- mechanics, loads <- stepper <-
engine):

* :mod:`.scene`: :class:`ZFold`, the scene's fields in groups (geometry, wall, gas, law,
  loads, start), read from TOML (:func:`load_scene`), checked; case identities;
* :mod:`.mechanics`: :class:`Chain` (the chain's kinematics, energies, momentum, base
  reaction over records) and :class:`ChainKernel` (one step's terms, O(n));
* :mod:`.joints`: where a fold law comes from: :class:`LibraryJoints`, :class:`FMUJoints`
  (co-simulation), :class:`MEJoints` (model exchange), FMI 2.0 and 3.0, p at every call;
* :mod:`.fmu`: :class:`FMU`, the one fmpy loader;
* :mod:`.loads`: the pressure (constant, or the gas's control volume) and the folds' volumes;
* :mod:`.stepper`: :class:`Stepper`, the step and its event location;
* :mod:`.criteria`: deployed, settled (static equilibrium), crossings, the collapse bound;
* :mod:`.recorder`: :class:`Deployment` (histories, base reaction, energy book, summary);
* :mod:`.engines.planar`: :func:`deploy` (the master) and :func:`run` (one case);
* :mod:`.studies`: convergence, regularization, pressure scaling, laws compared;
* :mod:`.case`, :mod:`.spec`, :mod:`.sweep`, :mod:`.store`, :mod:`.sweep_plot`: design studies.
"""
from __future__ import annotations

from .criteria import SETTLE_T_MAX, SETTLE_TOL, static_equilibrium
from .engines.planar import INTERFACES, LawChoice, deploy, joints_for, run
from .fmu import FMU
from .joints import FMUJoints, FoldJoints, LibraryJoints, MEJoints, fold_law
from .loads import fold_potential
from .mechanics import Chain, ChainKernel
from .recorder import Deployment
from .scene import (DEFAULT_AREAL_DENSITY, FIELDS, GROUPS, SceneError, ZFold, check_damping_ratio, load_scene,
                    scene_from_dict)
from .stepper import EVENT_NUDGE
from .studies import compare_laws, convergence_study, pressure_scaling, regularization_study

__all__ = [
    "ZFold", "SceneError", "FIELDS", "GROUPS", "load_scene", "scene_from_dict", "check_damping_ratio",
    "DEFAULT_AREAL_DENSITY", "Chain", "ChainKernel",
    "FoldJoints", "LibraryJoints", "FMUJoints", "MEJoints", "fold_law", "FMU",
    "deploy", "run", "joints_for", "LawChoice", "INTERFACES", "EVENT_NUDGE", "SETTLE_TOL", "SETTLE_T_MAX",
    "Deployment", "fold_potential", "static_equilibrium",
    "convergence_study", "regularization_study", "pressure_scaling", "compare_laws",
]
