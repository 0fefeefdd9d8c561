"""The campaign's stages, one module each, in pipeline order.

Each stage module has ``STAGE`` (its name), ``inputs(ctx) -> list[Path]`` (the earlier
stages' files it reads), ``plan(ctx) -> list[RunPoint]`` (the runs it asks for, where they can
be known before running; used by ``calib export-batch``) and ``run(ctx) -> dict`` (runs, writes
its files and returns its decision). Stages read only earlier stages' files.
"""

from __future__ import annotations

from calib.campaign.stages import ascent, optimize, rsm, screening, sequential, validation

__all__ = ["PIPELINE", "SEQUENTIAL_PIPELINE", "pipeline_for"]

PIPELINE = (screening, ascent, rsm, optimize, validation)
SEQUENTIAL_PIPELINE = (sequential,)


def pipeline_for(study) -> tuple:
    """The stages of ``study``'s method (``[stages] method``)."""
    return SEQUENTIAL_PIPELINE if study.stages.method == "sequential" else PIPELINE
