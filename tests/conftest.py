import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SCARP_SHARED", REPO.parent / "shared"))
REAL_OBJECTS = SHARED / "real_objects"


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def run_scarp(*args: str, stdin: bytes | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run the CLI as a user would, in a fresh process."""
    return subprocess.run([sys.executable, "-m", "scarp_cli.main", *args], input=stdin, capture_output=True,
                          cwd=cwd, timeout=300)
