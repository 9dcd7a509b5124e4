"""A batch of Newton steps with one overflowed point: that point gets no step, the others do.

The property test of valid setups (test_valid_setups.py) found extreme setups whose Jacobian
overflows at one point. `np.linalg.solve` then refuses the batch (singular), and the per-point
fallback `lstsq` of a matrix holding inf either raises LinAlgError or never returns (LAPACK's
DLASCL rejects it), so one point stopped the whole solve. It runs in a subprocess with a time
limit, since the failure before the guard was a hang.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from cornerlab.solver.core import _solve_linear

    overflowed = np.array([[np.inf, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    jac = np.stack([np.diag([2.0, 4.0, 8.0]), overflowed, np.zeros((3, 3))])
    out = _solve_linear(jac, np.ones((3, 3)))
    assert np.array_equal(out[0], [0.5, 0.25, 0.125]), out
    assert np.all(np.isnan(out[1])), out
    # A finite singular point still gets its least-squares step (0 for a zero matrix).
    assert np.array_equal(out[2], [0.0, 0.0, 0.0]), out
    print("ok")
    """
)


def test_an_overflowed_point_gets_no_step_and_the_batch_is_solved() -> None:
    # 60 s is far beyond the milliseconds the guarded solve takes, even on a loaded machine.
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
