"""Every field a study file can set has a description (the field reference and the JSON
Schema are made from them): the study's own sections and every registered plugin's
``Config``, recursively through nested models (regions, sizes, triggers, ...).

The one exception is a tag: a field whose type is a single literal that is also its
default (``type: Literal["plane"] = "plane"``, ``shape``, ``kind``). It selects the model
of a tagged union and is described by the model itself.
"""

from __future__ import annotations

import typing

from pydantic import BaseModel, Field
from pydantic.fields import FieldInfo

from granflow.io.study import study_model
from granflow.plugin.registry import load_registry


def _models(annotation: typing.Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation refers to (through unions, lists, dicts, ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out += _models(arg)
    return out


def _is_tag(info: FieldInfo) -> bool:
    args = typing.get_args(info.annotation)
    return (typing.get_origin(info.annotation) is typing.Literal and len(args) == 1
            and info.default == args[0])


def undescribed(model: type[BaseModel], where: str,
                seen: set[type[BaseModel]] | None = None) -> list[str]:
    """``where.field (module.Model)`` of every field of ``model`` and the models nested
    in it that has no description."""
    seen = set() if seen is None else seen
    if model in seen:
        return []
    seen.add(model)
    missing = []
    for name, info in model.model_fields.items():
        if not (info.description and info.description.strip()) and not _is_tag(info):
            missing.append(f"{where}.{name} ({model.__module__}.{model.__qualname__})")
        for sub in _models(info.annotation):
            missing += undescribed(sub, f"{where}.{name}", seen)
    return missing


def test_the_walker_finds_a_missing_description():
    class Inner(BaseModel):
        kind: typing.Literal["a"] = "a"
        bare: float = 1.0

    class Outer(BaseModel):
        ok: int = Field(0, description="described")
        nested: list[Inner | None] = Field([], description="described")

    assert undescribed(Outer, "outer") == [
        f"outer.nested.bare ({__name__}.{Inner.__qualname__})"]


def test_every_study_field_has_a_description():
    missing = undescribed(study_model(), "study")
    assert not missing, "fields without a description:\n  " + "\n  ".join(missing)


def test_every_plugin_config_field_has_a_description():
    missing = []
    for plugin in load_registry().all():
        missing += undescribed(plugin.cls.Config, f"{plugin.kind}:{plugin.name}")
    assert not missing, "fields without a description:\n  " + "\n  ".join(missing)
