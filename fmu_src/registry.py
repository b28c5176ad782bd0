"""The registry of the family's models: what ``tubefold build-fmu`` can build.

``MODELS`` maps each model's name to its :class:`~.spec.ModelSpec`
(``fmu_src/models/<Name>/__init__.py`` defines it).  :func:`model` finds one by its name
or by the modelIdentifier of one of its FMUs (``TubeKinkNative`` -> TubeKink);
:func:`products` are the models ``tubefold build-fmu`` builds when none is named (the
test and benchmark models are registered but not products).
"""
from __future__ import annotations

from .models import SpringDamper, TubeGas, TubeGasTrivial, TubeKink, TubeKinkTrivial
from .spec import ModelSpec

__all__ = ["MODELS", "model", "products", "kind_of"]

MODELS: dict[str, ModelSpec] = {spec.name: spec for spec in (TubeKink.SPEC, TubeGas.SPEC, SpringDamper.SPEC,
                                                       TubeKinkTrivial.SPEC, TubeGasTrivial.SPEC)}


def model(name: str) -> ModelSpec:
    """The model called ``name``, or whose FMU's modelIdentifier is ``name``; ValueError
    naming the known ones otherwise."""
    if name in MODELS:
        return MODELS[name]
    for spec in MODELS.values():
        if name in spec.identifiers.values():
            return spec
    known = ", ".join(f"{s.name} ({', '.join(f'{i}.fmu' for i in s.identifiers.values())})" for s in MODELS.values())
    raise ValueError(f"unknown model {name!r}: the registered models are {known}")


def kind_of(name: str) -> str | None:
    """The kind of FMU a modelIdentifier ``name`` names (None for a model's name)."""
    for spec in MODELS.values():
        for kind, ident in spec.identifiers.items():
            if ident == name and name != spec.name:
                return kind
    return None


def products() -> list[ModelSpec]:
    """The models built when none is named."""
    return [spec for spec in MODELS.values() if spec.product]
