"""The gas in the tube: ideal gas, uniform m and T, fed by a supply (docs/theory.md §12).

No mechanics here: the structure gives the volume (and each segment's volume and each
fold's flow area); the gas gives the absolute and the gauge pressure.

``properties`` (GasProperties, NITROGEN, AIR) <- ``orifice`` (the isentropic flow
function) <- ``supply`` (MassFlowSupply, OrificeSupply) <- ``volume`` (ControlVolume,
one volume, GasState) <- ``chain`` (ControlVolumeChain, one volume per segment joined by
orifices through the folds, ChainState).
"""
from __future__ import annotations

from .properties import AIR, NITROGEN, GasProperties
from .orifice import FlowFunction, orifice_mass_flow
from .supply import MassFlowSupply, OrificeSupply
from .volume import THERMAL_MODELS, ControlVolume, GasState
from .chain import ChainState, ControlVolumeChain, chain_volumes

__all__ = [
    "GasProperties",
    "NITROGEN",
    "AIR",
    "FlowFunction",
    "orifice_mass_flow",
    "MassFlowSupply",
    "OrificeSupply",
    "ControlVolume",
    "GasState",
    "THERMAL_MODELS",
    "ControlVolumeChain",
    "ChainState",
    "chain_volumes",
]
