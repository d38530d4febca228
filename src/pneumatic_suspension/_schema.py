"""Walking the pydantic configuration models by dotted field names.

What :mod:`.scenario` and the sweeps need to name a field and its valid range in an
error message: the fields of a model (or pydantic dataclass), the model classes an
annotation admits (unions, ``Annotated``, tagged unions), the location of a validation
error as a dotted name, and the valid range a field's constraints give.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping
from typing import Any

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from ._registry import family_of


def fields_of(cls: Any) -> dict[str, FieldInfo] | None:
    """The pydantic fields of a model or pydantic dataclass (None for anything else)."""
    if isinstance(cls, type) and issubclass(cls, BaseModel):
        return dict(cls.model_fields)
    fields = getattr(cls, "__pydantic_fields__", None)
    return dict(fields) if isinstance(fields, dict) else None


_UNIONS = (typing.Union, types.UnionType, typing.Annotated)


def models_in(annotation: Any) -> list[Any]:
    """The model classes an annotation admits (``A | B | None`` -> ``[A, B]``, also
    through ``Annotated``)."""
    if typing.get_origin(annotation) in _UNIONS:
        return [m for arg in typing.get_args(annotation) for m in models_in(arg)]
    return [annotation] if fields_of(annotation) is not None else []


def is_open(annotation: Any) -> bool:
    """Whether an annotation takes any keys below it (``Any``, a ``dict``/``Mapping``)."""
    if annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin in _UNIONS:
        return any(is_open(arg) for arg in typing.get_args(annotation))
    return origin in (dict, Mapping)


def tag_of(cls: Any) -> Any:
    fields = fields_of(cls) or {}
    tag = fields.get("type") or fields.get("name")
    return tag.default if tag is not None else None


_TYPE_LABELS = frozenset({"float", "int", "str", "bool", "list", "tuple", "dict", "none"})


def is_member_label(part: str) -> bool:
    """``float``, ``tuple[float, float]``, ``function-after[_check(), X]``: the labels
    pydantic puts into a location for the members of a plain union."""
    return "[" in part or part.lower() in _TYPE_LABELS


def locate(root: Any, loc: tuple[int | str, ...], data: Any) -> tuple[str, FieldInfo | None]:
    """The dotted path of ``loc`` without union tags, and the field it ends on.

    ``data`` (the validated input, if known) names the member of a config family (the
    controller by ``controller.name``, the vehicle and the actuator by their ``model``),
    whose class is chosen by that tag rather than by one in the location.
    """
    shown: list[str] = []
    cls: Any = root
    info: FieldInfo | None = None
    node = data
    i = 0
    while i < len(loc):
        part = loc[i]
        if isinstance(part, str) and is_member_label(part):
            i += 1  # pydantic names the union member it tried: not a field
            continue
        fields = fields_of(cls) if cls is not None else None
        if fields is None or not isinstance(part, str) or part not in fields:
            shown.extend(str(p) for p in loc[i:])
            return ".".join(shown), None
        info = fields[part]
        shown.append(part)
        node = node.get(part) if isinstance(node, Mapping) else None
        models = models_in(info.annotation)
        cls = None
        family = family_of(models[0]) if len(models) == 1 else None
        if family is not None:
            name = node.get(family.tag, family.default_tag) if isinstance(node, Mapping) else node
            cls = family.registry.get(name) if isinstance(name, str) else None
        elif len(models) == 1:
            cls = models[0]
        elif models and i + 1 < len(loc):
            tagged = [m for m in models if tag_of(m) == loc[i + 1]]
            if tagged:  # a discriminated union puts the tag into the location: skip it
                cls = tagged[0]
                i += 1
        i += 1
    return ".".join(shown), info


_BOUNDS: tuple[tuple[type, str, str], ...] = (
    (annotated_types.Gt, "gt", "<"),
    (annotated_types.Ge, "ge", "<="),
)
_UPPER: tuple[tuple[type, str, str], ...] = (
    (annotated_types.Lt, "lt", "<"),
    (annotated_types.Le, "le", "<="),
)


def valid_range(name: str, info: FieldInfo | None) -> str:
    """``"0 < sprung_mass <= 1e+05"`` from a field's bounds ("" if it has none)."""
    if info is None:
        return ""

    def shown(v: Any) -> str:
        return str(v) if isinstance(v, int) else f"{v:.6g}"

    low = high = ""
    for item in info.metadata:
        for kind, attr, op in _BOUNDS:
            if isinstance(item, kind):
                low = f"{shown(getattr(item, attr))} {op} "
        for kind, attr, op in _UPPER:
            if isinstance(item, kind):
                high = f" {op} {shown(getattr(item, attr))}"
    if not (low or high):
        return ""
    return f"valid: {low}{name}{high}"
