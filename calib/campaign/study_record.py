"""``study.json`` as the report reads it: the study's name, material, rig, target, factors, stages.

The campaign writes ``study.json`` from :meth:`calib.campaign.study.Study.to_dict` (the
study-file layout, paths absolute); :class:`StudyRecord` checks its ``schema_version`` and
the shape of the tables the report shows, and reads the older shapes a report still meets:
``study`` fields at the top level, the rig as its name, factors and materials as a list or a
table of name -> fields, stage options at the top level. ``document`` is the whole file.

Examples
--------
>>> s = StudyRecord.from_json({"study": {"name": "rice"}, "rig": "cylinder_lift",
...                            "factors": {"restitution_pp": {"low": 0.1, "high": 0.7}}}, "study.json")
>>> s.name, s.rig_name, s.factors[0]["name"], s.target
('rice', 'cylinder_lift', 'restitution_pp', {'value': None})
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from calib.campaign.layout import SEQUENTIAL_STAGE, STAGES
from calib.campaign.record_fields import DocumentRecord, mapping
from calib.campaign.study import STUDY_SCHEMA_VERSION

__all__ = ["StudyRecord", "as_records"]


def as_records(value: Any) -> list:
    """A list of records from a list, a table of name -> record, or a single record."""
    if value is None:
        return []
    if isinstance(value, list):
        return value
    if isinstance(value, Mapping) and value and all(isinstance(v, Mapping) for v in value.values()):
        return [{"name": k, **v} for k, v in value.items()]
    return [value]


def _table(data: Mapping[str, Any], key: str) -> Mapping[str, Any] | None:
    """``data[key]`` if it is an object (the study-file layout), else None (an older shape)."""
    value = data.get(key)
    return value if isinstance(value, Mapping) else None


@dataclass(frozen=True)
class StudyRecord(DocumentRecord):
    """The resolved study of a study folder (``study.json``)."""

    SCHEMA_VERSION: ClassVar[int] = STUDY_SCHEMA_VERSION

    meta: Mapping[str, Any]
    materials: tuple[Mapping[str, Any], ...]
    rig: Mapping[str, Any] | None
    rig_name: Any
    fidelity: Any
    factors: tuple[Mapping[str, Any], ...]
    target: Mapping[str, Any]
    fixed: Mapping[str, Any]
    stages: Mapping[str, Any]
    input_hashes: Mapping[str, Any] | None
    document: Mapping[str, Any]

    @property
    def name(self) -> Any:
        return self.meta.get("name")

    @property
    def method(self) -> Any:
        """``[stages] method`` (None in a study.json without the table)."""
        table = _table(self.document, "stages")
        return table.get("method") if table is not None else None

    @classmethod
    def from_json(cls, data: Any, path: object) -> StudyRecord:
        data = cls.checked(data, path)
        rig = _table(data, "rig")
        materials = as_records(data.get("materials")) or as_records(data.get("material"))
        factors = tuple({"name": str(f.get("name")), **{k: f.get(k) for k in ("low", "high", "hold", "label")}}
                        for f in as_records(data.get("factors")) if isinstance(f, Mapping))
        stages = _table(data, "stages")
        return cls(
            meta=data if _table(data, "study") is None else data["study"],
            materials=tuple(m if isinstance(m, Mapping) else {"name": str(m)} for m in materials),
            rig=rig, rig_name=rig.get("name") if rig is not None else data.get("rig"),
            fidelity=(rig or {}).get("fidelity") or data.get("fidelity"),
            factors=factors,
            target=_table(data, "target") or {"value": data.get("target")},
            fixed=mapping(data, "fixed", path) or {},
            stages=stages if stages is not None else {s: data[s] for s in (*STAGES, SEQUENTIAL_STAGE) if s in data},
            input_hashes=(mapping(data, "resolved", path) or {}).get("input_hashes"),
            document=dict(data),
        )
