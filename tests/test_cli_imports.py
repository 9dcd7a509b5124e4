"""The command line imports only what a command uses: starting it loads no solver, setup schema,
web framework or scipy, and a fast YMD never imports scipy (only `--method reference` does)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GT = ROOT / "examples" / "setups" / "rwd-gt-car.json"


def loaded_after(code: str) -> set[str]:
    """Top-level package names and cornerlab modules imported by `code` in a fresh interpreter."""
    probe = (
        f"import sys\n{code}\n"
        "import json\n"
        "names = {m if m.startswith('cornerlab') else m.split('.')[0] for m in sys.modules}\n"
        "print(json.dumps(sorted(names)))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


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
