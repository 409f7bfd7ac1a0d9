"""The one configuration mechanism: strict pydantic models, validated once at the edge.

Every file the project reads (generation configs, sensor YAML, scene YAML) is parsed into a
``Schema`` model: unknown keys are refused with the nearest valid names, types are strict (no
truthy strings, no fractional integers), NaN and inf are refused, and each error becomes one
``SimlidarError`` line naming the file, the dotted path of the field, what was expected and what
was found::

    configs/x.yaml: simulation.block_colums: unknown field; did you mean block_columns?
    configs/x.yaml: simulation.noise: expected a valid boolean, found 'no'

Why pydantic v2 (not msgspec): its error records carry the exact location, the offending input
and the constraint, which is what a one-line message needs; ``extra="forbid"`` + ``strict``
reject the silent coercions YAML invites; and JSON Schema comes for free for editors.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Annotated, Any, ClassVar

from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError, ValidationInfo, model_validator
from pydantic_core import PydanticCustomError

from simlidar.errors import SimlidarError, fail
from simlidar.limits import read_yaml  # noqa: F401 (the one YAML file reader; bounded)

# tags of discriminated unions (placement and scene-object types): pydantic puts the tag into an
# error's location; a user thinks of ``placements[0].from``, not ``placements[0].line.from``
UNION_TAGS: set[str] = set()
UNION_FIELDS: set[str] = set()  # fields (not list items) holding such a union, e.g. a sensor's ``platform``
_TYPE_LABELS = {"float", "int", "str", "bool", "list", "dict"}  # union members pydantic names in a location


class Schema(BaseModel):
    """Base of every config model: unknown keys refused (with suggestions), strict types, finite
    numbers, immutable after validation. Field names are the YAML keys (aliases where a key is a
    Python keyword)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)
    moved: ClassVar[dict[str, str]] = {}  # retired keys -> where their setting lives (the error names it)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            names = sorted(f.alias or n for n, f in cls.model_fields.items())
            for key in data:
                if key in cls.moved:
                    raise PydanticCustomError("unknown_key", "not a field here; {hint}", {"key": str(key), "hint": cls.moved[key]})
                if key not in names:
                    close = difflib.get_close_matches(str(key), names, n=2, cutoff=0.6)
                    hint = f"did you mean {' or '.join(close)}?" if close else f"expected one of {', '.join(names)}"
                    raise PydanticCustomError("unknown_key", "unknown field; {hint}", {"key": str(key), "hint": hint})
        return data


def _against_config(path: str, info: ValidationInfo) -> str:
    """A relative path resolved against the config file's folder (the validation context's
    ``base_dir``, set by ``validate``); absolute paths, or no ``base_dir``, as they are."""
    base = (info.context or {}).get("base_dir")
    if base is not None and not Path(path).is_absolute():
        return str((Path(base) / path).resolve())
    return path


# a path written in a config file: relative to that file's folder
ConfigPath = Annotated[str, AfterValidator(_against_config)]


def field_error(field: str, message: str) -> PydanticCustomError:
    """An error about ``field`` of the model being validated (for cross-field checks in validators); a
    dotted ``field`` names a key of a nested section (``beam.divergence_mrad``)."""
    return PydanticCustomError("field", message, {"key": field})


def dotted(loc: tuple | list) -> str:
    """('simulation', 'block_columns') -> 'simulation.block_columns'; list indices as [i]."""
    out = ""
    parts = list(loc)
    for i, p in enumerate(parts):
        if isinstance(p, str) and p in UNION_TAGS and i > 0 and (isinstance(parts[i - 1], int) or parts[i - 1] in UNION_FIELDS):
            continue
        if isinstance(p, str) and p.isdigit():  # an index named in a field error's dotted key
            p = int(p)
        elif isinstance(p, str) and (p in _TYPE_LABELS or not p.isidentifier()):  # e.g. 'constrained-float'
            continue
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _found(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _expected(err: dict) -> str:
    msg = err["msg"]
    for prefix in ("Input should be ", "Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if err["type"] == "missing":
        return "a value (required field missing)"
    if "valid dictionary" in msg:
        return "a mapping of fields"
    return msg[0].lower() + msg[1:] if msg else msg


def schema_error(source: str, error: ValidationError) -> SimlidarError:
    """The first error of ``error`` as one line: ``source: dotted.path: expected ..., found ...``."""
    loc, text = describe(error)
    return fail(source, dotted(loc) or None, text)


def describe(error: ValidationError) -> tuple[list, str]:
    """The first error of ``error``: its location (keys and list indices) and what was expected."""
    err = error.errors(include_url=False)[0]
    loc, kind = list(err["loc"]), err["type"]
    ctx = err.get("ctx") or {}
    found = _found(err.get("input"))
    if kind in ("unknown_key", "field") and "key" in ctx:
        loc.extend(str(ctx["key"]).split(".") if kind == "field" else [ctx["key"]])  # a field error may name a section's key
    if kind == "unknown_key":
        text = _expected(err)
    elif kind in ("union_tag_invalid", "union_tag_not_found"):
        loc.append(str(ctx.get("discriminator", "type")).strip("'"))
        text = (f"expected one of {ctx.get('expected_tags')}, found {ctx.get('tag')!r}" if kind == "union_tag_invalid"
                else "a value (required field missing)")  # fmt: skip
    elif kind in ("too_short", "too_long"):
        bound = f"at least {ctx.get('min_length')}" if kind == "too_short" else f"at most {ctx.get('max_length')}"
        text = f"expected {bound} item(s), found {found}"
    elif kind in ("missing", "field"):
        text = _expected(err)
    else:
        text = f"expected {_expected(err)}, found {found}"
    return loc, text


def validate(model: type[Schema], data: Any, source: str, **context: Any) -> Schema:
    """``model`` validated from ``data`` (a parsed YAML mapping), or a one-line SimlidarError."""
    if not isinstance(data, dict):
        raise fail(source, None, f"expected a mapping of fields at the top level, found {_found(data)}")
    try:
        return model.model_validate(data, context=context or None)
    except ValidationError as e:
        raise schema_error(source, e) from None
