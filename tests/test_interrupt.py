"""Ctrl-C: exit 130, no temporary file left, and every output written whole."""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO
from scarp.io import read_points
from scarp.io.atomic import atomic_write


@pytest.mark.parametrize("error", [KeyboardInterrupt, SystemExit, ValueError])
def test_an_interrupted_write_leaves_nothing(tmp_path, error):
    def write(stream):
        stream.write(b"half")
        raise error()

    with pytest.raises(error):
        atomic_write(tmp_path / "out.ply", write)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_ctrl_c_in_the_middle_of_a_batch(tmp_path):
    scans = tmp_path / "scans"
    scans.mkdir()
    for k in range(400):
        shutil.copy(REPO / "examples" / "mug_partial.ply", scans / f"scan_{k:03d}.ply")
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "scarp_cli.main", "complete", str(scans), "-o", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if out.is_dir() and len(list(out.glob("*.ply"))) >= 40:
            break
        time.sleep(0.05)
    assert process.poll() is None, "the batch ended before it could be interrupted"
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr.decode()
    written = sorted(out.rglob("*"))
    assert not [p for p in written if p.name.endswith(".tmp")]
    assert 40 <= len(written) < 400
    for path in written:
        assert len(read_points(path).points) > 0
