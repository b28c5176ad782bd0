"""The one fmpy loader of the project: an FMU read and extracted once, value references
by name, FMI 2.0 co-simulation slaves (``fmpy.fmi2.FMU2Slave``) and model-exchange models
(``fmpy.fmi2.FMU2Model``) instantiated from it, and the extracted directory removed on
close.  Used by the z-fold master, the tests, the benchmarks and the examples.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Mapping, Optional

__all__ = ["FMU"]


class FMU:
    """An FMU archive opened with fmpy: ``model_description``, ``vr`` (value reference of
    each variable by name), ``directory`` (where it is extracted; removed by
    :meth:`close` unless given as ``unzipdir``).  ``slave()`` / ``model()`` make
    instantiated FMU2Slave / FMU2Model instances; names are numbered so that every
    instance of the process is distinct."""

    def __init__(self, path: str | Path, unzipdir: Optional[str | Path] = None) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"FMU {str(self.path)!r} does not exist")
        self.model_description = read_model_description(str(self.path))
        md = self.model_description
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.guid = md.guid
        self.cs_identifier = md.coSimulation.modelIdentifier if md.coSimulation is not None else None
        self.me_identifier = md.modelExchange.modelIdentifier if md.modelExchange is not None else None
        self._own_directory = unzipdir is None
        self.directory: Optional[str] = extract(str(self.path), unzipdir=None if unzipdir is None else str(unzipdir))
        self.instances = 0

    def vrs(self, *names: str) -> list[int]:
        """The value references of the variables ``names`` (KeyError naming a missing one)."""
        try:
            return [self.vr[n] for n in names]
        except KeyError as exc:
            raise KeyError(f"{self.path.name} has no variable {exc.args[0]!r}") from None

    def _open(self, cls, identifier: Optional[str], kind: str, name: Optional[str],
              messages: Optional[list], logging: bool):
        if self.directory is None:
            raise RuntimeError(f"the FMU {self.path.name} is closed")
        if identifier is None:
            raise ValueError(f"{self.path.name} has no {kind} interface")
        self.instances += 1
        inst = cls(guid=self.guid, unzipDirectory=self.directory, modelIdentifier=identifier,
                   instanceName=name or f"{identifier}_{self.instances}")
        callbacks = None
        if messages is not None:
            callbacks = _collecting_callbacks(messages)
            inst._tubefold_callbacks = callbacks  # keep the ctypes callbacks alive with the instance
        inst.instantiate(callbacks=callbacks, loggingOn=logging or messages is not None)
        return inst

    def slave(self, name: Optional[str] = None, *, messages: Optional[list] = None, logging: bool = False):
        """An instantiated co-simulation ``FMU2Slave``.  ``messages``: a list that collects
        (status, text) of every message the FMU logs (logging on)."""
        from fmpy.fmi2 import FMU2Slave

        return self._open(FMU2Slave, self.cs_identifier, "co-simulation", name, messages, logging)

    def model(self, name: Optional[str] = None, *, messages: Optional[list] = None, logging: bool = False):
        """An instantiated model-exchange ``FMU2Model`` (same ``messages`` as :meth:`slave`)."""
        from fmpy.fmi2 import FMU2Model

        return self._open(FMU2Model, self.me_identifier, "model-exchange", name, messages, logging)

    def initialize(self, instance, reals: Optional[Mapping[str, float]] = None,
                   integers: Optional[Mapping[str, int]] = None, start_time: float = 0.0) -> None:
        """setupExperiment, enterInitializationMode, the start values by name, exitInitializationMode."""
        instance.setupExperiment(startTime=start_time)
        instance.enterInitializationMode()
        if reals:
            instance.setReal(self.vrs(*reals), [float(x) for x in reals.values()])
        if integers:
            instance.setInteger(self.vrs(*integers), [int(x) for x in integers.values()])
        instance.exitInitializationMode()

    @staticmethod
    def release(instance) -> None:
        """fmi2Terminate then fmi2FreeInstance (freed even if terminate fails)."""
        try:
            instance.terminate()
        finally:
            instance.freeInstance()

    def close(self) -> None:
        """Remove the extracted directory (if this object made it)."""
        if self.directory is not None:
            if self._own_directory:
                shutil.rmtree(self.directory, ignore_errors=True)
            self.directory = None

    def __enter__(self) -> "FMU":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _collecting_callbacks(messages: list):
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode(errors="replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb
