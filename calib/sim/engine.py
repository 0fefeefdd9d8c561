"""Which engine made a run: SHA-256 digests of the YADE-side files (``yade_scripts/``).

A run's params do not say which version of the rig scripts ran them, so a run directory
made before a script changed would be served as current. Two checks close that gap:

- every ``result.json`` lists ``engine_files``, ``{path relative to yade_scripts: sha256}``
  of the files that run loaded (its rig script, the helper modules it imported, the
  declared-params files it read; written by ``rig_common.RigRun.finish``). A result is
  current only while each of those files still hashes the same (:func:`engine_files_current`):
  an edit to ``drum.py`` leaves the cylinder-lift runs current, an edit to ``rig_common.py``
  does not;
- a campaign stage's input hash includes :func:`engine_fingerprint`, the digest of every
  engine file, so any change re-examines the stages (their runs are then reused or redone
  by the first check).

The algorithm is repeated in ``yade_scripts/rig_common.py`` (which may not import calib);
``tests/test_sim_yade.py`` checks that the two agree.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from calib.sim.schema import scripts_dir

__all__ = ["engine_files", "engine_files_current", "engine_fingerprint", "file_sha256"]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def engine_files(root: Path | None = None) -> list[Path]:
    """Every engine file: the rig scripts and helpers (``*.py``) and ``defaults/*.json``."""
    root = Path(root or scripts_dir())
    return sorted([*root.glob("*.py"), *(root / "defaults").glob("*.json")])


def engine_fingerprint(root: Path | None = None) -> str:
    """SHA-256 over every engine file's relative path and digest (sorted)."""
    root = Path(root or scripts_dir())
    text = "\n".join(f"{p.relative_to(root).as_posix()} {file_sha256(p)}" for p in engine_files(root))
    return hashlib.sha256(text.encode()).hexdigest()


def engine_files_current(recorded: object, root: Path | None = None) -> bool:
    """True when ``recorded`` (a result's ``engine_files``) names files that still hash the same."""
    if not isinstance(recorded, dict) or not recorded:
        return False  # made before runs recorded their engine, or damaged
    root = Path(root or scripts_dir())
    for rel, digest in recorded.items():
        path = root / str(rel)
        if ".." in Path(str(rel)).parts or not path.is_file() or file_sha256(path) != digest:
            return False
    return True
