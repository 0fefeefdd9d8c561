"""Checking the fields of a campaign record read from JSON: one clear error naming file and field.

The records (:mod:`calib.campaign.stage_records`, :mod:`calib.campaign.result_records`) read
a parsed JSON document with these helpers. A missing required key, a value of the wrong type
or a ``schema_version`` this calib does not read raises :class:`RecordError` (``<file>:
<field>: <problem>``); a reader that can go on without the record (the report, ``calib
status``) says what it cannot show and why. A file without ``schema_version`` was written
before the field was added, in the shape of version 1, and is read as version 1.

Examples
--------
>>> text({"stage": "rsm"}, "stage", "decision.json")
'rsm'
>>> text({}, "stage", "decision.json")
Traceback (most recent call last):
...
calib.campaign.record_fields.RecordError: decision.json: stage: missing
>>> check_version({"schema_version": 0}, "summary.json", 1)
Traceback (most recent call last):
...
calib.campaign.record_fields.SchemaVersionError: summary.json was written by schema 0, this calib reads 1
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from calib.errors import InputError

__all__ = ["DocumentRecord", "RecordError", "SchemaVersionError", "check_version", "document", "integer", "mapping",
           "number", "objects", "optional", "strings", "text"]

_MISSING = object()


class RecordError(InputError):
    """A campaign file that does not hold the record it should: names the file and the field."""

    def __init__(self, path: object, field: str, problem: str) -> None:
        super().__init__(f"{path}: {field}: {problem}")
        self.path, self.field, self.problem = str(path), field, problem


class SchemaVersionError(RecordError):
    """A record written by a schema version this calib does not read (older or newer)."""

    def __init__(self, path: object, found: object, current: int) -> None:
        super().__init__(path, "schema_version", f"written by schema {found}, this calib reads {current}")
        self.args = (f"{path} was written by schema {found}, this calib reads {current}",)
        self.found, self.current = found, current


def _kind(value: Any) -> str:
    return "null" if value is None else {dict: "an object", list: "a list", str: "text", bool: "true/false"}.get(
        type(value), type(value).__name__)


def document(data: Any, path: object) -> Mapping[str, Any]:
    """``data`` if it is a JSON object."""
    if not isinstance(data, Mapping):
        raise RecordError(path, "(top level)", f"expected an object, found {_kind(data)}")
    return data


def check_version(data: Mapping[str, Any], path: object, current: int) -> int:
    """The record's ``schema_version`` (``current`` when absent); SchemaVersionError if another."""
    found = data.get("schema_version", current)
    if found != current or isinstance(found, bool):
        raise SchemaVersionError(path, found, current)
    return current


class DocumentRecord:
    """A record that keeps its whole JSON document (``document``) beside the fields it checks.

    A subclass sets ``SCHEMA_VERSION``; :meth:`checked` gives the document of a file of that
    version (or raises), :meth:`to_json` writes it back with its version.
    """

    SCHEMA_VERSION: ClassVar[int]
    document: Mapping[str, Any]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if not isinstance(cls.__dict__.get("SCHEMA_VERSION"), int):
            raise TypeError(f"{cls.__name__}: a DocumentRecord sets SCHEMA_VERSION, the schema it reads and writes")

    def to_json(self) -> dict[str, Any]:
        return {"schema_version": self.SCHEMA_VERSION, **self.document}

    @classmethod
    def checked(cls, data: Any, path: object) -> Mapping[str, Any]:
        """``data`` as a JSON object of this record's ``schema_version`` (RecordError if not)."""
        data = document(data, path)
        check_version(data, path, cls.SCHEMA_VERSION)
        return data


def _get(data: Mapping[str, Any], key: str, path: object, required: bool) -> Any:
    value = data.get(key, _MISSING)
    if value is _MISSING:
        if required:
            raise RecordError(path, key, "missing")
        return None
    return value


def text(data: Mapping[str, Any], key: str, path: object, required: bool = True) -> str | None:
    """A string field (None when optional and absent or null)."""
    value = _get(data, key, path, required)
    if value is None and not required:
        return None
    if not isinstance(value, str):
        raise RecordError(path, key, f"expected text, found {_kind(value)}")
    return value


def number(data: Mapping[str, Any], key: str, path: object, required: bool = False) -> float | int | None:
    """A number field; null (a value that was NaN or infinite) and absence are None."""
    value = _get(data, key, path, required)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RecordError(path, key, f"expected a number, found {_kind(value)}")
    return value


def integer(data: Mapping[str, Any], key: str, path: object, required: bool = False) -> int | None:
    """A whole-number field (None when absent or null)."""
    value = number(data, key, path, required)
    if value is not None and not isinstance(value, int):
        raise RecordError(path, key, f"expected a whole number, found {value!r}")
    return value


def mapping(data: Mapping[str, Any], key: str, path: object, required: bool = False) -> Mapping[str, Any] | None:
    """An object field (None when absent or null)."""
    value = _get(data, key, path, required)
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise RecordError(path, key, f"expected an object, found {_kind(value)}")
    return value


def objects(data: Mapping[str, Any], key: str, path: object, required: bool = False) -> tuple[Mapping[str, Any], ...]:
    """A list of objects (empty when absent or null)."""
    value = _get(data, key, path, required)
    if value is None:
        return ()
    if not isinstance(value, list):
        raise RecordError(path, key, f"expected a list, found {_kind(value)}")
    for i, entry in enumerate(value):
        if not isinstance(entry, Mapping):
            raise RecordError(path, f"{key}[{i}]", f"expected an object, found {_kind(entry)}")
    return tuple(value)


def strings(data: Mapping[str, Any], key: str, path: object, required: bool = False) -> tuple[str, ...] | None:
    """A list of strings (None when absent or null)."""
    value = _get(data, key, path, required)
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise RecordError(path, key, f"expected a list of text, found {_kind(value)}")
    return tuple(value)


def optional(data: Mapping[str, Any], key: str) -> Any:
    """A field passed on as it is (None when absent)."""
    return data.get(key)
