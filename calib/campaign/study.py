"""A calibration study: frozen dataclasses that validate themselves (loaded by :mod:`study_file`).

A :class:`Study` holds the material and rig, the measured target, the factors with their
ranges, and the options of each stage. It is never changed after loading; the measured
target of a study given as photographs is filled in with :meth:`Study.with_target_value`.
:meth:`Study.to_dict` is ``study.json``; :meth:`Study.stage_hash` is the fingerprint of the
part of the study a stage depends on (recorded in its ``decision.json``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from calib.campaign.layout import SEQUENTIAL_STAGE, STAGES
from calib.doe import Factor
from calib.errors import StudyError
from calib.values import is_finite_number as _finite

__all__ = [
    "AscentOptions",
    "ExecutionOptions",
    "FactorSpec",
    "OptimizeOptions",
    "RigSpec",
    "RsmOptions",
    "STUDY_SCHEMA_VERSION",
    "ScreeningOptions",
    "Study",
    "TargetSpec",
    "TestSpec",
    "ValidationOptions",
    "result_hash",
]

STUDY_SCHEMA_VERSION = 1


def _need(ok: bool, where: str, problem: str) -> None:
    if not ok:
        raise StudyError(f"{where}: {problem}")


def _whole(value: Any, low: int, high: int) -> bool:
    """A whole number (not a bool) in ``[low, high]``."""
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


#: Upper bounds on the counts of a study (runs, steps, repeats): far above any study in use, and
#: low enough that a typo (an extra few zeros) is an error at load, not a campaign that never ends.
_MAX_COUNT = 1000
_MAX_SEED = 2**63 - 1


def _count(value: Any, where: str, low: int, what: str, high: int = _MAX_COUNT) -> None:
    _need(_whole(value, low, high), where, f"{what} (a whole number from {low} to {high}), got {value!r}")


@dataclass(frozen=True)
class FactorSpec:
    """A rig parameter varied in the study: range ``[low, high]``, value when not varied."""

    name: str
    low: float
    high: float
    hold: float | None = None
    label: str = ""

    def __post_init__(self) -> None:
        where = f"[factors] {self.name}"
        _need(_finite(self.low) and _finite(self.high), where, "low and high must be finite numbers")
        _need(self.low < self.high, where, f"low ({self.low:g}) must be below high ({self.high:g})")
        if self.hold is None:
            object.__setattr__(self, "hold", _tidy((self.low + self.high) / 2.0))
        _need(_finite(self.hold), where, f"hold must be a finite number, got {self.hold!r}")

    @property
    def centre(self) -> float:
        return (self.low + self.high) / 2.0

    def as_factor(self):
        """The :class:`calib.doe.Factor` of this range."""

        return Factor(self.name, self.low, self.high, label=self.label)


@dataclass(frozen=True)
class RigSpec:
    """The rig, its fidelity preset, the parameters fixed for the whole study, the time limit."""

    name: str
    fidelity: str = "default"
    timeout_s: float = 3600.0
    fixed: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _need(_finite(self.timeout_s) and self.timeout_s > 0, "[rig] timeout_s",
              f"must be a positive number of seconds, got {self.timeout_s!r}")


@dataclass(frozen=True)
class TargetSpec:
    """The measured value the response must reach: a value ± sd, or photographs to measure."""

    response: str = "repose_angle_deg"
    value: float | None = None
    sd: float | None = None
    photos: tuple[str, ...] = ()
    px_per_mm: float | None = None
    source: str = ""

    def __post_init__(self) -> None:
        _need(self.value is not None or bool(self.photos), "[target]",
              "give value (the measured target, with sd) or photos (to measure it from)")
        if self.value is not None:
            _need(_finite(self.value), "[target] value", f"must be a finite number, got {self.value!r}")
            if self.is_angle:
                _need(0.0 < self.value < 90.0, "[target] value",
                      f"{self.value:g}° is not a possible angle of repose (it must be above 0 and below 90)")
        if self.sd is not None:
            _need(_finite(self.sd) and self.sd >= 0, "[target] sd", f"must be a number >= 0, got {self.sd!r}")
        if self.px_per_mm is not None:
            _need(_finite(self.px_per_mm) and self.px_per_mm > 0, "[target] px_per_mm", "must be a positive number")

    @property
    def is_angle(self) -> bool:
        """Whether the response is an angle in degrees (then 0 < target < 90)."""
        return "angle" in self.response and self.response.endswith("_deg")


@dataclass(frozen=True)
class TestSpec:
    """One lab test of the material: its rig and its measured target (the main one, or a ``[[tests]]`` entry).

    A study of several tests shares the material and the factors; each test has its own rig
    (fidelity, fixed parameters, time limit) and target, weighed by its sd.
    """

    __test__ = False  # not a pytest test class

    name: str
    rig: RigSpec
    target: TargetSpec

    def to_dict(self) -> dict[str, Any]:
        """The ``[[tests]]`` entry (``study.json``)."""
        target = {k: v for k, v in asdict(self.target).items() if v not in (None, (), "")}
        return {"name": self.name, "rig": {"name": self.rig.name, "fidelity": self.rig.fidelity,
                                           "timeout_s": self.rig.timeout_s},
                "fixed": dict(self.rig.fixed), "target": target}


_MAX_REPLICATES = 20
_REPLICATES_RULE = (f"must be a whole number of runs of every design row, 1 to {_MAX_REPLICATES} "
                    "(each replicate is another seed: another pile)")


#: Upper bound on ``[rsm] max_replicates``: a design run this often is hundreds of runs already.
_MAX_ALLOCATED_REPLICATES = 100


def _replicates_ok(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= _MAX_REPLICATES


@dataclass(frozen=True)
class ScreeningOptions:
    """Plackett-Burman (or full factorial) screening and the rule selecting the factors."""

    design: str = "plackett_burman"
    runs: int = 12
    center_points: int = 0
    alpha: float = 0.05
    top_k: int = 0
    min_factors: int = 3
    max_factors: int = 4
    replicates: int = 1

    def __post_init__(self) -> None:
        _need(_replicates_ok(self.replicates), "[screening] replicates", _REPLICATES_RULE)
        _need(self.design in ("plackett_burman", "factorial"), "[screening] design",
              f"{self.design!r} is not one of plackett_burman, factorial")
        _need(_whole(self.runs, 12, 24) and self.runs in (12, 20, 24), "[screening] runs",
              f"Plackett-Burman designs have 12, 20 or 24 runs, not {self.runs!r}")
        _count(self.center_points, "[screening] center_points", 0, "must be 0 or more")
        _need(_finite(self.alpha) and 0 < self.alpha < 1, "[screening] alpha",
              f"must be between 0 and 1, got {self.alpha!r}")
        _count(self.top_k, "[screening] top_k", 0, "must be 0 (select by alpha) or more")
        _count(self.max_factors, "[screening] max_factors", 1, "must be 1 or more")
        _need(_whole(self.min_factors, 1, self.max_factors), "[screening] min_factors",
              f"must be between 1 and max_factors ({self.max_factors}), got {self.min_factors!r}")


@dataclass(frozen=True)
class AscentOptions:
    """Steepest ascent from the screening effects toward the target."""

    enabled: bool = True
    step: float = 0.5
    step_rule: str = "equal"
    start: str = "edge"
    max_steps: int = 7
    direction: str = "auto"
    replicates: int = 1

    def __post_init__(self) -> None:
        _need(_replicates_ok(self.replicates), "[ascent] replicates", _REPLICATES_RULE)
        _need(_finite(self.step) and self.step > 0, "[ascent] step", "must be a positive coded step")
        _need(self.step_rule in ("equal", "proportional"), "[ascent] step_rule",
              f"{self.step_rule!r} is not equal or proportional")
        _need(self.start in ("edge", "centre"), "[ascent] start", f"{self.start!r} is not edge or centre")
        _need(isinstance(self.enabled, bool), "[ascent] enabled", f"expected true or false, got {self.enabled!r}")
        _count(self.max_steps, "[ascent] max_steps", 3, "must be 3 or more", 100)
        _need(self.direction in ("auto", "ascent", "descent"), "[ascent] direction",
              f"{self.direction!r} is not auto, ascent or descent")


@dataclass(frozen=True)
class RsmOptions:
    """The response-surface design and its fit.

    ``se_target_deg``: after the design's ``replicates`` copies, further whole copies run (a
    batch at a time, the pure-error sd estimated again after each) until the standard error of a
    setting's mean, ``sd / sqrt(copies)``, is at most this (in the response's unit), or the
    design has run ``max_replicates`` times; 0: no precision asked (the default).
    """

    design: str = "bbd"
    center_points: int = 5
    ccd_kind: str = "circumscribed"
    ccd_alpha: str | float = "rotatable"
    model: str = "quadratic"
    reduce: bool = False
    alpha: float = 0.05
    replicates: int = 1
    se_target_deg: float = 0.0
    max_replicates: int = 10

    def __post_init__(self) -> None:
        _need(_replicates_ok(self.replicates), "[rsm] replicates", _REPLICATES_RULE)
        _need(_finite(self.se_target_deg) and self.se_target_deg >= 0, "[rsm] se_target_deg",
              f"must be 0 (no precision asked) or a positive number, got {self.se_target_deg!r}")
        _count(self.max_replicates, "[rsm] max_replicates", 1, "must be the most copies of the design to run",
               _MAX_ALLOCATED_REPLICATES)
        if self.se_target_deg > 0:
            _need(self.max_replicates >= self.replicates, "[rsm] max_replicates",
                  f"must be at least replicates ({self.replicates}), got {self.max_replicates!r}")
            _need(self.replicates >= 2 or self.center_points >= 2, "[rsm] se_target_deg",
                  "needs replicated runs to estimate the pure error from: replicates >= 2 or center_points >= 2")
        _need(self.design in ("bbd", "ccd"), "[rsm] design", f"{self.design!r} is not bbd or ccd")
        _count(self.center_points, "[rsm] center_points", 1, "must be 1 or more (the centre run)")
        _need(self.ccd_kind in ("circumscribed", "inscribed", "face-centred"), "[rsm] ccd_kind",
              f"{self.ccd_kind!r} is not circumscribed, inscribed or face-centred")
        named = ("rotatable", "orthogonal", "spherical", "practical")
        _need((isinstance(self.ccd_alpha, str) and self.ccd_alpha in named)
              or (_finite(self.ccd_alpha) and self.ccd_alpha > 0),
              "[rsm] ccd_alpha",
              f"{self.ccd_alpha!r} is not a positive number or one of {', '.join(named)}")
        _need(self.model in ("linear", "2fi", "quadratic"), "[rsm] model",
              f"{self.model!r} is not linear, 2fi or quadratic")
        _need(isinstance(self.reduce, bool), "[rsm] reduce", f"expected true or false, got {self.reduce!r}")
        _need(_finite(self.alpha) and 0 < self.alpha < 1, "[rsm] alpha", f"must be between 0 and 1, got {self.alpha!r}")


@dataclass(frozen=True)
class OptimizeOptions:
    """How many distinct optimisation solutions to seek."""

    solutions: int = 10
    starts: int = 0

    def __post_init__(self) -> None:
        _count(self.solutions, "[optimize] solutions", 1, "must be 1 or more")
        _count(self.starts, "[optimize] starts", 0, "must be 0 (automatic) or more", 100_000)


@dataclass(frozen=True)
class ValidationOptions:
    """How many of the best solutions are simulated, with how many seeds each.

    ``confirm_repeats``: the chosen solution is then run until it has this many repeats in all
    (liu2025 simulated several solutions, then repeated one five times); 0: no confirmation.
    ``ci_half_width_deg``: the chosen solution is then repeated until the 95 % confidence
    interval of its mean is at most this wide on each side (in the response's unit), or it has
    ``max_repeats`` repeats in all; 0: no precision asked.
    """

    solutions: int = 3
    repeats: int = 5
    confirm_repeats: int = 0
    ci_half_width_deg: float = 0.0
    max_repeats: int = 20

    def __post_init__(self) -> None:
        _count(self.solutions, "[validation] solutions", 1, "must be 1 or more")
        _count(self.repeats, "[validation] repeats", 1, "must be 1 or more")
        _count(self.confirm_repeats, "[validation] confirm_repeats", 0, "must be 0 (no confirmation) or more")
        _need(self.confirm_repeats == 0 or self.confirm_repeats > self.repeats, "[validation] confirm_repeats",
              f"must be 0 (no confirmation) or more than repeats ({self.repeats})")
        _need(_finite(self.ci_half_width_deg) and self.ci_half_width_deg >= 0,
              "[validation] ci_half_width_deg", "must be 0 (no precision asked) or a positive number")
        _count(self.max_repeats, "[validation] max_repeats", 2, "must be 2 or more")
        _need(self.max_repeats >= max(self.repeats, self.confirm_repeats, 2), "[validation] max_repeats",
              f"must be at least repeats ({self.repeats}), confirm_repeats ({self.confirm_repeats}) and 2")


@dataclass(frozen=True)
class StagesOptions:
    """Which method carries the study: the papers' chain or the sequential surrogate search.

    ``classic``: screening -> steepest ascent -> response surface -> optimisation -> validation
    (the papers' workflow). ``sequential``: one stage, :func:`calib.sequential.calibrate_sequential`
    (Gaussian-process surrogate, batches of the worker count, the consistent region as result).
    """

    method: str = "classic"

    def __post_init__(self) -> None:
        _need(self.method in ("classic", "sequential"), "[stages] method",
              f"{self.method!r} is not a method (classic or sequential)")


@dataclass(frozen=True)
class SequentialOptions:
    """Options of the sequential method (``[stages] method = "sequential"``)."""

    budget: int = 15
    relative_tolerance: float = 0.02
    n_sd: float = 2.0
    n_initial: int = 0
    validation_repeats: int = 3

    def __post_init__(self) -> None:
        _count(self.budget, "[sequential] budget", 2, "must be 2 or more runs", 10_000)
        _need(_finite(self.relative_tolerance) and 0 < self.relative_tolerance < 1, "[sequential] relative_tolerance",
              "must be between 0 and 1 (0.02: 2 %)")
        _need(_finite(self.n_sd) and self.n_sd > 0, "[sequential] n_sd", "must be a positive number")
        _need(_whole(self.n_initial, 0, self.budget) and self.n_initial != 1, "[sequential] n_initial",
              "must be 0 (automatic) or between 2 and the budget")
        _count(self.validation_repeats, "[sequential] validation_repeats", 0, "must be 0 or more")


@dataclass(frozen=True)
class ExecutionOptions:
    """Where runs execute: local process pool (workers = cores by default) or a Dask scheduler."""

    workers: int = 0
    scheduler: str = ""
    retries: int = 1

    def __post_init__(self) -> None:
        _count(self.workers, "[execution] workers", 0, "must be 0 (one per core) or more", 10_000)
        _need(isinstance(self.scheduler, str), "[execution] scheduler",
              f"expected an address (text), got {self.scheduler!r}")
        _count(self.retries, "[execution] retries", 0, "must be 0 or more", 10)


@dataclass(frozen=True)
class Study:
    """A whole calibration study, resolved (absolute paths) and validated."""

    name: str
    rig: RigSpec
    target: TargetSpec
    factors: tuple[FactorSpec, ...]
    material_file: str | None = None
    seed: int = 0
    description: str = ""
    source: str = ""
    screening: ScreeningOptions = field(default_factory=ScreeningOptions)
    ascent: AscentOptions = field(default_factory=AscentOptions)
    rsm: RsmOptions = field(default_factory=RsmOptions)
    optimize: OptimizeOptions = field(default_factory=OptimizeOptions)
    validation: ValidationOptions = field(default_factory=ValidationOptions)
    execution: ExecutionOptions = field(default_factory=ExecutionOptions)
    stages: StagesOptions = field(default_factory=StagesOptions)
    sequential: SequentialOptions = field(default_factory=SequentialOptions)
    path: str = ""
    input_hashes: dict[str, str] = field(default_factory=dict)
    #: further tests of the material (``[[tests]]``), each with its own rig and target
    tests: tuple[TestSpec, ...] = ()

    def __post_init__(self) -> None:
        self._check_tests()
        _need(_whole(self.seed, 0, _MAX_SEED), "[study] seed",
              f"must be a whole number from 0 to 2**63 - 1 (it seeds every run), got {self.seed!r}")
        _need(isinstance(self.name, str) and bool(self.name) and all(c.isalnum() or c in "_-." for c in self.name),
              "[study] name",
              f"{self.name!r} must be letters, digits, '_', '-' or '.' (it names the study folder)")
        names = [f.name for f in self.factors]
        _need(len(names) >= 2, "[factors]", "list 2 or more factors")
        _need(len(set(names)) == len(names), "[factors]", "a factor appears twice")
        both = sorted(set(names) & set(self.rig.fixed))
        _need(not both, "[fixed]", f"{', '.join(both)} is also a factor")
        if self.stages.method != "classic":  # the sequential method has no screening or response surface
            return
        limit = {"plackett_burman": self.screening.runs - 1, "factorial": 7}[self.screening.design]
        _need(len(names) <= limit, "[factors]",
              f"{len(names)} factors are more than the {self.screening.design} design takes ({limit})")
        if self.rsm.design == "bbd":
            _need(self.screening.min_factors >= 3, "[screening] min_factors",
                  "a Box-Behnken design needs 3 or more factors: set min_factors = 3 or [rsm] design = \"ccd\"")
            _need(self.screening.max_factors <= 7, "[screening] max_factors",
                  "a Box-Behnken design takes at most 7 factors")
        else:
            _need(self.screening.min_factors >= 2, "[screening] min_factors",
                  "a response surface needs 2 or more factors")
        _need(self.screening.min_factors <= len(names), "[screening] min_factors",
              f"{self.screening.min_factors} is more than the {len(names)} factors")

    def _check_tests(self) -> None:
        if not self.tests:
            return
        names = [self.rig.name] + [t.name for t in self.tests]
        for i, test in enumerate(self.tests, start=1):
            where = f"[[tests]] {i}"
            _need(names.count(test.name) == 1, f"{where} name",
                  f"{test.name!r} names two tests (the main test is named after its rig, {self.rig.name!r}): "
                  "give each test its own name")
            _need(test.target.value is not None or bool(test.target.photos), f"{where} target.value",
                  "missing (the measured value of this test, or photos to measure it from)")
            _need(bool(test.target.photos) or (test.target.sd is not None and test.target.sd > 0), f"{where} target.sd",
                  "missing or 0 (a study of several tests weighs each test by its measurement sd)")
            both = sorted(set(self.factor_names) & set(test.rig.fixed))
            _need(not both, f"{where} fixed", f"{', '.join(both)} is also a factor")
        _need(bool(self.target.photos) or (self.target.sd is not None and self.target.sd > 0), "[target] sd",
              "missing or 0 (a study of several tests weighs each test by its measurement sd)")

    @property
    def all_tests(self) -> tuple[TestSpec, ...]:
        """Every test: the main one (``[rig]``, ``[target]``, named after its rig) first, then ``[[tests]]``."""
        return (TestSpec(self.rig.name, self.rig, self.target), *self.tests)

    def is_main_test(self, test: TestSpec) -> bool:
        """Whether ``test`` is the main one (``[rig]``, ``[target]``: the first of :attr:`all_tests`)."""
        return test.name == self.rig.name and test.rig is self.rig

    def for_test(self, test: TestSpec) -> Study:
        """The study as if ``test`` were its only test (its rig and target; same material, factors, options)."""
        if self.is_main_test(test):
            return replace(self, tests=())
        hashes = dict(self.input_hashes)
        hashes["rig_params"] = hashes.get(f"rig_params:{test.name}", "")
        return replace(self, rig=test.rig, target=test.target, tests=(), input_hashes=hashes)

    @property
    def factor_names(self) -> list[str]:
        return [f.name for f in self.factors]

    def factor(self, name: str) -> FactorSpec:
        return next(f for f in self.factors if f.name == name)

    def held_values(self) -> dict[str, float]:
        """Every factor at its hold value (the value of a factor a stage does not vary)."""
        return {f.name: f.hold for f in self.factors}

    def with_target_value(self, value: float, sd: float | None, test: str | None = None) -> Study:
        """The study with a target measured (from photographs): the main one, or the ``[[tests]]`` entry named
        ``test``."""
        if test is None or test == self.rig.name:
            return replace(self, target=replace(self.target, value=float(value), sd=sd))
        tests = tuple(replace(t, target=replace(t.target, value=float(value), sd=sd)) if t.name == test else t
                      for t in self.tests)
        return replace(self, tests=tests)

    def to_dict(self) -> dict[str, Any]:
        """``study.json``: the study in the study-file layout, paths absolute, plus hashes."""
        target = {k: v for k, v in asdict(self.target).items() if v not in (None, (), "")}
        if "photos" in target:
            target["photos"] = list(target["photos"])
        return {
            "schema_version": STUDY_SCHEMA_VERSION,
            "study": {"name": self.name, "description": self.description, "source": self.source, "seed": self.seed},
            "material": {"file": self.material_file} if self.material_file else {},
            "rig": {"name": self.rig.name, "fidelity": self.rig.fidelity, "timeout_s": self.rig.timeout_s},
            "fixed": dict(self.rig.fixed),
            "target": target,
            "factors": {f.name: {"low": f.low, "high": f.high, "hold": f.hold,
                                 **({"label": f.label} if f.label else {})}
                        for f in self.factors},
            "screening": asdict(self.screening),
            "ascent": asdict(self.ascent),
            "rsm": asdict(self.rsm),
            "optimize": asdict(self.optimize),
            "validation": asdict(self.validation),
            "execution": asdict(self.execution),
            "stages": asdict(self.stages),
            "sequential": asdict(self.sequential),
            **({"tests": [test.to_dict() for test in self.tests]} if self.tests else {}),
            "resolved": {"study_file": self.path, "input_hashes": dict(self.input_hashes)},
        }

    def stage_hash(self, stage: str) -> str:
        """SHA-256 of what ``stage`` depends on in the study (not execution options)."""
        data = self.to_dict()
        common = {k: data[k] for k in ("study", "rig", "fixed", "factors")}
        common["rig"] = {k: v for k, v in common["rig"].items() if k != "timeout_s"}
        common["study"] = {"seed": self.seed}
        common["material_sha256"] = self.input_hashes.get("material", "")
        common["rig_params_sha256"] = self.input_hashes.get("rig_params", "")
        common["engine_sha256"] = self.input_hashes.get("engine", "")
        if stage != "screening":
            common["target"] = {"response": self.target.response, "value": self.target.value}
        if self.tests:  # a study of one test hashes as before the key
            common["tests"] = [{**test, "rig": {k: v for k, v in test["rig"].items() if k != "timeout_s"},
                                "rig_params_sha256": self.input_hashes.get(f"rig_params:{test['name']}", "")}
                               for test in data["tests"]]
        common[stage] = dict(data[stage]) if stage in data else {}
        if common[stage].get("replicates") == 1:  # the default: the hash of a study from before the key
            del common[stage]["replicates"]
        if stage == "rsm" and not common[stage].get("se_target_deg"):  # off (the default): as before the keys
            common[stage].pop("se_target_deg", None)
            common[stage].pop("max_replicates", None)  # no effect without a target
        text = json.dumps(common, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def result_hash(study: Study) -> str:
    """SHA-256 of what ``calibrated.json`` depends on: every stage's part of the study, the target.

    Recorded in ``calibrated.json`` (``computed_for``): a result whose hash is not the study's
    is stale.
    """
    stages = (SEQUENTIAL_STAGE,) if study.stages.method == "sequential" else STAGES
    key = {"method": study.stages.method, "stages": {s: study.stage_hash(s) for s in stages},
           "target": {"response": study.target.response, "value": study.target.value, "sd": study.target.sd}}
    if study.tests:
        key["tests"] = [{"name": t.name, "response": t.target.response, "value": t.target.value, "sd": t.target.sd}
                        for t in study.tests]
    return hashlib.sha256(json.dumps(key, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _tidy(value: float) -> float:
    """``value`` to 12 significant digits (so 0.30000000000000004 is 0.3 in files and hashes)."""
    return float(f"{float(value):.12g}")
