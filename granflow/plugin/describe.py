"""Plain-text help for a plugin's Config, read from the pydantic model itself.

``granflow plugins NAME`` prints it: every field with its type, default, unit and
description, nested models (regions, size distributions, triggers) indented below the
field that holds them. Everything comes from ``model_fields``, so the help cannot drift
from what a study file accepts.

The unit is the field's ``json_schema_extra["unit"]`` when it has one, else the first
``[...]`` of its description (the convention of granflow's descriptions: "inner radius
[m]").
"""

from __future__ import annotations

import re
import types
import typing
from typing import Any

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

_UNIT = re.compile(r"\[([^\[\],\d'\"][^\[\],]*)\]")

_BOUNDS = ((annotated_types.Gt, ">", "gt"), (annotated_types.Ge, ">=", "ge"),
           (annotated_types.Lt, "<", "lt"), (annotated_types.Le, "<=", "le"))


def _constraints(metadata: list[Any]) -> list[str]:
    """``> 0``, ``<= 1`` ... for the bounds among a field's or an Annotated's metadata."""
    out = []
    for m in metadata:
        for kind, sign, attr in _BOUNDS:
            if isinstance(m, kind):
                out.append(f"{sign} {getattr(m, attr)!r}")
    return out


def type_text(annotation: Any) -> str:
    """A readable type: ``float``, ``tuple[float, float, float]``, ``BoxRegion |
    CylinderRegion``, ``"normal" | "diameter"`` (Literal), ``float > 0`` (constraints of
    Annotated types)."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if annotation is type(None):
        return "null"
    if origin is typing.Annotated:
        base = type_text(args[0])
        bounds = _constraints(list(args[1:]))
        return f"{base} {' '.join(bounds)}" if bounds else base
    if origin is typing.Literal:
        return " | ".join(repr(a) if not isinstance(a, str) else f'"{a}"' for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_text(a) for a in args)
    if origin is not None:
        name = getattr(origin, "__name__", str(origin))
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return f"tuple[{type_text(args[0])}, ...]"
        return f"{name}[{', '.join(type_text(a) for a in args)}]" if args else name
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation)


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation refers to, in order, each once."""
    found: list[type[BaseModel]] = []

    def walk(a: Any) -> None:
        if isinstance(a, type) and issubclass(a, BaseModel):
            if a not in found:
                found.append(a)
            return
        for sub in typing.get_args(a):
            walk(sub)

    walk(annotation)
    return found


def first_paragraph(cls: type) -> str:
    """The first paragraph of a class's own docstring, on one line."""
    doc = (cls.__dict__.get("__doc__") or "").strip()
    return " ".join(line.strip() for line in doc.split("\n\n")[0].splitlines())


def unit_of(field: FieldInfo) -> str:
    extra = field.json_schema_extra
    if isinstance(extra, dict) and extra.get("unit"):
        return str(extra["unit"])
    match = _UNIT.search(field.description or "")
    return match.group(1).strip() if match else ""


def default_text(field: FieldInfo) -> str:
    if field.is_required():
        return "required"
    if field.default_factory is not None:
        try:
            value = field.default_factory()  # type: ignore[call-arg]
        except TypeError:
            return "computed"
    else:
        value = field.default
    if value is PydanticUndefined:
        return "required"
    if isinstance(value, BaseModel):
        value = value.model_dump()
    return repr(value)


def field_lines(model: type[BaseModel], indent: str = "  ",
                _shown: set[type] | None = None) -> list[str]:
    """One block per field of ``model``: ``name: type = default [unit]`` and the
    description below it; nested models indented under the field (a model shown once
    is named again as "as above", which also ends recursive models)."""
    lines: list[str] = []
    shown = {model} if _shown is None else _shown
    for name, field in model.model_fields.items():
        type_ = type_text(field.annotation)
        bounds = _constraints(field.metadata)
        if bounds:
            type_ += " " + " ".join(bounds)
        # the key a study file uses (``from`` for a field named ``from_``)
        key = field.validation_alias if isinstance(field.validation_alias, str) else (
            field.alias or name)
        head = f"{indent}{key}: {type_}"
        default = default_text(field)
        head += " (required)" if default == "required" else f" = {default}"
        unit = unit_of(field)
        if unit:
            head += f"  [{unit}]"
        lines.append(head)
        if field.description:
            lines.append(f"{indent}    {field.description}")
        for m in _models_in(field.annotation):  # a union's alternatives in turn
            if m in shown:
                lines.append(f"{indent}    {m.__name__}: as above")
                continue
            shown.add(m)
            doc = first_paragraph(m)
            lines.append(f"{indent}    {m.__name__}" + (f": {doc}" if doc else ""))
            lines += field_lines(m, indent + "      ", shown)
    return lines
