"""The JSON Schemas shipped in ``gaitfix/schemas/`` (the project's ``schemas/``).

A schema is named by its file name without ``.schema.json``:
``load_schema("gait_sample")`` reads ``gaitfix/schemas/gait_sample.schema.json``.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any

import jsonschema

from gaitfix.errors import InputError

SUFFIX = ".schema.json"


def _file_name(name: str) -> str:
    return name if name.endswith(SUFFIX) else name + SUFFIX


def schema_text(name: str) -> str:
    """The schema file's text, exactly as shipped.

    Args:
        name: Schema name, e.g. ``"gait_sample"``.

    Raises:
        FileNotFoundError: If gaitfix ships no such schema.
    """
    return (resources.files("gaitfix") / "schemas" / _file_name(name)).read_text(encoding="utf-8")


@functools.cache
def load_schema(name: str) -> dict[str, Any]:
    """The schema ``name`` as a dict (cached; do not modify it).

    Args:
        name: Schema name, e.g. ``"gait_sample"`` or ``"report"``.
    """
    return json.loads(schema_text(name))


@functools.cache
def _validator(name: str) -> jsonschema.protocols.Validator:
    schema = load_schema(name)
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)
    cls.check_schema(schema)
    return cls(schema)


def _where(error: jsonschema.ValidationError) -> str:
    path = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)
    return path.lstrip(".") or "(top level)"


def validate(instance: Any, name: str, source: str = "<input>") -> None:
    """Check ``instance`` against the schema ``name``.

    Args:
        instance: Decoded JSON (dicts, lists, numbers, strings).
        name: Schema name, e.g. ``"gait_sample"``.
        source: File name for the error message.

    Raises:
        InputError: ``"<source>: key <path>: <reason>"`` for the first
            (most relevant) violation.
    """
    error = jsonschema.exceptions.best_match(_validator(name).iter_errors(instance))
    if error is not None:
        raise InputError(f"{source}: key {_where(error)}: {error.message} (schema {name})")
