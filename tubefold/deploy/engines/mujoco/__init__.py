"""The z-fold in MuJoCo, the fold law in an engine plugin that hosts the FMU
(``docs/theory.md §14``; needs the ``mujoco`` extra, and a C compiler for the plugin).

* :mod:`.build`: the plugin ``tubefold.fmu_joint`` (C, ``plugin/``) built against the
  installed MuJoCo (:func:`build_plugin`, the cached :func:`plugin_library`,
  :func:`load_plugin`);
* :mod:`.mjcf`: the scene as MJCF (:func:`model_xml`, :func:`write_mjcf`);
* :mod:`.engine`: :func:`deploy` (the runner: MuJoCo's steps cut at the law's
  breakpoints and the stops) and its result :class:`MujocoDeployment`.
"""
from __future__ import annotations

from .build import LIBRARY_NAME, PLUGIN_NAME, build_plugin, load_plugin, plugin_library
from .engine import LAWS, MujocoDeployment, MujocoError, build_model, default_fmu, deploy, hermite_root
from .mjcf import INTERFACES, model_xml, write_mjcf

__all__ = ["deploy", "MujocoDeployment", "MujocoError", "build_model", "default_fmu", "hermite_root", "LAWS",
           "model_xml", "write_mjcf", "INTERFACES", "build_plugin", "load_plugin", "plugin_library", "PLUGIN_NAME",
           "LIBRARY_NAME"]
