"""``calib status STUDY``: progress of a campaign, per stage.

STUDY is a study file (its folder is runs/<study name>/) or a study folder. For each stage:
its state (done, stale, running, pending), runs done / failed / queued / running /
interrupted / cancelled (rows a killed campaign left running or queued are shown as
interrupted or cancelled), wall time, decision; then the result, or why calibrated.json is
stale (computed for another target or study, or from stages redone since).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``status`` sub-command."""
    p = subparsers.add_parser(
        "status",
        help="show a campaign's progress per stage",
        description="Show each stage's state, its runs (done, failed, running) and decision, and the result.",
    )
    p.add_argument("study", type=Path, metavar="STUDY", help="study file or study folder")
    p.add_argument("--json", action="store_true", help="print the status as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from calib.campaign import campaign_status, format_status

    status = campaign_status(args.study)
    if args.json:
        json.dump(status, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_status(status))
    return 0
