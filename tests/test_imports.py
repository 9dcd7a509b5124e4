"""What the command line imports: `cornerlab ymd`, `solve` and `gg` load none of the heavy
packages the service, the studies or `--method reference` use; `main` builds only the command
it runs (each command's parser as the whole one has it) and, for a command computing in this
process, starts numpy without OpenBLAS's thread pool."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cornerlab import cli

ROOT = Path(__file__).resolve().parents[1]
GT = ROOT / "examples" / "setups" / "rwd-gt-car.json"
HEAVY = frozenset(
    {"scipy", "sqlalchemy", "fastapi", "httpx", "dask", "pandas", "plotly", "optuna", "SALib"}
    | {"numba", "uvicorn", "starlette"}
)


def loaded_after(code: str) -> set[str]:
    """Top-level package names and cornerlab modules imported by `code` in a fresh interpreter."""
    probe = (
        f"import sys\n{code}\n"
        "import json\n"
        "names = {m if m.startswith('cornerlab') else m.split('.')[0] for m in sys.modules}\n"
        "print(json.dumps(sorted(names)))"
    )
    run = [sys.executable, "-c", probe]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize(
    "command",
    [
        ["ymd", "--speed-kph", "100", "--beta-deg=-2:2:3", "--steer-deg=-2:2:3"],
        ["solve", "--speed-kph", "100", "--beta-deg", "1", "--steer-deg", "2"],
        ["gg", "--speed-kph", "100", "--ax-levels", "3"],
    ],
    ids=lambda c: c[0],
)
def test_a_computing_command_imports_no_heavy_package(command: list[str], tmp_path: Path) -> None:
    out = tmp_path / "result.json"
    argv = [command[0], str(GT), *command[1:], "--out", str(out)]
    names = loaded_after(f"from cornerlab.cli import main\nassert main({argv!r}) == 0")
    assert json.loads(out.read_text())["kind"] == command[0]
    assert names & HEAVY == set()
    # Only the command's own module of cornerlab.cli is imported (with the shared helpers).
    commands = {n for n in names if n.startswith("cornerlab.cli.")} - {
        "cornerlab.cli.common",
        "cornerlab.cli.setup_io",
    }
    assert commands == {f"cornerlab.cli.{cli.COMMANDS[command[0]]}"}


def _commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_commands_name_the_module_that_registers_each_command() -> None:
    registered = {
        name: module
        for module in cli.COMMAND_MODULES
        for name in _commands(cli.build_parser((module,)))
    }
    assert registered == cli.COMMANDS
    assert set(_commands(cli.build_parser())) == set(cli.COMMANDS)


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_a_command_parser_alone_is_the_one_of_the_whole_parser(name: str) -> None:
    # Same usage, help and arguments: `main` may build the command's module alone.
    alone = _commands(cli.build_parser((cli.COMMANDS[name],)))[name]
    whole = _commands(cli.build_parser())[name]
    assert alone.format_help() == whole.format_help()
    assert alone.prog == whole.prog == f"cornerlab {name}"


def test_help_and_an_unknown_command_get_the_whole_parser(
    capsys: pytest.CaptureFixture[str],
) -> None:
    full_help = cli.build_parser().format_help()
    with pytest.raises(SystemExit) as done:
        cli.main(["--help"])
    assert done.value.code == 0 and capsys.readouterr().out == full_help
    with pytest.raises(SystemExit) as done:
        cli.main(["ymdd"])
    assert done.value.code == 2
    assert "invalid choice: 'ymdd'" in capsys.readouterr().err


def _threads_after(code: str, blas_threads: str | None) -> tuple[str | None, int]:
    """OPENBLAS_NUM_THREADS and the count of OS threads after `code`, in a fresh interpreter
    whose environment has OPENBLAS_NUM_THREADS = `blas_threads` (None: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if blas_threads is not None:
        env["OPENBLAS_NUM_THREADS"] = blas_threads
    probe = (
        f"import os, contextlib, io\n{code}\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))"
    )
    run = [sys.executable, "-c", probe]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    value, threads = done.stdout.split()[-2:]
    return (None if value == "None" else value), int(threads)


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="counts threads in /proc")
def test_an_in_process_command_runs_numpy_on_one_thread(tmp_path: Path) -> None:
    # Importing the command line loads no numpy: `main` chooses its threads first.
    assert "numpy" not in loaded_after("import cornerlab.cli")
    out = tmp_path / "ymd.json"
    ymd = (
        "from cornerlab.cli import main\n"
        f"assert main(['ymd', {str(GT)!r}, '--speed-kph', '100', '--beta-deg', '1', "
        f"'--steer-deg', '2', '--out', {str(out)!r}]) == 0"
    )
    # OpenBLAS starts no pool: the process has its main thread only.
    assert _threads_after(ymd, None) == ("1", 1)
    # A user's own setting is kept.
    assert _threads_after(ymd, "2")[0] == "2"
    # A command that starts a server or workers keeps numpy's default.
    token = (
        "from cornerlab.cli import main\n"
        "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['token', '--help'])"
    )
    assert _threads_after(token, None)[0] is None
