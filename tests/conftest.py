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


def feed_stdin(monkeypatch, data: bytes) -> None:
    """Make ``data`` what the code under test reads from stdin."""
    import io

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


def run_scarp(*args: str, stdin: bytes | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run the CLI as a user would, in a fresh process."""
    return subprocess.run([sys.executable, "-m", "scarp_cli.main", *args], input=stdin, capture_output=True,
                          cwd=cwd, timeout=300)


@pytest.fixture
def observed_only(monkeypatch):
    """``Completer.from_pretrained`` gives a stand-in whose completion adds no point: what it writes
    is the observed points alone, so that grasps on it are grasps on the partial view."""
    from scarp.inference.completer import Completer, Completion

    class ObservedOnly:
        def complete(self, partial, viewpoint=None):
            return Completion(points=np.zeros((0, 3)), canonical=np.zeros((0, 3)), rotation=np.eye(3),
                              translation=np.zeros(3), scale=1.0, category="stand-in", score=1.0,
                              kept=np.ones(len(partial), dtype=bool), observed=partial)

    monkeypatch.setattr(Completer, "from_pretrained", classmethod(lambda cls, category: ObservedOnly()))
