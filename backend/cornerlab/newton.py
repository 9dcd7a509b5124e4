"""One batched damped-Newton driver for the solver's nonlinear systems.

The operating point (`solver.core`), the trim (`trim`) and the chassis equilibrium
(`suspension`) are each a `NewtonSystem`: they evaluate their equations for a set of points,
measure the residual, and propose a Newton step. `newton` solves all points at once on an active
set: a point leaves when it converges, stalls or runs out of iterations, so the others iterate on
smaller arrays. Two ways of damping a step:

- "line_search": within an iteration, a step that does not reduce the residual is halved up to
  `halvings` times (then the shortest is taken); the accepted trial's evaluation is the next
  iteration's base. With `halvings=0` this is the plain Newton iteration.
- "retry": each iteration evaluates one trial; a trial that does not reduce the residual is
  retried at half the step in the next iteration, and a new step is proposed only from accepted
  points (so a system whose evaluation also yields its Jacobian pays nothing for it). A point
  whose step falls below `min_fraction`, or whose step is not finite, is given up.

A line search may also be given a `restart`: when points leave, it may start some of them again
(other unknowns, another system state) in the same iteration; each start is a run of its own
(iterations, stall window and status counted afresh), but the points iterate with the others, so
a second run costs no fixed cost of its own.

Every point reports a `Status`; a failed point never raises.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Generic, Literal, Protocol, TypeVar

import numpy as np

from cornerlab import records

E = TypeVar("E")


class Status(IntEnum):
    """Outcome of the iteration per point (the values are shared with the solver's statuses)."""

    CONVERGED = 0
    MAX_ITERATIONS = 1
    """The iteration count ran out before the residual fell below the tolerance."""
    NOT_FINITE = 2
    """The residual is not a number (the equations could not be evaluated)."""
    STALLED = 6
    """The residual stopped decreasing: no solution near this point."""


@dataclass(frozen=True)
class Near(Generic[E]):
    """What a trial evaluation may start from (a warm start one step away)."""

    base: E
    """The evaluation at the current points (all active points)."""
    context: Any
    """What `NewtonSystem.step` returned beside the step."""
    step: np.ndarray
    """The damped steps of the points being evaluated, one row each."""
    rows: np.ndarray
    """Positions among the active points of the points being evaluated (a position may
    repeat: several step lengths of one point)."""


@dataclass(frozen=True)
class Step:
    """A proposed Newton step for the active points and what its trials may reuse."""

    dx: np.ndarray
    """(k, n) step; a row that is not finite has no step (the point is given up in "retry")."""
    context: Any = None


Restart = Callable[
    [np.ndarray, np.ndarray, np.ndarray, E, np.ndarray], tuple[np.ndarray, np.ndarray, E]
]
"""restart(index, x, converged, evaluation, rows) of the points `index` that leave (their
unknowns x, whether they converged, their rows `rows` of the evaluation of the active points)
-> (positions among them that start again, their new unknowns, and the evaluation with those
rows replaced by the system's evaluation at the new unknowns; never written to in place)."""


class NewtonSystem(Protocol[E]):
    """A nonlinear system of many independent points."""

    def evaluate(self, x: np.ndarray, index: np.ndarray, near: Near[E] | None) -> E:
        """The equations at unknowns x (k, n) of the points `index`."""
        ...

    def norm(self, evaluation: E) -> np.ndarray:
        """Residual size per point (inf where not finite); converged below the tolerance."""
        ...

    def step(self, x: np.ndarray, evaluation: E, index: np.ndarray) -> Step:
        """The Newton step from points x with their evaluation."""
        ...


@dataclass
class NewtonResult(Generic[E]):
    """Per-point outcome of `newton` (m points)."""

    x: np.ndarray
    """The final unknowns (the last accepted point)."""
    converged: np.ndarray
    status: np.ndarray
    """Status code per point."""
    iterations: np.ndarray
    residual: np.ndarray
    """Residual size at `x` (NaN where not finite)."""
    evaluation: E | None
    """The system's evaluation at `x` for every point (None if no point was evaluated)."""


def newton(
    system: NewtonSystem[E],
    x0: np.ndarray,
    *,
    tolerance: float,
    max_iterations: int,
    damping: Literal["line_search", "retry"] = "line_search",
    halvings: int = 6,
    stall_window: int | None = None,
    stall_reduction: float = 10.0,
    min_fraction: float = 1.0 / 64.0,
    active_set: bool = True,
    batch_rows: int = 0,
    restart: Restart[E] | None = None,
) -> NewtonResult[E]:
    """Solve the system for every point of x0 (m, n) at once.

    Parameters
    ----------
    system : The equations.
    x0 : Starting points (m, n).
    tolerance : Converged where `system.norm` falls below it.
    max_iterations : Iterations before a point is given up.
    damping : "line_search" or "retry" (see the module docstring).
    halvings : Line search: step halvings per iteration.
    stall_window, stall_reduction : A point whose residual did not shrink by the factor
        `stall_reduction` over `stall_window` iterations is given up as stalled (None: never).
    min_fraction : Retry: the smallest share of a step tried.
    active_set : Line search: False keeps every point iterating until all have converged (a
        system cheap enough that shrinking its arrays gains nothing, and whose converged points
        should keep refining with the others).
    batch_rows : Line search: when the points still halving times the trials they have left
        are at most this many rows, those trials are one evaluation (0: one per halving).
    restart : Line search (with `active_set`): points to start again as they leave (see
        `Restart`); a point's result is that of its last run.
    """
    if restart is not None and not (damping == "line_search" and active_set):
        raise ValueError("restart needs the line search on an active set")
    if damping == "line_search":
        return _line_search(
            system,
            x0,
            tolerance,
            max_iterations,
            halvings,
            stall_window,
            stall_reduction,
            active_set,
            batch_rows,
            restart,
        )
    return _retry(
        system, x0, tolerance, max_iterations, stall_window, stall_reduction, min_fraction
    )


def _store(final: E | None, m: int, index: np.ndarray, ev: E, rows: np.ndarray | None = None) -> E:
    """Put the evaluation of the points `index` (of m; `ev`'s rows `rows`, all with None) into
    the full-size `final`, in place: `final` is made here (its arrays are its own), so points
    leaving over many iterations cost their rows, not a copy of `final` each time."""
    if final is None:
        if rows is None and index.size == m and np.array_equal(index, np.arange(m)):
            # Every point at once, the last store: the evaluation itself (never written to).
            return ev
        final = records.blank(ev, m)
    return records.fill(final, index, ev, rows)


def _line_search(
    system: NewtonSystem[E],
    x0: np.ndarray,
    tolerance: float,
    max_iterations: int,
    halvings: int,
    stall_window: int | None,
    stall_reduction: float,
    active_set: bool,
    batch_rows: int,
    restart: Restart[E] | None,
) -> NewtonResult[E]:
    m = x0.shape[0]
    x = x0.copy()
    converged = np.zeros(m, dtype=bool)
    iterations = np.zeros(m, dtype=int)
    residual = np.full(m, np.inf)
    window = stall_window or 1
    history = np.full((m, window), np.inf)
    stalled = np.zeros(m, dtype=bool)
    start = np.zeros(m, dtype=int)
    """The iteration at which each point's current run began (later than 0 once restarted)."""
    active = np.arange(m)
    ev: E | None = None
    ev_norm: np.ndarray | None = None
    final: E | None = None
    it = -1
    while active.size:
        it += 1
        if ev is None:
            ev = system.evaluate(x[active], active, None)
        # The line search measured its trials already (a norm is per point): not again.
        norm = system.norm(ev) if ev_norm is None else ev_norm
        while True:
            local = it - start[active] if restart is not None else it
            residual[active] = norm
            iterations[active] = local
            done = norm < tolerance
            if active_set:
                converged[active[done]] = True
            else:
                converged[active] = done
            keep = ~done & (local < max_iterations)
            if stall_window is not None:
                slot = local % window
                oldest = history[active, slot]
                # A residual that is not finite did not shrink either (NaN compares false): such
                # a point would otherwise run all its iterations and halvings to end NaN anyway.
                stuck = (
                    ~done
                    & (local >= window)
                    & ((norm > oldest / stall_reduction) | ~np.isfinite(norm))
                )
                stalled[active[stuck]] = True
                keep &= ~stuck
            if restart is None or np.all(keep):
                break
            out = np.flatnonzero(~keep)
            again, x_again, ev_again = restart(
                active[out], x[active[out]], converged[active[out]], ev, out
            )
            if again.size == 0:
                break
            # A new run from the restarted points' own evaluation, checked as its iteration 0.
            rows = out[again]
            points = active[rows]
            converged[points] = False
            stalled[points] = False
            history[points] = np.inf
            start[points] = it
            x[points] = x_again
            ev = ev_again
            norm = system.norm(ev)
        if stall_window is not None:
            # Once the restarts are settled: a restarted point's window starts with this norm.
            history[active, slot] = norm
        if not np.any(keep):
            final = _store(final, m, active, ev)
            break
        if not active_set:
            keep[:] = True
        if not np.all(keep):
            leaving = np.flatnonzero(~keep)
            final = _store(final, m, active[leaving], ev, leaving)
        if np.all(keep):
            base = ev  # every point iterates on: no copy of the evaluation
        else:
            kept = np.flatnonzero(keep)  # positions: a quarter faster than a mask per array
            active, norm = active[kept], norm[kept]
            base = records.take(ev, kept)
        xa = x[active]
        proposed = system.step(xa, base, active)
        dx = proposed.dx
        # Halve the step where the residual did not decrease; each point keeps the evaluation of
        # the step it takes, which is the next iteration's base evaluation. Once few points are
        # left, all their remaining halvings are evaluated in one call (the same trial points,
        # the first that improves is taken): a call's fixed cost, not one per halving.
        lam = np.ones(active.size)
        trial = np.arange(active.size)
        ev = base
        ev_norm = np.empty(active.size)
        for attempt in range(halvings + 1):
            left = halvings - attempt
            if attempt > 0 and trial.size * (left + 1) <= batch_rows:
                ev = _all_halvings(
                    system, base, proposed, xa, dx, norm, active, trial, lam, left, ev, ev_norm
                )
                break
            step_t = lam[trial, None] * dx[trial]
            near = Near(base, proposed.context, step_t, trial)
            ev_t = system.evaluate(xa[trial] + step_t, active[trial], near)
            ev = ev_t if trial.size == active.size else records.scatter(ev, trial, ev_t)
            norm_t = system.norm(ev_t)
            ev_norm[trial] = norm_t
            better = norm_t < norm[trial]
            trial = trial[~better]
            if trial.size == 0 or attempt == halvings:
                break
            lam[trial] *= 0.5
        x[active] = xa + lam[:, None] * dx
    residual[~np.isfinite(residual)] = np.nan
    status = np.where(
        converged, Status.CONVERGED, np.where(stalled, Status.STALLED, Status.MAX_ITERATIONS)
    )
    status = np.where(np.isnan(residual), Status.NOT_FINITE, status)
    return NewtonResult(x, converged, status, iterations, residual, final)


def _all_halvings(
    system: NewtonSystem[E],
    base: E,
    proposed: Step,
    xa: np.ndarray,
    dx: np.ndarray,
    norm: np.ndarray,
    active: np.ndarray,
    trial: np.ndarray,
    lam: np.ndarray,
    left: int,
    ev: E,
    ev_norm: np.ndarray,
) -> E:
    """The rest of the line search of the points `trial` in one call: step shares lam, lam/2,
    ... (`left` halvings); each point takes the first share that reduces its residual, else the
    shortest, as the halvings one at a time would (`lam` and the chosen trials' norms in
    `ev_norm` are updated). Returns `ev` with the chosen trials' evaluations."""
    tries = left + 1
    rows = np.repeat(trial, tries)
    shares = (lam[trial][:, None] * 0.5 ** np.arange(tries)[None, :]).reshape(-1)
    step_t = shares[:, None] * dx[rows]
    near = Near(base, proposed.context, step_t, rows)
    ev_t = system.evaluate(xa[rows] + step_t, active[rows], near)
    norm_t = system.norm(ev_t)
    better = (norm_t < norm[rows]).reshape(trial.size, tries)
    first = np.where(better.any(axis=1), np.argmax(better, axis=1), tries - 1)
    pick = np.arange(trial.size) * tries + first
    lam[trial] = shares[pick]
    ev_norm[trial] = norm_t[pick]
    return records.scatter(ev, trial, records.take(ev_t, pick))


def _retry(
    system: NewtonSystem[E],
    x0: np.ndarray,
    tolerance: float,
    max_iterations: int,
    stall_window: int | None,
    stall_reduction: float,
    min_fraction: float,
) -> NewtonResult[E]:
    m = x0.shape[0]
    converged = np.zeros(m, dtype=bool)
    iterations = np.zeros(m, dtype=int)
    best = x0.copy()
    best_norm = np.full(m, np.inf)
    step = np.zeros_like(x0)
    lam = np.ones(m)
    window = stall_window or 1
    history = np.full((m, window), np.inf)
    stalled = np.zeros(m, dtype=bool)
    active = np.arange(m)
    final: E | None = None
    for it in range(max_iterations + 1):
        if active.size == 0:
            break
        trial = best[active] + lam[active, None] * step[active]
        ev = system.evaluate(trial, active, None)
        norm = system.norm(ev)
        iterations[active] = it
        better = norm < best_norm[active]
        # A trial that failed or did not reduce the residual is retried with half the step.
        accept = active[better]
        best[accept] = trial[better]
        best_norm[accept] = norm[better]
        if np.any(better):
            final = _store(final, m, accept, ev, np.flatnonzero(better))
        done = better & (norm < tolerance)
        converged[active[done]] = True
        lam[active[~better]] *= 0.5
        # Give up where halving no longer helps (no solution at this step) ...
        hopeless = ~better & (lam[active] < min_fraction)
        # ... or where the residual stalls.
        if stall_window is not None:
            slot = it % window
            stuck = (it >= window) & (best_norm[active] > history[active, slot] / stall_reduction)
            stalled[active[stuck & ~done]] = True
            hopeless |= stuck
            history[active, slot] = best_norm[active]
        if it == max_iterations:
            break
        # New steps from the accepted points.
        renew = better & ~done
        if np.any(renew):
            idx = np.flatnonzero(renew)
            dx = system.step(trial[idx], records.take(ev, idx), active[idx]).dx
            ok = np.all(np.isfinite(dx), axis=-1)
            moved = active[idx]
            step[moved] = np.where(ok[:, None], dx, 0.0)
            lam[moved] = 1.0
            hopeless[idx] |= ~ok
        active = active[~done & ~hopeless]
    best_norm[~np.isfinite(best_norm)] = np.nan
    status = np.where(
        converged, Status.CONVERGED, np.where(stalled, Status.STALLED, Status.MAX_ITERATIONS)
    )
    status = np.where(np.isnan(best_norm) & ~converged, Status.NOT_FINITE, status)
    return NewtonResult(best, converged, status, iterations, best_norm, final)
