"""Constrained optimisation of setup (and analysis) parameters by zero-order methods (SPEC §9).

The paper's inverse problems: the driver input (β, δ of a `solve` point with N = 0) that gives
the most lateral acceleration, and the weight and aero distribution that gives the most trimmed
lateral acceleration with a reasonable balance. An optimisation minimises or maximises one
output of an analysis, keeps other outputs within bounds, and takes continuous (`min`, `max`)
and discrete (`values`) parameters; parameters, analyses and outputs are those of a study
(`cornerlab.study`), and so are the checks made before the first evaluation.

Methods (docs/decisions.md has the comparison on the worked examples that chose `auto`):

- `cobyqa`: scipy's derivative-free trust-region method (quadratic models) with the
  constraints as such; continuous parameters only, one evaluation at a time, from the base
  setup (a local method); the fewest evaluations on the worked examples.
- `tpe`: optuna's multivariate Tree-structured Parzen Estimator with its constraint handling;
  continuous and discrete parameters; proposes `batch` points at a time (constant liar), so a
  batch runs in parallel; stops when `patience` evaluations bring no better feasible point.
- `differential_evolution`: scipy's, one generation (the population) per batch, discrete
  parameters as integer indices, constraints by scipy's feasibility rules.
- `auto` (default): `cobyqa` when every parameter is continuous, else `tpe`.

Every evaluation is kept (`evaluations`); failed points (no equilibrium, no trim line) are
infeasible, never an exception. Seeded: the same spec gives the same evaluations on any executor
(the batch size is part of the spec, not the machine).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cornerlab import SOLVER_VERSION
from cornerlab.kinds.base import ParamError
from cornerlab.parallel import Executor, SerialExecutor
from cornerlab.progress import Cancelled, Progress
from cornerlab.study import (
    MAX_PARAMETERS,
    AnalysisSpec,
    Outcome,
    Parameter,
    ParameterSpec,
    StudyContext,
    check_samples,
    check_spec,
    evaluate,
    param_error,
    prepare,
    run_samples,
)
from cornerlab.sweep import set_parameter

Method = Literal["auto", "tpe", "differential_evolution", "cobyqa"]
DEFAULT_METHOD: Method = "auto"
"""`cobyqa` when every parameter is continuous, else `tpe` (docs/decisions.md)."""
MAX_BUDGET = 5000
"""Most evaluations of one optimisation (each is a full analysis)."""
PROPOSALS_PER_EVALUATION = 10
"""A method that keeps proposing points already evaluated (a small discrete space) is stopped
after this many proposals per evaluation of the budget."""
CORNER_CHECK_LIMIT = 10
"""Up to this many setup parameters every corner of the parameter box is checked against the
setup schema before the first evaluation (its bounds between fields are linear, so the corners
decide); above it each parameter's ends are checked alone."""
MISSING_MARGIN = 1.0e3
"""Constraint margin given to the methods where the output is missing: far outside any band."""

__all__ = [
    "DEFAULT_METHOD",
    "ConstraintSpec",
    "ObjectiveSpec",
    "OptimiseSpec",
    "check_optimise_spec",
    "optimise_result",
]


class ObjectiveSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    output: str
    sense: Literal["min", "max"] = "max"


class ConstraintSpec(BaseModel):
    """Bounds on one output; `min`, `max` or both."""

    model_config = ConfigDict(extra="forbid")

    output: str
    min: float | None = None
    max: float | None = None

    @model_validator(mode="after")
    def _bounds(self) -> ConstraintSpec:
        if self.min is None and self.max is None:
            raise ValueError("needs min, max or both")
        for name in ("min", "max"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"{name} must be finite (got {value})")
        if self.min is not None and self.max is not None and not self.min <= self.max:
            raise ValueError(f"min must be <= max (got {self.min:g} and {self.max:g})")
        return self

    @property
    def scale(self) -> float:
        """What a violation is measured in: the band's width, else the bound's size (or 1)."""
        if self.min is not None and self.max is not None and self.max > self.min:
            return self.max - self.min
        bound = self.min if self.min is not None else self.max
        return max(abs(float(bound or 0.0)), 1.0)

    def margin(self, value: float) -> float:
        """Signed distance outside the bounds in units of `scale` (≤ 0 holds); inf for NaN."""
        if not math.isfinite(value):
            return math.inf
        worst = -math.inf
        if self.min is not None:
            worst = max(worst, self.min - value)
        if self.max is not None:
            worst = max(worst, value - self.max)
        return worst / self.scale


class OptimiseSpec(BaseModel):
    """An optimisation (SPEC §9)."""

    model_config = ConfigDict(extra="forbid")

    parameters: list[ParameterSpec] = Field(
        min_length=1,
        max_length=MAX_PARAMETERS,
        description="Setup paths (or `params.<name>`): continuous (`min`, `max`) or discrete "
        "(`values`).",
    )
    analysis: AnalysisSpec = Field(description="The analysis each evaluation runs.")
    objective: ObjectiveSpec = Field(description="The output to maximise or minimise.")
    constraints: list[ConstraintSpec] = Field(
        default_factory=list, max_length=20, description="Bounds on other outputs."
    )
    budget: int = Field(100, ge=2, le=MAX_BUDGET, description="Most evaluations.")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="Seed of the method.")
    method: Method = Field(
        DEFAULT_METHOD,
        description="`auto` (cobyqa for continuous parameters, else tpe), `cobyqa`, `tpe` or "
        "`differential_evolution`.",
    )
    batch: int = Field(
        8,
        ge=1,
        le=256,
        description="Points proposed together (and run in parallel); part of the result's "
        "identity, so fixed by the spec rather than by the machine. differential_evolution: "
        "the population (at least 4 per parameter); cobyqa: always 1.",
    )
    patience: int | None = Field(
        None,
        ge=1,
        le=MAX_BUDGET,
        description="tpe: stop (converged) after this many evaluations without a better "
        "feasible point; default a third of the budget, at least 25.",
    )
    tolerance: float = Field(
        1e-4,
        gt=0.0,
        lt=1.0,
        description="Relative change of the objective that counts as no improvement (tpe), "
        "differential_evolution's population tolerance, cobyqa's final trust radius.",
    )

    @property
    def resolved_method(self) -> Method:
        """The method that runs: `auto` is cobyqa for continuous parameters only, else tpe."""
        if self.method != "auto":
            return self.method
        return "tpe" if any(p.values is not None for p in self.parameters) else "cobyqa"

    @model_validator(mode="after")
    def _checks(self) -> OptimiseSpec:
        seen: set[str] = set()
        for n, p in enumerate(self.parameters):
            if p.path in seen:
                raise ValueError(f"parameters[{n}].path {p.path!r} is given twice")
            seen.add(p.path)
            if p.count is not None:
                raise ValueError(f"parameters[{n}].count is for a study's grid, not here")
        if self.method == "cobyqa":
            for n, p in enumerate(self.parameters):
                if p.values is not None:
                    raise ValueError(
                        f"parameters[{n}].values cannot be used with method cobyqa: it takes "
                        "continuous parameters only (use tpe or differential_evolution)"
                    )
        return self


def check_optimise_spec(spec: Any) -> OptimiseSpec:
    """The validated optimisation spec; ParamError naming the field."""
    return check_spec(OptimiseSpec, spec)


# --- evaluations ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Evaluation:
    index: int
    values: tuple[float, ...]
    outcome: Outcome
    objective: float
    """The output to optimise (NaN if missing)."""
    loss: float
    """What the methods minimise: ±objective (NaN if missing)."""
    margins: tuple[float, ...]
    """Each constraint's signed violation (≤ 0 holds; inf if its output is missing)."""

    @property
    def violation(self) -> float:
        return float(sum(max(0.0, m) for m in self.margins))

    @property
    def feasible(self) -> bool:
        return math.isfinite(self.loss) and all(m <= 0.0 for m in self.margins)


class _Stop(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class _Evaluator:
    """Runs batches of points on the executor, keeps the history, enforces the budget."""

    def __init__(
        self,
        context: StudyContext,
        spec: OptimiseSpec,
        executor: Executor,
        seconds_per_sample: float,
        progress: Progress | None,
        cancelled: Cancelled | None,
    ) -> None:
        self.context = context
        self.spec = spec
        self.executor = executor
        self.seconds = seconds_per_sample
        self.progress = progress
        self.cancelled = cancelled
        self.history: list[Evaluation] = []
        self.known: dict[tuple[float, ...], Evaluation] = {}
        self.proposals = 0
        """Points proposed by the method, repeats included."""
        names = context.outputs
        self.objective_column = names.index(spec.objective.output)
        self.constraint_columns = [names.index(c.output) for c in spec.constraints]
        self.sign = -1.0 if spec.objective.sense == "max" else 1.0
        self.space_size = math.prod(
            len(p.values) if p.values is not None else MAX_BUDGET + 1 for p in context.parameters
        )
        """Points a space of discrete parameters has (more than any budget otherwise)."""

    def record(self, values: tuple[float, ...], outcome: Outcome) -> Evaluation:
        objective = outcome.outputs[self.objective_column]
        margins = tuple(
            c.margin(outcome.outputs[k])
            for c, k in zip(self.spec.constraints, self.constraint_columns, strict=True)
        )
        evaluation = Evaluation(
            index=len(self.history),
            values=values,
            outcome=outcome,
            objective=objective,
            loss=self.sign * objective if math.isfinite(objective) else math.nan,
            margins=margins,
        )
        self.history.append(evaluation)
        self.known[values] = evaluation
        if self.progress is not None:
            self.progress(min(1.0, len(self.history) / self.spec.budget))
        return evaluation

    def run(self, points: Sequence[Sequence[float]], *, proposed: bool = True) -> list[Evaluation]:
        """The evaluations of `points` (repeats reuse the earlier one); raises _Stop once the
        budget or the proposal limit is spent or the run is cancelled. `proposed=False`: a
        look-up of points the method proposed before (not counted as proposals)."""
        rows = [tuple(float(v) for v in p) for p in points]
        if proposed:
            self.proposals += len(rows)
        new: list[tuple[float, ...]] = []
        for row in rows:
            if row not in self.known and row not in new:
                new.append(row)
        room = self.spec.budget - len(self.history)
        if room <= 0 and new:
            raise _Stop("budget")
        run = new[:room]
        if run:
            outcomes = run_samples(
                self.context,
                np.array(run, dtype=float),
                self.executor,
                seconds_per_sample=self.seconds,
                cancelled=self.cancelled,
            )
            for row, outcome in zip(run, outcomes, strict=True):
                if outcome is not None:
                    self.record(row, outcome)
            if any(o is None for o in outcomes):
                raise _Stop("cancelled")
        if len(run) < len(new):
            raise _Stop("budget")
        if len(self.history) >= self.space_size:
            raise _Stop("space_evaluated")
        if self.proposals > PROPOSALS_PER_EVALUATION * self.spec.budget:
            raise _Stop("repeating")
        return [self.known[row] for row in rows]

    def best(self) -> Evaluation | None:
        """The feasible evaluation with the least loss (earliest on ties), else the one nearest
        feasibility."""
        feasible = [e for e in self.history if e.feasible]
        if feasible:
            return min(feasible, key=lambda e: (e.loss, e.index))
        finite = [e for e in self.history if math.isfinite(e.violation)]
        if finite:
            return min(
                finite,
                key=lambda e: (e.violation, e.loss if math.isfinite(e.loss) else math.inf),
            )
        return self.history[0] if self.history else None


# --- methods ----------------------------------------------------------------------------------


def _inside(parameters: Sequence[Parameter], values: Sequence[float]) -> bool:
    for p, v in zip(parameters, values, strict=True):
        if p.values is not None:
            if v not in p.values:
                return False
        elif not p.low <= v <= p.high:
            return False
    return True


def _run_tpe(
    ev: _Evaluator, parameters: Sequence[Parameter], start: tuple[float, ...] | None
) -> bool:
    """optuna TPE, `batch` asks per round; True when it stopped on patience."""
    import optuna

    spec = ev.spec
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [f"p{j}" for j in range(len(parameters))]
    distributions: dict[str, optuna.distributions.BaseDistribution] = {}
    for name, p in zip(names, parameters, strict=True):
        if p.values is not None:
            distributions[name] = optuna.distributions.CategoricalDistribution(list(p.values))
        else:
            distributions[name] = optuna.distributions.FloatDistribution(p.low, p.high)

    sampler = optuna.samplers.TPESampler(
        seed=spec.seed,
        multivariate=True,
        constant_liar=True,
        n_startup_trials=max(len(parameters) + 1, min(10, spec.budget // 4)),
    )
    study = optuna.create_study(direction="minimize", sampler=sampler)
    if start is not None:
        study.enqueue_trial(dict(zip(names, start, strict=True)))
    patience = spec.patience or max(25, spec.budget // 3)
    best = math.inf
    since = 0
    worst = 0.0
    while True:
        size = max(1, min(spec.batch, spec.budget - len(ev.history)))
        trials = [study.ask(distributions) for _ in range(size)]
        points = [tuple(float(t.params[name]) for name in names) for t in trials]
        # Trials left without an evaluation (budget, cancel) stay unfinished; nothing reads them.
        found = ev.run(points)
        for trial, e in zip(trials, found, strict=True):
            if math.isfinite(e.loss):
                worst = max(worst, e.loss)
            loss = e.loss if math.isfinite(e.loss) else worst + abs(worst) + 1.0
            # The sampler ranks infeasible trials by their total violation (margins > 0).
            for n, margin in enumerate(e.margins):
                trial.set_constraint(f"c{n}", margin if math.isfinite(margin) else MISSING_MARGIN)
            study.tell(trial, loss)
            improved = e.feasible and e.loss < best - spec.tolerance * max(abs(best), 1e-12)
            if e.feasible and (improved or not math.isfinite(best)):
                best = e.loss
                since = 0
            else:
                since += 1
        if math.isfinite(best) and since >= patience:
            return True


def _run_differential_evolution(
    ev: _Evaluator, parameters: Sequence[Parameter], start: tuple[float, ...] | None
) -> bool:
    """scipy differential evolution, one generation per batch; True when it converged.

    Vectorised: scipy asks for the constraints of a whole generation first (one batch on the
    executor), then for the objective of its feasible members (already evaluated). A point
    whose objective is missing is infeasible through one more constraint, so scipy's
    feasibility rules (Lampinen's) rank it below every feasible point.
    """
    from scipy.optimize import NonlinearConstraint, differential_evolution

    spec = ev.spec
    k = len(parameters)
    bounds = []
    integrality = []
    for p in parameters:
        if p.values is not None:
            bounds.append((0.0, float(len(p.values) - 1)))
            integrality.append(True)
        else:
            bounds.append((p.low, p.high))
            integrality.append(False)
    popsize = max(1, math.ceil(max(spec.batch, 4 * k) / k))
    generations = spec.budget // (popsize * k)
    if generations < 2:
        raise param_error(
            "budget",
            f"is too small for differential_evolution: one generation is {popsize * k} "
            f"evaluations; give at least {2 * popsize * k}",
        )

    def decode(column: np.ndarray) -> tuple[float, ...]:
        out = []
        for p, v in zip(parameters, column, strict=True):
            if p.values is not None:
                out.append(float(p.values[int(np.rint(v))]))
            else:
                out.append(float(v))
        return tuple(out)

    def evaluations(x: np.ndarray, proposed: bool = True) -> list[Evaluation]:
        columns = np.asarray(x, dtype=float).reshape(k, -1)
        return ev.run([decode(columns[:, j]) for j in range(columns.shape[1])], proposed=proposed)

    def margins(x: np.ndarray) -> np.ndarray:
        rows = [
            [m if math.isfinite(m) else MISSING_MARGIN for m in e.margins]
            + [0.0 if math.isfinite(e.loss) else MISSING_MARGIN]
            for e in evaluations(x)
        ]
        return np.array(rows, dtype=float).T

    def loss(x: np.ndarray) -> np.ndarray:
        # Asked after the constraints of the same members: look-ups only.
        return np.array([e.loss for e in evaluations(x, proposed=False)], dtype=float)

    x0 = None
    if start is not None:
        x0 = np.array(
            [
                float(p.values.index(v)) if p.values is not None else v
                for p, v in zip(parameters, start, strict=True)
            ]
        )
    with warnings.catch_warnings():
        # "vectorized updating is deferred": the generation is the batch, as intended.
        warnings.simplefilter("ignore", UserWarning)
        result = differential_evolution(
            loss,
            bounds,
            maxiter=generations - 1,
            popsize=popsize,
            tol=spec.tolerance,
            rng=np.random.default_rng(spec.seed),
            polish=False,
            init="latinhypercube",
            updating="deferred",
            vectorized=True,
            constraints=NonlinearConstraint(margins, -np.inf, 0.0),
            integrality=np.array(integrality) if any(integrality) else None,
            x0=x0,
        )
    return bool(result.success) and "maximum number" not in str(result.message).lower()


def _run_cobyqa(
    ev: _Evaluator, parameters: Sequence[Parameter], start: tuple[float, ...] | None
) -> bool:
    """scipy COBYQA in the unit box from the base (or the box's centre); True on success."""
    from scipy.optimize import Bounds, NonlinearConstraint, minimize

    spec = ev.spec
    low = np.array([p.low for p in parameters])
    span = np.array([p.high - p.low for p in parameters])
    u0 = (np.asarray(start) - low) / span if start is not None else np.full(len(parameters), 0.5)

    def at(u: np.ndarray) -> Evaluation:
        values = tuple(float(v) for v in low + np.clip(u, 0.0, 1.0) * span)
        # COBYQA asks for the objective and the constraints of a point separately.
        return ev.known.get(values) or ev.run([values])[0]

    worst: list[float] = []

    def fun(u: np.ndarray) -> float:
        # A failed point is worse than any seen, but not by so much that it wrecks the
        # quadratic model the method fits through it.
        e = at(u)
        if math.isfinite(e.loss):
            worst[:] = [max(worst[0], e.loss) if worst else e.loss]
            return e.loss
        high = worst[0] if worst else 0.0
        return high + 0.1 * abs(high) + 1.0

    constraints = []
    if spec.constraints:
        constraints.append(
            NonlinearConstraint(
                # A missing constraint output counts as one band width outside.
                lambda u: np.array([m if math.isfinite(m) else 1.0 for m in at(u).margins]),
                -np.inf,
                0.0,
            )
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = minimize(
            fun,
            u0,
            method="COBYQA",
            bounds=Bounds(np.zeros(len(parameters)), np.ones(len(parameters))),
            constraints=constraints,
            options={
                "maxfev": spec.budget,
                "initial_tr_radius": 0.25,
                "final_tr_radius": spec.tolerance,
            },
        )
    return bool(result.success)


_METHODS: dict[str, Callable[[_Evaluator, Sequence[Parameter], tuple[float, ...] | None], bool]] = {
    "tpe": _run_tpe,
    "differential_evolution": _run_differential_evolution,
    "cobyqa": _run_cobyqa,
}


# --- the answer -------------------------------------------------------------------------------


def _check_box(context: StudyContext) -> None:
    """The corners of the box of setup parameters give valid setups (bounds between fields,
    such as the CG inside the wheelbase, are linear: the corners decide)."""
    import itertools

    columns = [k for k, p in enumerate(context.parameters) if p.target == "setup"]
    if not columns or len(columns) > CORNER_CHECK_LIMIT:
        return
    base = np.array([p.base for p in context.parameters], dtype=float)
    corners = []
    for ends in itertools.product(*(context.parameters[k].ends() for k in columns)):
        row = base.copy()
        row[columns] = ends
        corners.append(row)
    try:
        check_samples(context, np.array(corners), "corner")
    except ParamError as exc:
        raise param_error("parameters", f"a corner of their box {exc.message}") from exc


def optimise_result(
    setup_dict: dict[str, Any],
    spec: Any,
    *,
    base_dir: str | Path | None = None,
    tyre_text: Callable[[str], str] | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    executor: Executor | None = None,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
    track_text: Callable[[str], str] | None = None,
) -> dict[str, Any]:
    """Run an optimisation (SPEC §9) and return its result JSON (NaN inside; see
    `to_jsonable`).

    Parameters are as `cornerlab.study.study_result`'s. A cancelled optimisation returns the
    evaluations it finished (`stop_reason` `cancelled`).

    Returns
    -------
    `{"kind": "optimise", "solver_version", "setup", "spec", "method", "parameters",
    "objective", "constraints", "best": {"index", "values", "outputs", "feasible",
    "constraints", "setup", "note"}, "base", "evaluations": [{"index", "values", "outputs",
    "feasible", "status", "violation"}], "converged", "stop_reason", "cancelled", "summary",
    "runner"}`;
    `best.setup` is the setup JSON with the best values written in (null when only analysis
    parameters were optimised), ready to store as a revision with `best.note`.
    """
    s = check_optimise_spec(spec)
    outputs = [s.objective.output] + [c.output for c in s.constraints]
    unique = list(dict.fromkeys(outputs))

    def output_field(n: int) -> str:
        name = unique[n]
        if name == s.objective.output:
            return "objective.output"
        return f"constraints[{[c.output for c in s.constraints].index(name)}].output"

    prepared = prepare(
        setup_dict,
        s.parameters,
        s.analysis,
        unique,
        base_dir=base_dir,
        tyre_text=tyre_text,
        setup_name=setup_name,
        setup_sha256=setup_sha256,
        output_field=output_field,
        track_text=track_text,
    )
    context = prepared.context
    parameters = context.parameters
    _check_box(context)
    executor = executor or SerialExecutor()

    base_values = tuple(p.base for p in parameters)
    base_outcome = evaluate(context, base_values)
    ev = _Evaluator(context, s, executor, base_outcome.seconds, progress, cancelled)
    start: tuple[float, ...] | None = None
    if _inside(parameters, base_values):
        ev.record(base_values, base_outcome)
        start = base_values
    try:
        converged = _METHODS[s.resolved_method](ev, parameters, start)
        stop_reason = "converged" if converged else "budget"
    except _Stop as stop:
        # Every point of a discrete space evaluated: the best is the optimum.
        converged = stop.reason == "space_evaluated"
        stop_reason = stop.reason
    if stop_reason == "budget" and len(ev.history) < s.budget and s.resolved_method != "tpe":
        # The method ended on its own iteration limit before spending the budget.
        stop_reason = "iterations"
    if progress is not None and stop_reason != "cancelled":
        progress(1.0)  # a method that converged early is done
    best = ev.best()
    names = context.outputs

    def evaluation_json(e: Evaluation) -> dict[str, Any]:
        body: dict[str, Any] = {
            "index": e.index,
            "values": {p.path: v for p, v in zip(parameters, e.values, strict=True)},
            "outputs": _outputs(names, e.outcome.outputs),
            "feasible": e.feasible,
            "status": e.outcome.status,
            "violation": e.violation,
        }
        if e.outcome.error:
            body["error"] = e.outcome.error
        return body

    best_json: dict[str, Any] | None = None
    if best is not None:
        best_json = evaluation_json(best)
        best_json["constraints"] = _constraints(s, names, best)
        best_json["setup"] = _best_setup(prepared.setup_dict, parameters, best.values)
        best_json["note"] = _note(s, parameters, base_values, best, len(ev.history), converged)
    return {
        "kind": "optimise",
        "solver_version": SOLVER_VERSION,
        "setup": {
            "name": prepared.setup_name,
            "sha256": prepared.setup_sha256,
            "tyre_sha256": prepared.tyre_sha256,
        },
        "spec": s.model_dump(mode="json"),
        "method": s.resolved_method,
        "analysis": {"kind": context.kind, "params": context.params},
        "parameters": [
            {"path": p.path, "target": p.target, "base": p.base}
            | (
                {"values": list(p.values)}
                if p.values is not None
                else {"min": p.low, "max": p.high}
            )
            for p in parameters
        ],
        "objective": s.objective.model_dump(),
        "constraints": [c.model_dump() for c in s.constraints],
        "best": best_json,
        "base": {
            "values": {p.path: v for p, v in zip(parameters, base_values, strict=True)},
            "outputs": _outputs(names, base_outcome.outputs),
            "feasible": _feasible(s, names, base_outcome),
            "status": base_outcome.status,
            "in_box": start is not None,
        },
        "evaluations": [evaluation_json(e) for e in ev.history],
        "converged": converged,
        "stop_reason": stop_reason,
        "cancelled": stop_reason == "cancelled",
        "summary": {
            "evaluations": len(ev.history),
            "budget": s.budget,
            "proposals": ev.proposals,
            "feasible": sum(e.feasible for e in ev.history),
            "failed": sum(e.outcome.status != "done" for e in ev.history),
            "best_index": None if best is None else best.index,
        },
        "runner": executor.name,
    }


def _outputs(names: Sequence[str], values: Sequence[float]) -> dict[str, float | None]:
    return {n: (float(v) if math.isfinite(v) else None) for n, v in zip(names, values, strict=True)}


def _feasible(spec: OptimiseSpec, names: Sequence[str], outcome: Outcome) -> bool:
    objective = outcome.outputs[names.index(spec.objective.output)]
    return math.isfinite(objective) and all(
        c.margin(outcome.outputs[names.index(c.output)]) <= 0.0 for c in spec.constraints
    )


def _constraints(spec: OptimiseSpec, names: Sequence[str], e: Evaluation) -> list[dict[str, Any]]:
    out = []
    for c, margin in zip(spec.constraints, e.margins, strict=True):
        value = e.outcome.outputs[names.index(c.output)]
        out.append(
            {
                "output": c.output,
                "min": c.min,
                "max": c.max,
                "value": float(value) if math.isfinite(value) else None,
                "satisfied": margin <= 0.0,
            }
        )
    return out


def _best_setup(
    setup_dict: dict[str, Any], parameters: Sequence[Parameter], values: Sequence[float]
) -> dict[str, Any] | None:
    if not any(p.target == "setup" for p in parameters):
        return None
    out = setup_dict
    for p, v in zip(parameters, values, strict=True):
        if p.target == "setup":
            out = set_parameter(out, p.key, float(v))
    return out


def _note(
    spec: OptimiseSpec,
    parameters: Sequence[Parameter],
    base: Sequence[float],
    best: Evaluation,
    evaluations: int,
    converged: bool,
) -> str:
    """How the best setup was found, for the revision it may be stored as."""
    sense = "maximise" if spec.objective.sense == "max" else "minimise"
    bounds = []
    for c in spec.constraints:
        if c.min is not None and c.max is not None:
            bounds.append(f"{c.min:g} <= {c.output} <= {c.max:g}")
        elif c.min is not None:
            bounds.append(f"{c.output} >= {c.min:g}")
        else:
            bounds.append(f"{c.output} <= {c.max:g}")
    subject = f" subject to {', '.join(bounds)}" if bounds else ""
    changes = ", ".join(
        f"{p.path} {b:.6g} -> {v:.6g}"
        for p, b, v in zip(parameters, base, best.values, strict=True)
    )
    state = "converged" if converged else "not converged"
    held = "all constraints hold" if best.feasible else "constraints NOT satisfied"
    return (
        f"cornerlab optimise ({spec.resolved_method}, seed {spec.seed}, {evaluations} of "
        f"{spec.budget} evaluations, {state}): {sense} {spec.objective.output} of "
        f"{spec.analysis.kind}{subject}; best {best.objective:.6g} at evaluation "
        f"{best.index}, {held}; {changes}."
    )
