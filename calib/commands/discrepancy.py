"""``calib discrepancy CASE_OR_STUDY``: where the model disagrees with the data, the missing effect, the gap.

::

    calib discrepancy data/hidden_effect/cohesion [--json] [--out DIR] [--cache DIR]

CASE_OR_STUDY is a case directory (``case.toml``, ``measured.csv``, optional ``profile.csv``),
its ``case.toml``, or a study directory holding ``discrepancy/case.toml``. The diagnosis
(``discrepancy.json`` and ``discrepancy.txt``) goes to ``--out`` (default: that directory,
where ``calib report`` finds it); the human table (or with ``--json`` the JSON) is printed.
Model evaluations are cached in ``--cache`` (default ``OUT/discrepancy_cache``), each run as it
finishes: re-running is free, and re-runs only what is missing. A run that fails on every attempt
is reported on stderr (``lost run: ...``) and left out where its condition has other seeds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register", "run", "resolve_case_path"]


def register(subparsers) -> None:
    """Add the ``discrepancy`` sub-command."""
    parser = subparsers.add_parser(
        "discrepancy",
        help="find where simulation and measurement disagree, name the missing effect, recalibrate with it",
        description=(
            "Calibrate the base model of a case over its conditions, test its residuals against the replicate "
            "noise (trends, lack of fit, parameter drift, profile shape), rank the candidate effects of the "
            "library (liquid-bridge cohesion, rolling resistance, elongation, polydispersity, wall friction, "
            "breakage) by how well each explains the residuals beyond re-tuning, recalibrate with the best "
            "one and report the gap before and after."
        ),
    )
    parser.add_argument("source", type=Path, metavar="CASE_OR_STUDY",
                        help="case directory, case.toml, or study directory")
    parser.add_argument("--json", action="store_true", help="print the diagnosis as JSON instead of the table")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR", help="write discrepancy.json/.txt here")
    parser.add_argument("--cache", type=Path, default=None, metavar="DIR", help="model-evaluation cache")
    parser.set_defaults(func=run)


def resolve_case_path(source: Path) -> tuple[Path, Path]:
    """(case.toml, default output folder) of a case directory, case file or study directory."""
    from calib.discrepancy.model import DiscrepancyError

    if source.is_file():
        return source, source.parent
    if (source / "case.toml").is_file():
        return source / "case.toml", source
    if (source / "discrepancy" / "case.toml").is_file():
        return source / "discrepancy" / "case.toml", source
    raise DiscrepancyError(f"{source}: neither a case (case.toml with measured.csv) nor a study directory "
                           f"holding discrepancy/case.toml")


def run(args: argparse.Namespace) -> int:
    """Diagnose, write the files, print the table or JSON."""
    from calib.discrepancy.backends import model_for_case
    from calib.discrepancy.case import load_case
    from calib.discrepancy.workflow import diagnose

    case_file, default_out = resolve_case_path(args.source)
    out = args.out or default_out
    case = load_case(case_file)
    cache = args.cache or out / "discrepancy_cache"
    model = model_for_case(case, out / "discrepancy_runs")
    def to_stderr(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    # a YADE case's batches take minutes each: say what runs (the stand-in answers in milliseconds)
    progress = to_stderr if case.model.backend == "yade" else None
    diagnosis = diagnose(case, model, cache_dir=cache, report=to_stderr, progress=progress)
    json_path, text_path = diagnosis.write(out)
    if args.json:
        print(json.dumps(diagnosis.to_dict(), indent=1))
    else:
        print(diagnosis.summary())
        print(f"\nwritten: {json_path}, {text_path}")
    return 0
