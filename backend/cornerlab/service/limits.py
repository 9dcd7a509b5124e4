"""How much work a job may ask for (docs/service.md, "Job limits").

Two bounds, both in operating points (`Kind.points`, every point a run solves):

- `max_grid_points` bounds a job of one computation: a YMD grid, a solve, a weight-transfer
  or handling run, a sweep (its diagrams in one process, one after another, as an interactive
  shortcut; a study over the same parameter is its batch form). It also bounds each analysis of
  a batch job: one g-g diagram (one speed, every tangential level), one lap's trimmed states
  (all nodes at once), one sample of a study or one evaluation of an optimisation.
- `max_job_points` bounds the total of a batch job: a g-g-V, a lap (its g-g-V and states), a
  study (every sample, the base and the one-at-a-time runs), an optimisation (its budget). These
  report progress per analysis, stop between analyses when cancelled, and studies and
  optimisations spread their samples over the runner.

So the default lap (31,928 points: eight envelopes of 3,961) and an eight-speed g-g-V run, as do
the worked examples of issue 14 (the 128,894-point brute-force grid among them); a 41 x 41
diagram per sample, or a study of 20,000 samples of a 17 x 17 YMD (5.8 million points), is
refused, naming the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cornerlab import kinds

BATCH_KINDS = frozenset({"gg", "lap", "study", "optimise"})
"""Kinds limited per analysis by `max_grid_points` and in total by `max_job_points`."""


@dataclass(frozen=True)
class Work:
    """The points a job solves in all, and the most one of its analyses solves."""

    total: int
    largest: int


def _analysis_work(kind_name: str, params: Any, nodes: int | None = None) -> Work:
    from cornerlab.gg import points_per_level

    kind = kinds.get(kind_name)
    parsed = kind.parse(params)
    if kind_name == "gg":
        return Work(int(kind.points(parsed)), parsed.ax_levels * points_per_level() + 100)
    if kind_name == "lap":
        from cornerlab.kinds.lap import NEWTON_POINTS_PER_NODE, NOMINAL_NODES, lap_points

        count = nodes or NOMINAL_NODES
        envelope = parsed.ax_levels * points_per_level() + 100
        states = count * NEWTON_POINTS_PER_NODE if parsed.states else 0
        return Work(lap_points(parsed, count), max(envelope, states))
    if kind_name in ("study", "optimise"):
        from cornerlab.kinds.study import analysis_params

        analysis = parsed.analysis
        one = _analysis_work(
            analysis.kind, analysis_params(analysis.params, parsed.parameters), nodes
        )
        return Work(int(kind.points(parsed)), one.largest)
    points = int(kind.points(parsed))
    return Work(points, points)


def job_work(kind_name: str, params: Any, *, track_length_m: float | None = None) -> Work:
    """The work of a job; `track_length_m`, when the service knows the lap's track, counts its
    nodes instead of the nominal lap's."""
    nodes = None
    if track_length_m is not None and kind_name == "lap":
        mesh = float(kinds.get("lap").parse(params).mesh_m)
        nodes = max(2, math.ceil(track_length_m / mesh) + 1)
    return _analysis_work(kind_name, params, nodes)


def refusal(kind_name: str, work: Work, *, max_grid_points: int, max_job_points: int) -> str | None:
    """Why a job of this work is refused, or None."""
    if kind_name not in BATCH_KINDS:
        if work.total > max_grid_points:
            return (
                f"the job asks for {work.total} grid points; at most {max_grid_points} are "
                "allowed per job"
            )
        return None
    if work.largest > max_grid_points:
        return (
            f"one analysis of the job asks for {work.largest} grid points; at most "
            f"{max_grid_points} are allowed per analysis"
        )
    if work.total > max_job_points:
        return (
            f"the job asks for {work.total} points in all; at most {max_job_points} are allowed "
            "per job (CORNERLAB_MAX_JOB_POINTS)"
        )
    return None
