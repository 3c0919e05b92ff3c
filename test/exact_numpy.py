"""Run a snippet of test code in a fresh Python with numpy's libm-exact trigonometry
(:data:`car_tools.batch_run.EXACT_NUMPY_ENV`, set before numpy is imported) and read back the JSON
object it prints last: how the batch-path tests check bit-for-bit equality with the scalar loop."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Any

from car_tools.batch_run import EXACT_NUMPY_ENV


def run_exact(code: str, timeout: float = 600.0, cwd: str | None = None) -> dict[str, Any]:
    """``python -c code`` under EXACT_NUMPY_ENV; the JSON of its last stdout line (its stderr on failure)."""
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, **EXACT_NUMPY_ENV),
                         capture_output=True, text=True, timeout=timeout, cwd=cwd)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])
