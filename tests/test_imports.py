"""What the command line imports: `cornerlab ymd`, `solve` and `gg` load none of the heavy
packages the service, the studies or `--method reference` use; `main` builds only the command
it runs (each command's parser as the whole one has it) and, for a command computing in this
process, starts numpy without OpenBLAS's thread pool and pydantic without its plugin scan; the
setup schema's field descriptions come from a cache of its parsed docstrings. Building the
whole parser loads no physics, schema or web package; only `--method reference` imports scipy."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel

from cornerlab import cli
from cornerlab.setup import schema, table_schema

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


START = ("OPENBLAS_NUM_THREADS", "PYDANTIC_DISABLE_PLUGINS")


def _start_after(code: str, **given: str) -> tuple[dict[str, str], int, bool]:
    """After `code` in a fresh interpreter whose environment has the START variables `given`
    only: their values, the count of OS threads and whether pydantic looked for plugins."""
    env = {k: v for k, v in os.environ.items() if k not in START}
    env.update(given)
    probe = (
        f"import os, sys, contextlib, io, json\n{code}\n"
        "loader = sys.modules.get('pydantic.plugin._loader')\n"
        f"print(json.dumps([{{k: os.environ[k] for k in {START!r} if k in os.environ}}, "
        "len(os.listdir('/proc/self/task')), getattr(loader, '_plugins', None) is not None]))"
    )
    run = [sys.executable, "-c", probe]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    values, threads, looked = json.loads(done.stdout.strip().splitlines()[-1])
    return values, threads, looked


def test_an_in_process_command_starts_numpy_on_one_thread_and_no_plugin_scan(
    tmp_path: Path,
) -> None:
    # The OS threads are counted in /proc/self/task: Linux, where cornerlab runs (Debian,
    # the Docker image, CI).
    assert Path("/proc/self/task").is_dir()
    # Importing the command line loads neither numpy nor pydantic: `main` chooses first.
    assert {"numpy", "pydantic"} & loaded_after("import cornerlab.cli") == set()
    out = tmp_path / "ymd.json"
    ymd = (
        "from cornerlab.cli import main\n"
        f"assert main(['ymd', {str(GT)!r}, '--speed-kph', '100', '--beta-deg', '1', "
        f"'--steer-deg', '2', '--out', {str(out)!r}]) == 0"
    )
    # OpenBLAS starts no pool (the process has its main thread only) and pydantic does not
    # scan the installed distributions for plugins.
    values, threads, looked = _start_after(ymd)
    assert values == {"OPENBLAS_NUM_THREADS": "1", "PYDANTIC_DISABLE_PLUGINS": "__all__"}
    assert threads == 1 and not looked
    # A user's own settings are kept.
    mine = {"OPENBLAS_NUM_THREADS": "2", "PYDANTIC_DISABLE_PLUGINS": "none"}
    values, _, looked = _start_after(ymd, **mine)
    assert values == mine and looked
    # A command that starts a server or workers keeps numpy's and pydantic's defaults.
    token = (
        "from cornerlab.cli import main\n"
        "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['token', '--help'])"
    )
    assert _start_after(token)[0] == {}


DESCRIPTIONS = """
import json
from pydantic import BaseModel
from cornerlab.setup import schema, table_schema
print(json.dumps({
    f"{model.__name__}.{name}": info.description
    for module in (schema, table_schema)
    for model in vars(module).values()
    if isinstance(model, type) and issubclass(model, BaseModel)
    and model.__module__ == module.__name__
    for name, info in model.model_fields.items()
}))
"""


def _descriptions(cache: Path, *, parse: bool) -> dict[str, str | None]:
    """The setup models' field descriptions in a fresh interpreter caching byte code in
    `cache`; `parse` False makes parsing source fail (the docstrings must come cached)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    code = DESCRIPTIONS if parse else "import ast\nast.parse = None\n" + DESCRIPTIONS
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env
    )
    assert done.returncode == 0, done.stderr
    out: dict[str, str | None] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def test_the_setup_docstrings_cache_gives_the_parsed_descriptions(tmp_path: Path) -> None:
    parsed = _descriptions(tmp_path, parse=True)
    # As this process has them (tests/setup/test_docstrings.py checks them against pydantic).
    here = {
        f"{model.__name__}.{name}": info.description
        for module in (schema, table_schema)
        for model in vars(module).values()
        if isinstance(model, type)
        and issubclass(model, BaseModel)
        and model.__module__ == module.__name__
        for name, info in model.model_fields.items()
    }
    assert parsed == here and parsed["Mass.cg_to_front_axle_m"]
    files = sorted(tmp_path.rglob("*.docstrings.json"))
    assert [f.name.split(".")[0] for f in files] == ["schema", "table_schema"]
    # From the cache alone: the same descriptions.
    assert _descriptions(tmp_path, parse=False) == parsed
    # A cache of another source or unreadable is not used, and is written anew.
    body = json.loads(files[0].read_text())
    body["source_sha256"] = "0" * 64
    files[0].write_text(json.dumps(body))
    files[1].write_text("{not json")
    with pytest.raises(AssertionError, match="NoneType"):
        _descriptions(tmp_path, parse=False)
    assert _descriptions(tmp_path, parse=True) == parsed
    assert _descriptions(tmp_path, parse=False) == parsed


def test_building_the_parser_loads_no_physics_schema_or_web_package() -> None:
    names = loaded_after("from cornerlab.cli import build_parser; build_parser()")
    assert "cornerlab.cli.solve" in names  # the walk saw the command modules
    heavy = {"scipy", "fastapi", "sqlalchemy", "uvicorn", "pydantic", "cornerlab.setup"}
    assert names & heavy == set()
    assert not any(n.startswith(("cornerlab.solver", "cornerlab.kinds")) for n in names)


def test_a_fast_ymd_does_not_import_scipy(tmp_path: Path) -> None:
    out = tmp_path / "ymd.json"
    run = (
        "from cornerlab.cli import main\n"
        f"assert main(['ymd', {str(GT)!r}, '--speed-kph', '100', '--beta-deg', '1', "
        f"'--steer-deg', '2', '--out', {str(out)!r}]) == 0"
    )
    names = loaded_after(run)
    assert out.exists() and "cornerlab.kinds.ymd" in names
    assert "scipy" not in names
    # Neither the other kinds nor the service come along.
    assert not {"cornerlab.kinds.gg", "cornerlab.gg", "cornerlab.service", "fastapi"} & names
    reference = run.replace("'--out'", "'--method', 'reference', '--out'")
    assert "scipy" in loaded_after(reference)
