"""Helpers shared by the tests (no test module imports another)."""
from __future__ import annotations

from pathlib import Path

from tubefold.deploy.fmu import FMU

__all__ = ["FMU", "open_fmu"]


def open_fmu(path: str | Path, unzipdir: str | Path | None = None) -> FMU:
    """The project's one fmpy loader (:class:`tubefold.deploy.fmu.FMU`): the FMU at
    ``path`` read and extracted once (into ``unzipdir`` if given); ``.slave(name,
    messages=list)`` / ``.model(...)`` instantiate it, ``.initialize(instance, reals,
    integers)`` sets start values by name, ``FMU.release(instance)`` frees it."""
    return FMU(path, unzipdir)
