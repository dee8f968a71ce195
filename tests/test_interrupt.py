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
    # A shell that starts the tests in the background ignores SIGINT; Ctrl-C reaches a user's scarp.
    process = subprocess.Popen([sys.executable, "-m", "scarp_cli.main", "complete", str(scans), "-o", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if out.is_dir() and len(list(out.glob("*.ply"))) >= 40:
            break
        time.sleep(0.05)
    assert process.poll() is None, "the batch ended before it could be interrupted"
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr.decode()
    assert "Traceback" not in stderr.decode()
    written = sorted(out.rglob("*"))
    assert not [p for p in written if p.name.endswith(".tmp")]
    assert 40 <= len(written) < 400
    for path in written:
        assert len(read_points(path).points) > 0


def test_a_folder_completed_in_processes_ends_quietly(tmp_path):
    # Two batches of 32 go to two worker processes, which must end without a word once done.
    scans = tmp_path / "scans"
    scans.mkdir()
    for k in range(40):
        shutil.copy(REPO / "examples" / "mug_partial.ply", scans / f"scan_{k:03d}.ply")
    done = subprocess.run([sys.executable, "-m", "scarp_cli.main", "complete", str(scans), "-o", str(tmp_path / "out"),
                           "--category", "mug", "--jobs", "2"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().splitlines()[-1] == "scarp: 40 completed, 0 skipped, 0 failed"
    assert "Traceback" not in done.stderr and len(list((tmp_path / "out").glob("*.ply"))) == 40


def test_a_worker_told_to_stop_between_batches_exits_without_a_traceback():
    # The pool ends its workers with SIGTERM; one waiting for work exits at once, silently.
    code = ("import os, signal, time\nfrom scarp.inference import files\nsignal.signal(signal.SIGTERM, files._interrupt)\n"
            "os.kill(os.getpid(), signal.SIGTERM)\ntime.sleep(5)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 130 and done.stderr == ""


def test_a_worker_told_to_stop_in_a_batch_exits_even_where_the_interrupt_is_swallowed(tmp_path):
    # SIGTERM in a batch raises KeyboardInterrupt; code that swallows it must not send the worker back for more.
    code = ("import os, signal\nfrom scarp.inference import files\nsignal.signal(signal.SIGTERM, files._interrupt)\n"
            "def swallow(*args, **kwargs):\n"
            "    try:\n        os.kill(os.getpid(), signal.SIGTERM)\n    except KeyboardInterrupt:\n        pass\n"
            "files.complete_batch = swallow\nfiles._worker_models[()] = None\n"
            "files._worker_batch(([], [], {}, {}))\nprint('went back for more work')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 130 and "went back" not in done.stdout
