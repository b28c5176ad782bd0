"""TubeKink.fmu: the kink joint law of tubefold as an FMI 2.0 co-simulation FMU.

``build_fmu(out_dir="dist") -> Path`` builds ``out_dir/TubeKink.fmu`` (see
``python/build.py`` and ``README.md``).  ``python/tubekink_slave.py`` is the FMU's
Python entry point; it is copied into the FMU and never imported from here.
"""
from __future__ import annotations

__all__ = ["build_fmu"]


def build_fmu(out_dir="dist", **kwargs):
    """Build ``out_dir/TubeKink.fmu`` and return its path (see :func:`.python.build.build_fmu`)."""
    from .python.build import build_fmu as _build

    return _build(out_dir, **kwargs)
