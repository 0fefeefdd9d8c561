"""The records a campaign stage writes and the report and ``calib status`` read back.

One frozen dataclass per file: :class:`Decision` (every stage's ``decision.json``),
:class:`ScreeningRecord` (``screening/anova.json``), :class:`FitRecord` (``rsm/fit.json``),
:class:`SequentialRecord` (``sequential/result.json``), and in
:mod:`calib.campaign.solution_records` the optimisation's solutions and the validation
summary. Each has ``to_json()`` (what the stage writes) and ``from_json(data, path)``, which
checks the ``schema_version`` and the fields its readers use and raises
:class:`~calib.campaign.record_fields.RecordError` naming the file and the field. The
screening and fit records are views of :mod:`calib.rsm`'s ``to_dict()`` (the ``calib fit``
contract): they check what the report reads and keep the whole document (``document``) for
the figures drawn from it. The ascent's result is its ``path.csv`` and its decision.
:data:`RECORDS` says which record each stage file holds.

Examples
--------
>>> d = Decision.from_json({"stage": "rsm", "decision": "fit", "reason": "r", "inputs": {}, "outputs": {},
...                         "r2": 0.97}, "stages/rsm/decision.json")
>>> d.details["r2"], Decision.from_json(d.to_json(), "x") == d
(0.97, True)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from calib.campaign.layout import DECISION, SEQUENTIAL_STAGE
from calib.campaign.record_fields import (
    DocumentRecord,
    RecordError,
    check_version,
    document,
    integer,
    mapping,
    objects,
    strings,
    text,
)
from calib.campaign.solution_records import SolutionsRecord, ValidationSummary
from calib.rsm.results import FIT_SCHEMA_VERSION
from calib.sequential.results import SEQUENTIAL_SCHEMA_VERSION

__all__ = ["DECISION_SCHEMA_VERSION", "RECORDS", "Decision", "FitRecord", "ScreeningRecord", "SequentialRecord",
           "record_for"]

DECISION_SCHEMA_VERSION = 1
_DECISION_KEYS = ("schema_version", "stage", "decision", "reason", "inputs", "outputs", "runs_used")


def _hashes(data: Mapping[str, Any], key: str, path: object) -> dict[str, str]:
    found = mapping(data, key, path) or {}
    for name, digest in found.items():
        if not isinstance(digest, str):
            raise RecordError(path, f"{key}.{name}", "expected a SHA-256 as text")
    return dict(found)


@dataclass(frozen=True)
class Decision:
    """``stages/<stage>/decision.json``: what the stage decided, why, from which files.

    ``details`` are the stage's own fields (screening's ``selected``, rsm's ``replication``,
    ...), in the order written; ``runs_used`` is added once the stage's runs are known.
    """

    stage: str
    decision: str
    reason: str | None = None
    inputs: Mapping[str, str] = field(default_factory=dict)
    outputs: Mapping[str, str] = field(default_factory=dict)
    details: Mapping[str, Any] = field(default_factory=dict)
    runs_used: tuple[str, ...] | None = None

    def to_json(self) -> dict[str, Any]:
        data = {"schema_version": DECISION_SCHEMA_VERSION, "stage": self.stage, "decision": self.decision,
                "reason": self.reason, "inputs": dict(self.inputs), "outputs": dict(self.outputs), **self.details}
        if self.runs_used is not None:
            data["runs_used"] = list(self.runs_used)
        return data

    @classmethod
    def from_json(cls, data: Any, path: object) -> Decision:
        data = document(data, path)
        check_version(data, path, DECISION_SCHEMA_VERSION)
        used = strings(data, "runs_used", path)
        return cls(stage=text(data, "stage", path), decision=text(data, "decision", path),
                   reason=text(data, "reason", path, required=False), inputs=_hashes(data, "inputs", path),
                   outputs=_hashes(data, "outputs", path),
                   details={k: v for k, v in data.items() if k not in _DECISION_KEYS}, runs_used=used)

    def with_runs_used(self, run_ids: list[str]) -> Decision:
        """The same decision with ``runs_used`` (sorted)."""
        return Decision(self.stage, self.decision, self.reason, self.inputs, self.outputs, self.details,
                        tuple(sorted(run_ids)))

    def detail(self, key: str) -> Any:
        """One of the stage's own fields (None if it did not write it)."""
        return self.details.get(key)

    def detail_object(self, key: str, path: object) -> Mapping[str, Any] | None:
        """A stage field that is an object (rsm's ``replication``), checked; None if absent."""
        return mapping(self.details, key, path)

    def listed(self) -> list[tuple[str, Any]]:
        """The fields besides stage, decision, reason and files, as written (``runs_used`` last)."""
        return [*self.details.items(), *([("runs_used", list(self.runs_used))] if self.runs_used is not None else [])]


def _factor_records(data: Mapping[str, Any], path: object) -> tuple[Mapping[str, Any], ...]:
    factors = objects(data, "factors", path, required=True)
    for i, f in enumerate(factors):
        text(f, "name", f"{path}: factors[{i}]")
    return factors


@dataclass(frozen=True)
class ScreeningRecord(DocumentRecord):
    """``screening/anova.json`` (:meth:`calib.rsm.ScreeningResult.to_dict`)."""

    SCHEMA_VERSION: ClassVar[int] = FIT_SCHEMA_VERSION

    response: str
    factors: tuple[Mapping[str, Any], ...]
    anova: tuple[Mapping[str, Any], ...]
    effects: tuple[Mapping[str, Any], ...]
    dummy_effects: tuple[Mapping[str, Any], ...]
    significant: tuple[str, ...]
    significance_level: float | None
    document: Mapping[str, Any]

    @classmethod
    def from_json(cls, data: Any, path: object) -> ScreeningRecord:
        data = cls.checked(data, path)
        level = data.get("significance_level")
        if level is not None and (isinstance(level, bool) or not isinstance(level, (int, float))):
            raise RecordError(path, "significance_level", "expected a number")
        return cls(response=text(data, "response", path), factors=_factor_records(data, path),
                   anova=objects(data, "anova", path), effects=objects(data, "effects", path, required=True),
                   dummy_effects=objects(data, "dummy_effects", path),
                   significant=strings(data, "significant", path) or (),
                   significance_level=level, document=dict(data))


@dataclass(frozen=True)
class FitRecord(DocumentRecord):
    """``rsm/fit.json`` (:meth:`calib.rsm.ResponseSurfaceFit.to_dict` with the design's hash)."""

    SCHEMA_VERSION: ClassVar[int] = FIT_SCHEMA_VERSION

    response: str
    model: str | None
    factors: tuple[Mapping[str, Any], ...]
    anova: tuple[Mapping[str, Any], ...]
    removed_terms: tuple[Mapping[str, Any], ...]
    warnings: tuple[str, ...]
    coefficients_coded: Mapping[str, Any]
    coefficients_actual: Mapping[str, Any]
    document: Mapping[str, Any]

    @classmethod
    def from_json(cls, data: Any, path: object) -> FitRecord:
        data = cls.checked(data, path)
        return cls(response=text(data, "response", path), model=text(data, "model", path, required=False),
                   factors=_factor_records(data, path), anova=objects(data, "anova", path),
                   removed_terms=objects(data, "removed_terms", path), warnings=strings(data, "warnings", path) or (),
                   coefficients_coded=mapping(data, "coefficients_coded", path) or {},
                   coefficients_actual=mapping(data, "coefficients_actual", path) or {}, document=dict(data))

    def statistic(self, name: str) -> Any:
        """A fit statistic as written (``r2``, ``adj_r2``, ``press``, ...; None if absent)."""
        return self.document.get(name)


@dataclass(frozen=True)
class SequentialRecord(DocumentRecord):
    """``sequential/result.json`` (:meth:`calib.sequential.SequentialResult.to_dict`)."""

    SCHEMA_VERSION: ClassVar[int] = SEQUENTIAL_SCHEMA_VERSION

    status: str
    message: str
    n_runs: int
    n_validation_runs: int | None
    options: Mapping[str, Any]
    region: Mapping[str, Any]
    recommended: Mapping[str, Any]
    validation: Mapping[str, Any] | None
    document: Mapping[str, Any]

    @classmethod
    def from_json(cls, data: Any, path: object) -> SequentialRecord:
        data = cls.checked(data, path)
        return cls(status=text(data, "status", path), message=text(data, "message", path),
                   n_runs=integer(data, "n_runs", path, required=True),
                   n_validation_runs=integer(data, "n_validation_runs", path),
                   options=mapping(data, "options", path) or {}, region=mapping(data, "region", path) or {},
                   recommended=mapping(data, "recommended", path) or {},
                   validation=mapping(data, "validation", path), document=dict(data))


#: The record each stage JSON file holds (``decision.json`` of every stage is a :class:`Decision`).
RECORDS: dict[tuple[str, str], type] = {
    ("screening", "anova.json"): ScreeningRecord,
    ("rsm", "fit.json"): FitRecord,
    ("optimize", "solutions.json"): SolutionsRecord,
    ("validation", "summary.json"): ValidationSummary,
    (SEQUENTIAL_STAGE, "result.json"): SequentialRecord,
}


def record_for(stage: str, name: str) -> type | None:
    """The record class of ``stages/<stage>/<name>`` (None for a file that is not a record)."""
    return Decision if name == DECISION else RECORDS.get((stage, name))
