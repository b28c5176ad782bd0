"""The one builder of the family: a registered model, a kind of FMU, an FMI version.

    build_fmu(out_dir, model="TubeKink", kind="native", fmi_version=2) -> Path
    build_fmus(models=(), kinds=None, fmi_version=2, out_dir=None) -> list[Path]

(behind ``tubefold build-fmu [MODEL ...] [--kind native|python] [--fmi-version 2|3]
[--out DIR]``).  The kinds:

- ``native``: the model's C behind the shared FMI 2.0 / 3.0 layers
  (:func:`.native.build.build_native_fmu`): ``<Name>Native.fmu`` or the name the model
  gives it (TubeKinkNative.fmu);
- ``python``: the pythonfmu slave (:func:`.python.build.build_fmu`; FMI 2.0
  co-simulation only): TubeKink.fmu.

Without ``out_dir`` an FMU goes to dist/ (FMI 2.0) or dist/fmi3/ (FMI 3.0).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

from .registry import kind_of, model, products
from .spec import ModelSpec

__all__ = ["build_fmu", "build_fmus", "kinds_of", "FMI_VERSIONS"]

#: The FMI versions of each kind.
FMI_VERSIONS = {"native": (2, 3), "python": (2,)}


def kinds_of(spec: ModelSpec, fmi_version: int) -> list[str]:
    """The kinds of FMU the model has in ``fmi_version``."""
    return [k for k in spec.identifiers if fmi_version in FMI_VERSIONS[k]]


def build_fmu(out_dir: str | Path | None = None, model_name: str = "TubeKink", *, kind: str = "native",
              fmi_version: int = 2, **options) -> Path:
    """Build the ``kind`` FMU of the model ``model_name`` (a name of the registry, or an
    FMU's modelIdentifier) into ``out_dir`` and return its path.  ``options`` go to the
    kind's builder (native: ``platforms``, ``require``, ``cc``, and the model's generator
    options; both TubeKink kinds: ``tolerance``).  ValueError for an unknown model, a
    kind the model lacks or a version the kind lacks."""
    spec = model(model_name)
    spec.identifier(kind)
    if fmi_version not in FMI_VERSIONS.get(kind, ()):
        raise ValueError(f"{spec.identifier(kind)}.fmu (--kind {kind}) is FMI "
                         f"{' and '.join(f'{v}.0' for v in FMI_VERSIONS[kind])} only, not {fmi_version}.0")
    if kind == "native":
        from .native.build import build_native_fmu

        return build_native_fmu(spec, out_dir, fmi_version=fmi_version, **options)
    from .python.build import build_fmu as build_python  # pythonfmu: imported only when asked for

    if spec.name != "TubeKink":  # pragma: no cover - the registry has no other python slave
        raise ValueError(f"{spec.name} has no pythonfmu builder")
    return build_python(out_dir if out_dir is not None else "dist", **options)


def build_fmus(models: Sequence[str] = (), kinds: Iterable[str] | None = None, fmi_version: int = 2,
               out_dir: str | Path | None = None, **options) -> list[Path]:
    """Build every FMU asked for: each model of ``models`` (default: the registry's
    products) in each of ``kinds`` (default: each kind the model has in ``fmi_version``;
    an FMU name such as TubeKinkNative selects its own kind).  ValueError before anything
    is built if a model or kind is unknown or lacks the version."""
    jobs: list[tuple[str, str]] = []
    for name in models or [s.name for s in products()]:
        spec = model(name)
        own = kind_of(name)
        wanted = [own] if own else (list(kinds) if kinds is not None else kinds_of(spec, fmi_version))
        for kind in wanted:
            if own and kinds is not None and own not in kinds:
                raise ValueError(f"{name} is the {own} FMU of {spec.name}, not --kind {', '.join(kinds)}")
            spec.identifier(kind)
            if fmi_version not in FMI_VERSIONS.get(kind, ()):
                raise ValueError(f"{spec.identifier(kind)}.fmu (--kind {kind}) is FMI "
                                 f"{' and '.join(f'{v}.0' for v in FMI_VERSIONS[kind])} only, not "
                                 f"{fmi_version}.0")
            jobs.append((spec.name, kind))
        if not wanted:
            raise ValueError(f"{spec.name} has no FMU in FMI {fmi_version}.0")
    return [build_fmu(out_dir, name, kind=kind, fmi_version=fmi_version, **options) for name, kind in jobs]
