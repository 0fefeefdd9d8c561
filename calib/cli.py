"""The ``calib`` command line: a thin layer over the library.

Sub-commands live one per module in :mod:`calib.commands`; each module defines
``register(subparsers)`` which adds its parser and sets ``func(args) -> int``.
Every :class:`~calib.errors.CalibError` ends here as one line ``Error: ...`` with the
error's exit code; ``--debug`` re-raises it with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sqlite3
import sys

from calib import __version__
from calib.errors import CalibError, InputError

__all__ = ["build_parser", "main"]


def _command_modules() -> list[str]:
    import calib.commands as pkg

    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="calib",
        description="Calibrate DEM contact parameters of bulk materials against physical tests (YADE).",
    )
    parser.add_argument("--version", action="version", version=f"calib {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the full traceback of an error instead of one line"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules():
        module = importlib.import_module(f"calib.commands.{name}")
        module.register(sub)
    return parser


def _check_common_options(args: argparse.Namespace) -> None:
    """Options several commands share, checked before the command does anything.

    ``--timeout`` (``calib sim``, ``calib breakage simulate``): a wall-time limit must be a
    positive number of seconds (0, a negative number or nan would kill every run at once or
    never).
    """
    timeout = getattr(args, "timeout", None)
    if isinstance(timeout, (int, float)) and not (timeout > 0):  # also nan
        raise InputError(f"--timeout {timeout:g}: must be a positive number of seconds")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        _check_common_options(args)
        return int(args.func(args) or 0)
    except CalibError as exc:
        if args.debug:
            raise
        print(f"Error: {exc}", file=sys.stderr)
        return exc.exit_code
    except sqlite3.DatabaseError as exc:  # a backstop: the run index names its file (campaign.store)
        if args.debug:
            raise
        print(f"Error: a database is not readable ({_one_line(exc)}); rerun with --debug to see which", file=sys.stderr)
        return 1
    except UnicodeDecodeError as exc:  # a backstop: the readers name their files
        if args.debug:
            raise
        print(f"Error: a file is not UTF-8 text (byte {exc.start}: {exc.reason}); rerun with --debug to see which",
              file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into `head` and closed early
        sys.stderr.close()
        return 0
    except OSError as exc:  # a file that cannot be read or written (permission, a folder, a full disk)
        if args.debug or not exc.filename:
            raise
        print(f"Error: {exc.filename}: {exc.strerror or _one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("Error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
