"""Where commands write: never over an input or a campaign's files, and always atomically.

:func:`check_output` refuses an output path that is a folder, one of the command's inputs
(compared with ``Path.resolve()`` and ``os.path.samefile``, so ``./p.png``, ``p.png`` and a
symlink to it are one file), inside an input folder, a folder holding an input, or a file a
campaign owns (:func:`campaign_owner`: anything in a study directory, or for the report any
of the campaign's own names there). :func:`write_atomic` and :func:`write_all_atomic`
write through a hidden temporary file beside the target, created with the user's normal
mode (``0o666`` less the umask), moved into place with ``os.replace`` and removed on any
failure; their errors name the user's path, never the temporary one.

The names a study directory holds are those of :mod:`calib.campaign.layout` (and the
``breakage/`` and ``discrepancy/`` folders the report reads); they are listed here rather
than imported because importing :mod:`calib.campaign` costs a second (pandas, scipy), and
``tests/test_output_safety.py`` keeps the two lists the same.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterable, Sequence
from pathlib import Path

from calib.errors import CalibError, InputError

__all__ = [
    "CAMPAIGN_NAMES",
    "STUDY_MARKERS",
    "campaign_owner",
    "check_output",
    "same_path",
    "temporary_beside",
    "write_all_atomic",
    "write_atomic",
]

#: Files whose presence makes a folder a study directory (``study.json``, ``runs.sqlite``).
STUDY_MARKERS: tuple[str, ...] = ("study.json", "runs.sqlite")
#: Every top-level name of a study directory the campaign owns (files and folders).
CAMPAIGN_NAMES: frozenset[str] = frozenset({
    "study.toml", "study.json", "runs.sqlite", "runs.sqlite-wal", "runs.sqlite-shm",
    "runs.sqlite-journal", "runs", "measurements", "stages", "calibrated.json", "campaign.log",
    ".lock", "batch", "breakage", "discrepancy",
})  # fmt: skip


def _absolute(path: str | os.PathLike) -> Path:
    """``path`` made absolute with symlinks resolved (the path need not exist)."""
    return Path(path).expanduser().resolve()


def same_path(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether ``a`` and ``b`` name the same file or folder (resolved; hard links too)."""
    if _absolute(a) == _absolute(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


def _inside(path: Path, folder: Path) -> bool:
    """Whether resolved ``path`` lies strictly inside resolved ``folder``."""
    return path != folder and path.is_relative_to(folder)


def _is_study(folder: Path) -> bool:
    """Whether ``folder`` is a study directory (holds one of :data:`STUDY_MARKERS`)."""
    return any((folder / marker).exists() for marker in STUDY_MARKERS)


def campaign_owner(path: str | os.PathLike, *, names_only: bool = False) -> Path | None:
    """The study directory ``path`` belongs to (the folder itself or anything in it), else None.

    A study directory is a folder holding ``study.json`` or ``runs.sqlite``. With
    ``names_only`` only the campaign's own names count (``calibrated.json``, ``runs.sqlite``,
    ``stages/``...: :data:`CAMPAIGN_NAMES`), so the report's outputs (``report.pdf``, any other
    new name at the top of the study directory) may go there.
    """
    target = _absolute(path)
    for folder in target.parents:
        if _is_study(folder) and (not names_only or target.relative_to(folder).parts[0] in CAMPAIGN_NAMES):
            return folder
    if target.is_dir() and _is_study(target):
        return target
    return None


def check_output(
    path: str | os.PathLike,
    *,
    inputs: Iterable[str | os.PathLike] = (),
    option: str = "",
    folder: bool = False,
    report: bool = False,
    error: type[CalibError] = InputError,
) -> Path:
    """Refuse an output path that would overwrite an input or a campaign's data.

    ``option`` (e.g. ``"--json"``) is named in the message; ``folder`` marks an output that is
    a folder (replaced or filled), otherwise an existing folder at ``path`` is refused. Nothing
    may be written in a study directory, except (``report``) the report's own outputs: see
    :func:`campaign_owner`. Raises ``error`` (one line naming the path and the problem);
    returns ``path`` as a :class:`Path`.
    """
    if not str(path).strip():
        raise error(f"{option or 'output'}: empty path; give a {'folder' if folder else 'file'} name")
    given = Path(path)
    label = f"{option} {given}" if option else str(given)
    target = _absolute(given)
    if not folder and target.is_dir():
        raise error(f"{label}: is a folder; give a file name")
    for source in inputs:
        source_path = _absolute(source)
        if same_path(given, source):
            raise error(f"{label}: is the input {source} (it would be overwritten); write elsewhere")
        if source_path.is_dir() and _inside(target, source_path):
            raise error(f"{label}: is inside the input folder {source}; write elsewhere")
        if folder and _inside(source_path, target):
            raise error(f"{label}: holds the input {source}, which would be overwritten; write elsewhere")
    owner = campaign_owner(given, names_only=report)
    if owner is not None:
        raise error(
            f"{label}: belongs to the study directory {owner} (campaign data); write elsewhere"
        )
    return given


def temporary_beside(path: str | os.PathLike) -> Path:
    """A fresh hidden name next to ``path`` (same file system, so ``os.replace`` is atomic)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _as_bytes(data: bytes | str) -> bytes:
    """``data`` as bytes (a str as UTF-8)."""
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)


def _stage(path: Path, data: bytes) -> Path:
    """Write ``data`` to a new temporary file beside ``path`` (mode 0o666 less the umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_beside(path)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    handle = os.open(temporary, flags, 0o666)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return temporary


def write_all_atomic(
    files: Sequence[tuple[str | os.PathLike, bytes | str]],
    *,
    error: type[CalibError] = InputError,
) -> list[Path]:
    """Write every ``(path, data)`` (str is UTF-8): all are staged first, then moved into place.

    Nothing is moved unless every file was staged; no temporary file is left behind. An
    ``OSError`` becomes ``error`` naming the user's path.
    """
    staged: list[tuple[Path, Path]] = []
    current = None
    try:
        for path, data in files:
            current = Path(path)
            staged.append((_stage(current, _as_bytes(data)), current))
        while staged:
            temporary, current = staged[0]
            os.replace(temporary, current)
            staged.pop(0)
    except OSError as exc:
        raise error(f"{current}: cannot write ({exc.strerror or exc})") from None
    finally:
        for temporary, _ in staged:
            temporary.unlink(missing_ok=True)
    return [Path(path) for path, _ in files]


def write_atomic(
    path: str | os.PathLike, data: bytes | str, *, error: type[CalibError] = InputError
) -> Path:
    """Write ``data`` (str is UTF-8) to ``path`` atomically; see :func:`write_all_atomic`."""
    return write_all_atomic([(path, data)], error=error)[0]
