"""`cornerlab study` and `cornerlab optimise` (SPEC §9): samples run on a local process pool
(`--workers`, default one per core) or on the Dask cluster of `CORNERLAB_DASK_SCHEDULER`.

Ctrl-C stops submitting samples; the result written then holds every sample that finished
(`"cancelled": true`, exit status 130).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cornerlab.cli.common import CliError, write_json

EXIT_CANCELLED = 130
"""Exit status of a run stopped by Ctrl-C (128 + SIGINT), its partial result written."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "study", help="outputs of an analysis over a design of several parameters (SPEC §9)"
    )
    _common(p, "study spec JSON: parameters, design, samples, seed, analysis, outputs")
    p.set_defaults(handler=_study)
    p = sub.add_parser(
        "optimise", help="parameters that maximise or minimise an output under constraints"
    )
    _common(
        p,
        "optimisation spec JSON: parameters, analysis, objective, constraints, budget, seed, "
        "method",
    )
    p.add_argument(
        "--best-setup",
        help="also write the best setup JSON here (file references rebased to its folder)",
    )
    p.set_defaults(handler=_optimise)


def _common(p: argparse.ArgumentParser, spec_help: str) -> None:
    p.add_argument("setup", help="setup JSON file")
    p.add_argument("--spec", required=True, help=spec_help)
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: one per core; 1 runs in this process); "
        "ignored when CORNERLAB_DASK_SCHEDULER is set",
    )


def _read_json(path: str, flag: str) -> Any:
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise CliError(f"{flag} {path}: cannot read: {exc.strerror or exc}") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise CliError(
            f"{flag} {path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from exc


class _Bar:
    """A one-line progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty()
        self.last = -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        percent = round(100 * min(max(fraction, 0.0), 1.0))
        if percent == self.last:
            return
        self.last = percent
        filled = percent * 30 // 100
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {percent:3d} %")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.last >= 0:
            sys.stderr.write("\n")
            sys.stderr.flush()


@contextmanager
def _interruptible() -> Iterator[Callable[[], bool]]:
    """A cancel callback that turns true on the first Ctrl-C (a second one aborts)."""
    state = {"cancelled": False}
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum: int, frame: Any) -> None:
        if state["cancelled"]:
            raise KeyboardInterrupt
        state["cancelled"] = True
        sys.stderr.write("\nstopping: finishing the samples in progress (Ctrl-C again aborts)\n")

    signal.signal(signal.SIGINT, handler)
    try:
        yield lambda: state["cancelled"]
    finally:
        signal.signal(signal.SIGINT, previous)


def _run(
    args: argparse.Namespace,
    compute: Callable[..., dict[str, Any]],
    label: str,
) -> tuple[dict[str, Any], dict[str, Any], Path, float]:
    import pydantic

    from cornerlab.kinds import ParamError
    from cornerlab.parallel import make_executor
    from cornerlab.setup import SetupError, format_errors, read_setup_json

    path = Path(args.setup)
    spec = _read_json(args.spec, "--spec")
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be >= 1 (got {args.workers})")
    try:
        setup = read_setup_json(path)
    except SetupError as exc:
        raise CliError(str(exc)) from exc
    if not isinstance(setup, dict):
        raise CliError(f"{path}: a setup is a JSON object")
    bar = _Bar(label)
    start = time.perf_counter()
    try:
        with _interruptible() as cancelled, _executor(make_executor, args.workers) as executor:
            result = compute(
                setup,
                spec,
                base_dir=path.resolve().parent,
                executor=executor,
                progress=bar,
                cancelled=cancelled,
            )
    except pydantic.ValidationError as exc:
        raise CliError("; ".join(format_errors(exc))) from exc
    except SetupError as exc:
        raise CliError(str(exc)) from exc
    except ParamError as exc:
        raise CliError(f"--spec {exc}") from exc
    finally:
        bar.close()
    return result, setup, path, time.perf_counter() - start


@contextmanager
def _executor(make: Callable[..., Any], workers: int | None) -> Iterator[Any]:
    executor = make(workers)
    try:
        yield executor
    finally:
        executor.close()


def _fmt(value: Any, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value:.{digits}g}"


def _study(args: argparse.Namespace) -> int:
    from cornerlab.study import study_result

    result, _, _, seconds = _run(args, study_result, "study")
    write_json(result, args.out)
    if args.out:
        sys.stdout.write(_study_summary(result, seconds, args.out))
    return EXIT_CANCELLED if result["cancelled"] else 0


def _study_summary(result: dict[str, Any], seconds: float, out: str) -> str:
    s = result["summary"]
    lines = [
        f"Study of {len(result['parameters'])} parameters on {result['setup']['name']} "
        f"({result['design']}, {s['samples']} samples, {result['analysis']['kind']}): "
        f"{s['done']} done, {s['missing_output']} without an output, {s['failed']} failed"
        + (f", {s['cancelled']} cancelled" if s["cancelled"] else "")
        + f"; {s['evaluations']} evaluations in {seconds:.1f} s on {result['runner']}",
    ]
    for name, entry in result["sensitivity"].items():
        parts = []
        tornado = {bar["path"]: bar["effect"] for bar in entry["tornado"] or []}
        regression = entry["regression"]
        sobol = entry["sobol"]
        order = regression["rank"] if regression else list(tornado)
        for path in order:
            bits = []
            if regression:
                bits.append(f"SRC {regression['src'][path]:+.2f}")
            if sobol:
                bits.append(f"ST {sobol['ST'][path]:.2f}")
            if path in tornado:
                bits.append(f"OAT {_fmt(tornado[path])}")
            parts.append(f"{path} ({', '.join(bits)})")
        r2 = f" [R² {regression['r2']:.2f}]" if regression else ""
        lines.append(f"  {name}{r2}: " + "; ".join(parts))
    lines.append(f"written to {out}")
    return "\n".join(lines) + "\n"


def _optimise(args: argparse.Namespace) -> int:
    from cornerlab.optimise import optimise_result

    result, _, path, seconds = _run(args, optimise_result, "optimise")
    write_json(result, args.out)
    best = result["best"]
    if args.best_setup and best is not None and best["setup"] is not None:
        target = Path(args.best_setup)
        rebased = _rebase(best["setup"], path.resolve().parent, target.resolve().parent)
        target.write_text(json.dumps(rebased, indent=2) + "\n", encoding="utf-8")
    if args.out:
        sys.stdout.write(_optimise_summary(result, seconds, args.out))
    return EXIT_CANCELLED if result["stop_reason"] == "cancelled" else 0


def _optimise_summary(result: dict[str, Any], seconds: float, out: str) -> str:
    s = result["summary"]
    objective = result["objective"]
    lines = [
        f"Optimisation on {result['setup']['name']} ({result['method']}, "
        f"{'maximise' if objective['sense'] == 'max' else 'minimise'} {objective['output']}): "
        f"{s['evaluations']} of {s['budget']} evaluations in {seconds:.1f} s on "
        f"{result['runner']}, {s['feasible']} feasible; "
        f"{'converged' if result['converged'] else 'not converged'} ({result['stop_reason']})",
    ]
    best = result["best"]
    if best is None:
        lines.append("  no evaluation finished")
    else:
        base = result["base"]["values"]
        for name, value in best["values"].items():
            lines.append(f"  {name}: {_fmt(base[name], 6)} -> {_fmt(value, 6)}")
        base_out = result["base"]["outputs"]
        for name, value in best["outputs"].items():
            lines.append(f"  {name} = {_fmt(value, 6)} (base {_fmt(base_out[name], 6)})")
        held = "all constraints hold" if best["feasible"] else "constraints NOT satisfied"
        lines.append(f"  best is evaluation {best['index']}: {held}")
    lines.append(f"written to {out}")
    return "\n".join(lines) + "\n"


def _rebase(data: Any, source: Path, target: Path) -> Any:
    """Relative file references (`tir_file`, `{"csv": ...}`) rewritten from the original
    setup's folder to the folder of the file being written."""
    if isinstance(data, dict):
        out = {}
        for key, value in data.items():
            if (
                key in ("tir_file", "csv")
                and isinstance(value, str)
                and not Path(value).is_absolute()
            ):
                out[key] = os.path.relpath(source / value, target)
            else:
                out[key] = _rebase(value, source, target)
        return out
    if isinstance(data, list):
        return [_rebase(v, source, target) for v in data]
    return data
