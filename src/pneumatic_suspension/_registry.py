"""Config families chosen by a tag: controllers by ``name``, vehicles and actuators by
``model``.

A family is a pydantic base class deriving from :class:`RegisteredConfig` with its own
``registry`` (tag -> class), the name of its tag field and a default tag. A scenario's
table of that family (``[controller]``, ``[vehicle]``, ``[actuator]``) is validated as
the registered class its tag names (:func:`config_from_data`); the schema walkers
(:mod:`._schema`, ``scenario.check_scenario_field``) expand a family to its registered
classes the same way.
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

from pydantic import BaseModel, ConfigDict

C = TypeVar("C", bound="RegisteredConfig")


class RegisteredConfig(BaseModel):
    """Base of a config family (module docstring). A family base sets ``registry``
    (its own dict), ``tag`` (the field that names the member), ``family`` (for messages)
    and ``default_tag`` (the member a table without the tag is)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    registry: ClassVar[dict[str, type[Any]]] = {}
    tag: ClassVar[str] = "name"
    family: ClassVar[str] = "config"
    default_tag: ClassVar[str | None] = None
    hint: ClassVar[str] = ""  # appended to the unknown-tag message

    @classmethod
    def tag_default(cls) -> Any:
        """The default of this class's tag field (its ``Literal`` value), or None."""
        field = cls.model_fields.get(cls.tag)
        return None if field is None else field.default

    @classmethod
    def register(cls: type[C], member: type[C]) -> type[C]:
        """Add ``member`` (a subclass with a string default on the tag field) to the
        family's registry under that default."""
        tag = member.tag_default()
        if not isinstance(tag, str):
            raise TypeError(f"{member.__name__}.{cls.tag} needs a string default (a Literal)")
        cls.registry[tag] = member
        return member


def family_of(cls: Any) -> type[RegisteredConfig] | None:
    """The family base ``cls`` is (a class that owns a ``registry``), or None."""
    if not (isinstance(cls, type) and issubclass(cls, RegisteredConfig)):
        return None
    return cls if "registry" in vars(cls) else None


def config_from_data(base: type[C], data: Any) -> C:
    """Validate ``data`` (a table, its tag alone, or an instance) as the registered
    member of ``base``'s family its tag names (the default member without one).
    Raises ValueError naming the tag and the valid ones; a bad field raises pydantic's
    ValidationError of the member class."""
    if isinstance(data, base):
        return data
    tag = base.tag
    if isinstance(data, str):
        data = {tag: data}
    if not isinstance(data, dict):
        raise ValueError(f"{base.family} must be a table with a {tag!r}, got {data!r}")
    name = data.get(tag, base.default_tag)
    member = base.registry.get(name) if isinstance(name, str) else None
    if member is None:
        lookup = getattr(base, "lookup", None)
        member = lookup(name) if lookup is not None else None
    if member is None:
        raise ValueError(
            f"{base.family}.{tag} = {name!r} is not a known {base.family}; valid: "
            f"{', '.join(sorted(base.registry))}{base.hint}"
        )
    return member.model_validate(data)
