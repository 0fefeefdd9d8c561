"""Reading a study file (TOML) into a validated :class:`~calib.campaign.study.Study`.

Every problem is one :class:`~calib.errors.StudyError` naming the file, the table and key,
and the problem, raised before any simulation starts: an unknown table or key, a value of the
wrong type, a rig that does not exist (yet), a material or photograph that is not there, a
factor that is not a numeric parameter of the rig, a range with ``low >= high`` or outside
what the rig accepts, an impossible target. Relative paths are relative to the study file.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from calib.campaign import study as s
from calib.errors import CalibError, StudyError
from calib.runs.fake_rig import FAKE_RIGS
from calib.runs.rigs import (
    available_rigs,
    numeric_params,
    resolve_run_params,
    rig_named,
    rig_responses,
)
from calib.sim.engine import file_sha256
from calib.sim.fidelity import FIDELITIES
from calib.sim.materials import load_material
from calib.values import short_repr as _show

__all__ = ["load_study", "study_from_mapping"]

_TABLES = ("study", "material", "rig", "fixed", "target", "factors", "screening", "ascent", "rsm",
           "optimize", "validation", "execution", "stages", "sequential", "tests")
_OPTION_CLASSES = {
    "screening": s.ScreeningOptions,
    "ascent": s.AscentOptions,
    "rsm": s.RsmOptions,
    "optimize": s.OptimizeOptions,
    "validation": s.ValidationOptions,
    "execution": s.ExecutionOptions,
    "stages": s.StagesOptions,
    "sequential": s.SequentialOptions,
}
_KEYS = {
    "study": {"name": str, "description": str, "source": str, "seed": int},
    "material": {"file": str},
    "rig": {"name": str, "fidelity": str, "timeout_s": float},
    "target": {"response": str, "value": float, "sd": float, "photos": list, "px_per_mm": float, "source": str},
    "factor": {"low": float, "high": float, "hold": float, "label": str},
    "test": {"name": str, "rig": dict, "fixed": dict, "target": dict},
    "test_target": {"response": str, "value": float, "sd": float, "photos": list, "px_per_mm": float, "source": str},
}


_KIND_NAMES = {float: "a number", int: "a whole number", str: "text", list: "a list", bool: "true or false",
               dict: "a table"}


def _typed(value: Any, kind: type, where: str) -> Any:
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            raise StudyError(f"{where}: {_show(value)} is too large a number") from None
    if kind is int and isinstance(value, float) and value.is_integer():
        return int(value)
    if kind is bool and not isinstance(value, bool):
        raise StudyError(f"{where}: expected true or false, got {_show(value)}")
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise StudyError(f"{where}: expected {_KIND_NAMES.get(kind, kind.__name__)}, got {_show(value)}")
    return value


def _table(doc: Mapping, name: str, keys: Mapping[str, type] | None) -> dict[str, Any]:
    table = doc.get(name, {})
    if not isinstance(table, Mapping):
        raise StudyError(f"[{name}]: must be a table")
    return dict(table) if keys is None else _keyed(table, keys, lambda key: f"[{name}] {key}")


def _options(doc: Mapping, name: str):
    cls = _OPTION_CLASSES[name]
    keys = {}
    for f in fields(cls):
        default = f.default
        keys[f.name] = (str, float, int) if f.name == "ccd_alpha" else type(default)
    table = doc.get(name, {})
    if not isinstance(table, Mapping):
        raise StudyError(f"[{name}]: must be a table")
    return cls(**_keyed(table, keys, lambda key: f"[{name}] {key}"))


def _path(text: str, base: Path, where: str = "path") -> Path:
    try:
        p = Path(text).expanduser()
        return (p if p.is_absolute() else base / p).resolve()
    except (OSError, ValueError, RuntimeError) as exc:  # a NUL byte, an unknown ~user, a symlink loop
        raise StudyError(f"{where}: {_show(text)} is not a usable path ({exc})") from None


def _keyed(table: Mapping, keys: Mapping[str, type | tuple[type, ...]], where: str | Callable[[str], str],
           ) -> dict[str, Any]:
    """A table's values by ``keys``: an unknown key or a wrong type is an error naming the key's place,
    ``where(key)`` or ``f"{where}.{key}"``. A tuple of types (a key of several kinds) is taken as it is."""
    where_of = where if callable(where) else (lambda key: f"{where}.{key}")
    out = {}
    for key, value in table.items():
        if key not in keys:
            raise StudyError(f"{where_of(key)}: unknown key (known: {', '.join(keys)})")
        kind = keys[key]
        out[key] = value if isinstance(kind, tuple) else _typed(value, kind, where_of(key))
    return out


def _rig_table(table: Mapping, where: str) -> dict[str, Any]:
    """A rig's name, fidelity and time limit, checked against the rigs that exist."""
    if "name" not in table:
        raise StudyError(f"{where}name: missing")
    rigs = available_rigs()
    if table["name"] not in rigs:
        raise StudyError(f"{where}name: rig {table['name']!r} does not exist (yet); available rigs: {', '.join(rigs)}")
    fidelity = table.get("fidelity", "default")
    if fidelity not in FIDELITIES:
        raise StudyError(f"{where}fidelity: {fidelity!r} is not one of {', '.join(FIDELITIES)}")
    return {"name": table["name"], "fidelity": fidelity, "timeout_s": table.get("timeout_s", 3600.0)}


def _photos(target: dict, base_dir: Path, where: str, hashes: dict[str, str], key: str) -> tuple[str, ...]:
    """Pop a target's ``photos``: each resolved against the study's folder, there, and hashed into ``hashes``
    (under ``photo:<key><file name>``)."""
    photos = []
    for i, photo in enumerate(target.pop("photos", [])):
        path = _path(_typed(photo, str, f"{where}photos[{i}]"), base_dir, f"{where}photos[{i}]")
        if not path.is_file():
            raise StudyError(f"{where}photos[{i}]: {photo} does not exist (looked for {path})")
        photos.append(str(path))
        hashes[f"photo:{key}{path.name}"] = file_sha256(path)
    return tuple(photos)


def _tests(doc: Mapping, base_dir: Path, hashes: dict[str, str]) -> tuple[s.TestSpec, ...]:
    """The ``[[tests]]`` entries: each a name, a rig (name, fidelity, timeout_s), fixed params and a target
    (a value, or photographs hashed into ``hashes``)."""
    entries = doc.get("tests", [])
    if not isinstance(entries, list) or not all(isinstance(e, Mapping) for e in entries):
        raise StudyError("[[tests]]: must be an array of tables ([[tests]] entries), one per further test")
    out = []
    for i, entry in enumerate(entries, start=1):
        where = f"[[tests]] {i}"
        values = _keyed(entry, _KEYS["test"], where)
        for key in ("rig", "target"):
            if key not in values:
                raise StudyError(f"{where} {key}: missing (a test names its rig and its measured target)")
        rig = _rig_table(_keyed(values["rig"], _KEYS["rig"], f"{where} rig"), f"{where} rig.")
        target = dict(_keyed(values["target"], _KEYS["test_target"], f"{where} target"))
        if "value" not in target and "photos" not in target:
            raise StudyError(f"{where} target.value: missing (the measured value of this test, or photos to "
                             "measure it from)")
        name = values.get("name", rig["name"])
        photos = _photos(target, base_dir, f"{where} target.", hashes, f"{name}:")
        try:
            target_spec = s.TargetSpec(photos=photos, **target)
            rig_spec = s.RigSpec(name=rig["name"], fidelity=rig["fidelity"], timeout_s=rig["timeout_s"],
                                 fixed=dict(values.get("fixed", {})))
        except StudyError as exc:  # "[target] value: ..." -> "[[tests]] 1 target.value: ..."
            text = str(exc)
            for table in ("target", "rig"):
                text = text.replace(f"[{table}] ", f"{where} {table}.", 1).replace(f"[{table}]:",
                                                                                   f"{where} {table}:", 1)
            raise StudyError(text) from None
        valid = rig_responses(rig_spec.name)
        if valid is not None and target_spec.response not in valid:
            raise StudyError(f"{where} target.response: {target_spec.response!r} is not a figure of rig "
                             f"{rig_spec.name!r} (valid: {', '.join(valid)})")
        out.append(s.TestSpec(name=name, rig=rig_spec, target=target_spec))
    return tuple(out)


def _check_tests_factors(factors: tuple[s.FactorSpec, ...], tests: tuple[s.TestSpec, ...]) -> None:
    """Every factor must be a numeric parameter of every test's rig (the tests share the factors)."""
    for i, test in enumerate(tests, start=1):
        allowed = numeric_params(test.rig.name)
        for f in factors:
            if f.name not in allowed:
                raise StudyError(f"[[tests]] {i} rig.name: factor {f.name} is not a numeric parameter of rig "
                                 f"{test.rig.name!r} (it has {', '.join(sorted(allowed))})")


def _factors(doc: Mapping, rig: str) -> tuple[s.FactorSpec, ...]:
    table = _table(doc, "factors", None)
    allowed = numeric_params(rig)
    out = []
    for name, spec in table.items():
        where = f"[factors] {name}"
        if name not in allowed:
            raise StudyError(f"{where}: not a numeric parameter of rig {rig!r} (it has {', '.join(sorted(allowed))})")
        if isinstance(spec, list):
            if len(spec) != 2:
                raise StudyError(f"{where}: give [low, high], got {spec!r}")
            spec = {"low": spec[0], "high": spec[1]}
        if not isinstance(spec, Mapping):
            raise StudyError(f"{where}: give [low, high] or {{ low = ..., high = ... }}")
        values = _keyed(spec, _KEYS["factor"], where)
        for key in ("low", "high"):
            if key not in values:
                raise StudyError(f"{where}: missing {key}")
        out.append(s.FactorSpec(name=name, **values))
    return tuple(out)


def _check_against_rig(study: s.Study, given_holds: frozenset[str] = frozenset()) -> str:
    """Resolve the params at each factor's low, high and hold: the rig must accept them.

    The material file is loaded first. When a point is refused, the parts are tried on their
    own so that the error blames the key that is wrong: ``[fixed]`` alone, the ``[study] seed``,
    each factor's low, high and hold alone (a hold not given is the range's midpoint); only a
    refusal of the parts together is reported as such.

    Returns the SHA-256 of the params at the hold point (seed 0): the fingerprint of the rig's
    defaults, the material and the fidelity preset, so a change there redoes the stages.
    """

    held = study.held_values()
    rig = study.rig
    if study.material_file:
        try:
            load_material(study.material_file)
        except CalibError as exc:
            raise StudyError(f"[material] file: {exc}") from None

    def resolve(values: dict[str, float], seed: int) -> dict:
        return resolve_run_params(rig.name, study.material_file, rig.fidelity, rig.fixed, values, seed)

    def culprit() -> StudyError | None:
        """After a failed resolve: the one part the rig refuses on its own, if there is one."""
        try:
            resolve({}, 0)
        except CalibError as exc:
            return StudyError(f"[fixed]: the rig does not accept these values: {exc}")
        try:
            resolve({}, study.seed)
        except CalibError as exc:
            return StudyError(f"[study] seed: {study.seed!r} is not a seed rig {rig.name!r} accepts ({exc})")
        for f in study.factors:
            for key in ("low", "high", "hold"):
                value = getattr(f, key)
                try:
                    resolve({f.name: value}, study.seed)
                except CalibError as exc:
                    what = f"{key} {value:g}"
                    if key == "hold" and f.name not in given_holds:
                        what = f"hold {value:g} (the midpoint of low and high; give hold = ... to choose another)"
                    return StudyError(f"[factors] {f.name}: {what} is outside what rig {rig.name!r} accepts ({exc})")
        return None

    try:
        params = resolve(held, 0)
    except CalibError as exc:
        raise culprit() or StudyError(
            f"[factors]: the rig does not accept the factors at their hold values together ({exc})") from None
    for f in study.factors:
        for key in ("low", "high"):
            try:
                resolve({**held, f.name: getattr(f, key)}, study.seed)
            except CalibError as exc:
                raise culprit() or StudyError(
                    f"[factors] {f.name}: {key} {getattr(f, key):g} is outside what rig {rig.name!r} accepts "
                    f"with the other factors at their hold values ({exc})") from None
    text = json.dumps({"rig": rig.name, "params": params}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _engine_hash(study: s.Study) -> str:
    """The digest of the rig's engine (the YADE scripts, ``calib.sim.engine``): an edit re-examines the stages."""

    return rig_named(study.rig.name).engine_fingerprint()


def study_from_mapping(
    doc: Mapping, base_dir: Path, source: str = "study", input_hashes: Mapping[str, str] | None = None
) -> s.Study:
    """Build and validate a study from a parsed study file (or ``study.json``)."""

    try:
        for name in doc:
            if name not in (*_TABLES, "schema_version", "resolved"):
                raise StudyError(f"[{name}]: unknown table (known: {', '.join(_TABLES)})")
        resolved = doc.get("resolved") or {}
        if not isinstance(resolved, Mapping):
            raise StudyError(f"[resolved]: must be a table (written by calib in study.json), got {resolved!r}")
        head = _table(doc, "study", _KEYS["study"])
        if "name" not in head:
            raise StudyError("[study] name: missing (it names the study and its folder)")
        rig_table = _table(doc, "rig", _KEYS["rig"])
        if "name" not in rig_table:
            raise StudyError("[rig] name: missing")
        rigs = available_rigs()
        if rig_table["name"] not in rigs:
            raise StudyError(f"[rig] name: rig {rig_table['name']!r} does not exist (yet); available rigs: "
                             f"{', '.join(rigs)}")
        fidelity = rig_table.get("fidelity", "default")
        if fidelity not in FIDELITIES:
            raise StudyError(f"[rig] fidelity: {fidelity!r} is not one of {', '.join(FIDELITIES)}")
        hashes: dict[str, str] = dict(input_hashes or {})
        tests = _tests(doc, base_dir, hashes)
        material = _table(doc, "material", _KEYS["material"])
        material_file = None
        if "file" in material:
            path = _path(material["file"], base_dir, "[material] file")
            if not path.is_file():
                raise StudyError(f"[material] file: {material['file']} does not exist (looked for {path})")
            material_file, hashes["material"] = str(path), file_sha256(path)
        elif any(name not in FAKE_RIGS for name in (rig_table["name"], *(t.rig.name for t in tests))):
            raise StudyError("[material] file: missing (a material file, e.g. data/materials/rice_straw.toml)")
        fixed = _table(doc, "fixed", None)
        target = _table(doc, "target", _KEYS["target"])
        photos = _photos(target, base_dir, "[target] ", hashes, "")
        study = s.Study(
            name=head["name"],
            description=head.get("description", ""),
            source=head.get("source", ""),
            seed=head.get("seed", 0),
            material_file=material_file,
            rig=s.RigSpec(name=rig_table["name"], fidelity=fidelity, timeout_s=rig_table.get("timeout_s", 3600.0),
                          fixed=fixed),
            target=s.TargetSpec(photos=photos, **target),
            factors=_factors(doc, rig_table["name"]),
            **{name: _options(doc, name) for name in _OPTION_CLASSES},
            path=str(resolved.get("study_file") or source),
            input_hashes=hashes,
            tests=tests,
        )
        _check_tests_factors(study.factors, study.tests)
        given_holds = frozenset(name for name, spec in _table(doc, "factors", None).items()
                                if isinstance(spec, Mapping) and "hold" in spec)
        study = replace(study, input_hashes={**study.input_hashes, "rig_params": _check_against_rig(study, given_holds),
                                             "engine": _engine_hash(study)})
        test_hashes = {}
        for i, test in enumerate(study.tests, start=1):
            try:
                test_hashes[f"rig_params:{test.name}"] = _check_against_rig(study.for_test(test), given_holds)
            except StudyError as exc:
                raise StudyError(f"[[tests]] {i} ({test.name}): {exc}") from None
        if test_hashes:
            study = replace(study, input_hashes={**study.input_hashes, **test_hashes})
    except StudyError as exc:
        raise StudyError(f"{source}: {exc}") from None
    return study


def load_study(path: str | Path) -> s.Study:
    """Load, resolve and validate a study file; every error names the file, key and problem."""
    path = Path(path)
    if not path.is_file():
        raise StudyError(f"{path}: study file not found")
    try:
        doc = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise StudyError(f"{path}: not valid TOML ({' '.join(str(exc).split())})") from None
    except OSError as exc:
        raise StudyError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    return study_from_mapping(doc, path.resolve().parent, source=str(path),
                              input_hashes={"study_file": file_sha256(path)})
