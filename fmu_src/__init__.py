"""The FMUs of tubefold and their builds: the package ``tubefold.fmu_src``.

A family of models (``models/<Name>/``: variable table, generated ``config.h``, ``model.c``,
generator hook) over shared FMI 2.0 and 3.0 layers with continuous states, event
indicators and a co-simulation solver (``native/``), a pythonfmu slave (``python/``),
and one builder driven by the registry of the models (:mod:`.build`, :mod:`.registry`):

    from tubefold.fmu_src.build import build_fmu
    build_fmu("dist", "TubeKink", kind="native", fmi_version=3)   # dist/TubeKinkNative.fmu

It is importable under this one name: the folder ``fmu_src/`` of a source checkout is
installed as ``tubefold.fmu_src`` (pyproject.toml), and importing it as ``fmu_src``
fails with a message rather than giving a second copy of every module.
"""
from __future__ import annotations

if __name__ != "tubefold.fmu_src":
    raise ImportError(f"fmu_src is the package tubefold.fmu_src; import it under that name, not as {__name__!r} "
                      "(pip install -e . makes the source checkout's fmu_src/ importable as tubefold.fmu_src)")
