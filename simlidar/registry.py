"""Registries of kinds: ``type`` -> class, in the spirit of Mitsuba's plugin dictionaries.

A config names a kind by its ``type`` (``pattern: {type: risley, ...}``, ``platform: {type:
linear, ...}``). Each kind is one class that carries everything about it:

- ``type``: its name in configs and files;
- ``Section``: its config schema (a ``simlidar.schema.Schema`` with ``type: Literal[...]``),
  validated when the config is (``Registry.field``: a pydantic field type that dispatches on
  ``type``, so errors name the kind's own keys: ``pattern.lines: expected ...``);
- how it is built from the validated section and how it is recorded in files (each registry
  says which methods, e.g. ``simlidar.platform.PLATFORMS``).

A new kind is one module whose class is decorated with ``@REGISTRY.register``; nothing else
changes (``tests/test_registry.py`` registers small kinds of its own and runs them end to end).
"""

from __future__ import annotations

from typing import Annotated, Any, Generic, TypeVar, Union

from pydantic import PlainValidator, ValidationError, ValidationInfo
from pydantic_core import PydanticCustomError

from simlidar.errors import fail
from simlidar.schema import describe

T = TypeVar("T")


class Registry(Generic[T]):
    """The kinds of one concept (``what``: "scan pattern", "platform"), by ``type``."""

    def __init__(self, what: str):
        self.what = what
        self._kinds: dict[str, type] = {}

    def register(self, kind: type[T]) -> type[T]:
        """Add ``kind`` (a class with ``type`` and ``Section``); usable as a class decorator."""
        name = getattr(kind, "type", None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"a {self.what} kind needs a class attribute 'type' (its name in configs)")
        if name in self._kinds and self._kinds[name] is not kind:
            raise ValueError(f"{self.what} type {name!r} is already registered ({self._kinds[name].__qualname__})")
        self._kinds[name] = kind
        return kind

    def unregister(self, name: str) -> None:
        self._kinds.pop(name, None)

    def __getitem__(self, name: str) -> type[T]:
        try:
            return self._kinds[name]
        except KeyError:
            raise KeyError(f"unknown {self.what} type {name!r}; expected one of {', '.join(self.types)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    @property
    def types(self) -> tuple[str, ...]:
        return tuple(self._kinds)

    def validate_section(self, data: Any, context: dict | None = None) -> Any:
        """``data`` validated by its kind's ``Section`` (the section model: dumped with its
        parent, "as written" where the parent dumps unset fields out); a pydantic error naming
        the offending key otherwise."""
        if not isinstance(data, dict):
            raise PydanticCustomError("field", "expected a mapping with a 'type' ({types})", {"types": ", ".join(self.types)})
        name = data.get("type")
        if name is None:
            raise PydanticCustomError("field", "one of {types} (required field missing)",
                                      {"key": "type", "types": ", ".join(self.types)})
        if name not in self._kinds:
            raise PydanticCustomError("field", "expected one of {types}, found {found}",
                                      {"key": "type", "types": ", ".join(self.types), "found": repr(name)})
        try:
            section = self._kinds[name].Section.model_validate(data, context=context)
        except ValidationError as e:
            loc, text = describe(e)  # the section's first error, named by its own key
            raise PydanticCustomError("field", "{text}", {"key": ".".join(map(str, loc)), "text": text}) from None
        return section

    def parse(self, data: Any, source: str, context: dict | None = None) -> Any:
        """``data`` validated by its kind's ``Section`` at an edge other than a config file (a
        command-line option, a caller's mapping): a one-line ``SimlidarError`` naming the key
        (``source: key: expected ...``) otherwise."""
        try:
            return self.validate_section(data, context)
        except PydanticCustomError as e:
            raise fail(source, (e.context or {}).get("key"), e.message()) from None

    def field(self) -> Any:
        """A pydantic field type: a mapping validated by its kind's ``Section`` (the validation
        context, e.g. a config's ``base_dir``, passed on); its JSON Schema (for editors) is the
        union of the sections registered when the field is made."""
        def check(value: Any, info: ValidationInfo) -> Any:
            if isinstance(value, tuple(k.Section for k in self._kinds.values())):
                return value  # already validated (a model copied with its sections)
            return self.validate_section(value, info.context)

        sections = tuple(k.Section for k in self._kinds.values())
        shown = Union[sections] if len(sections) > 1 else sections[0] if sections else dict
        return Annotated[Any, PlainValidator(check, json_schema_input_type=shown)]
