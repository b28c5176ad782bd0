"""The one fmpy loader of the project: an FMU read and extracted once, value references
by name, co-simulation slaves and model-exchange models instantiated from it (FMI 2.0:
``fmpy.fmi2.FMU2Slave`` / ``FMU2Model``; FMI 3.0: ``fmpy.fmi3.FMU3Slave`` / ``FMU3Model``),
and the extracted directory removed on close.  Used by the z-fold master, the tests, the
benchmarks and the examples.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Mapping, Optional

__all__ = ["FMU"]


class FMU:
    """An FMU opened with fmpy: ``model_description``, ``fmi_version`` (2 or 3), ``vr``
    (value reference of each variable by name), ``guid`` (FMI 3.0: the instantiation
    token), ``directory`` (where it is extracted; removed by :meth:`close` unless given as
    ``unzipdir``, or ``path`` is an extracted directory already).  ``slave()`` /
    ``model()`` make instantiated instances; names are numbered so that every instance
    of the process is distinct."""

    def __init__(self, path: str | Path, unzipdir: Optional[str | Path] = None) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"FMU {str(self.path)!r} does not exist")
        self.model_description = read_model_description(str(self.path))
        md = self.model_description
        self.fmi_version = 3 if md.fmiVersion.startswith("3") else 2
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.guid = md.guid
        self.cs_identifier = md.coSimulation.modelIdentifier if md.coSimulation is not None else None
        self.me_identifier = md.modelExchange.modelIdentifier if md.modelExchange is not None else None
        if self.path.is_dir():
            self._own_directory, self.directory = False, str(self.path)
        else:
            self._own_directory = unzipdir is None
            self.directory = extract(str(self.path), unzipdir=None if unzipdir is None else str(unzipdir))
        self.instances = 0

    def vrs(self, *names: str) -> list[int]:
        """The value references of the variables ``names`` (KeyError naming a missing one)."""
        try:
            return [self.vr[n] for n in names]
        except KeyError as exc:
            raise KeyError(f"{self.path.name} has no variable {exc.args[0]!r}") from None

    def _open(self, kind: str, name: Optional[str], messages: Optional[list], logging: Optional[bool],
              guid: Optional[str], categories: bool, **options):
        if self.directory is None:
            raise RuntimeError(f"the FMU {self.path.name} is closed")
        identifier = self.cs_identifier if kind == "co-simulation" else self.me_identifier
        if identifier is None:
            raise ValueError(f"{self.path.name} has no {kind} interface")
        version = self.fmi_version
        if version == 3:
            from fmpy.fmi3 import FMU3Model as Model, FMU3Slave as Slave
        else:
            from fmpy.fmi2 import FMU2Model as Model, FMU2Slave as Slave
        self.instances += 1
        inst = (Slave if kind == "co-simulation" else Model)(
            guid=self.guid if guid is None else guid, unzipDirectory=self.directory, modelIdentifier=identifier,
            instanceName=name or f"{identifier}_{self.instances}")
        logging_on = messages is not None if logging is None else logging
        if version == 3:
            logger = None if messages is None else _fmi3_logger(messages, categories)
            inst.instantiate(loggingOn=logging_on, logMessage=logger, **options)
        else:
            callbacks = None if messages is None else _fmi2_callbacks(messages, categories)
            inst._tubefold_callbacks = callbacks  # keep the ctypes callbacks alive with the instance
            inst.instantiate(callbacks=callbacks, loggingOn=logging_on, **options)
        return inst

    def slave(self, name: Optional[str] = None, *, messages: Optional[list] = None,
              logging: Optional[bool] = None, guid: Optional[str] = None, categories: bool = False, **options):
        """An instantiated co-simulation instance (FMU2Slave or FMU3Slave).  ``messages``: a
        list that collects (status, text) of every message the FMU logs ((status,
        category, text) if ``categories``); without it fmpy prints them.
        ``logging``: loggingOn (default: whether ``messages`` is given).  ``guid``: instead
        of the model description's (to test a wrong one).  ``options``: more arguments of fmpy's ``instantiate``
        (FMI 3.0: ``eventModeUsed``, ...)."""
        return self._open("co-simulation", name, messages, logging, guid, categories, **options)

    def model(self, name: Optional[str] = None, *, messages: Optional[list] = None,
              logging: Optional[bool] = None, guid: Optional[str] = None, categories: bool = False, **options):
        """An instantiated model-exchange instance (FMU2Model or FMU3Model); the arguments
        of :meth:`slave`."""
        return self._open("model-exchange", name, messages, logging, guid, categories, **options)

    def initialize(self, instance, reals: Optional[Mapping[str, float]] = None,
                   integers: Optional[Mapping[str, int]] = None, start_time: float = 0.0) -> None:
        """Initialization mode (FMI 2.0: after setupExperiment), the start values by name
        (FMI 3.0: Float64 / Int64), exitInitializationMode."""
        fmi3 = hasattr(instance, "setFloat64")
        if fmi3:
            instance.enterInitializationMode(startTime=start_time)
        else:
            instance.setupExperiment(startTime=start_time)
            instance.enterInitializationMode()
        if reals:
            (instance.setFloat64 if fmi3 else instance.setReal)(self.vrs(*reals), [float(x) for x in reals.values()])
        if integers:
            (instance.setInt64 if fmi3 else instance.setInteger)(self.vrs(*integers), [int(x) for x in integers.values()])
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


def _record(messages: list, categories: bool, status, category, message) -> None:
    text = message.decode(errors="replace")
    messages.append((status, (category or b"").decode(errors="replace"), text) if categories else (status, text))


def _fmi2_callbacks(messages: list, categories: bool):
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    def logger(env, instance, status, category, message):
        _record(messages, categories, status, category, message)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def _fmi3_logger(messages: list, categories: bool):
    def logger(env, status, category, message):
        _record(messages, categories, status, category, message)

    return logger
