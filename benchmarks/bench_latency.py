"""Latency of `scarp complete` for one file and for one view, and its throughput over a folder, each
against a yardstick measured in the same run:

* cold start: ``scarp complete one.ply``, whole process, against ``python -c "import torch"``;
* warm call: ``Completer.complete`` of the README's example (``Completer.from_pretrained("mug")``,
  the numpy runtime) against the network alone on the same prepared input, and against the same
  call on the torch network, with the plain pose layers and with e3nn's (the network as trained);
* batch: ``scarp complete FOLDER --category auto`` against ``--category mug`` on the same folder
  of copies of the example.

Medians of ``--repeat`` runs. Needs installed weights. Run on demand, not in CI, on an idle machine:

    python benchmarks/bench_latency.py [--repeat 5] [--files 1000]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import median_call, median_calls

EXAMPLE = Path(__file__).parents[1] / "examples" / "mug_partial.ply"


def _seconds(*command) -> float:
    start = time.perf_counter()
    subprocess.run([str(part) for part in command], check=True, capture_output=True)
    return time.perf_counter() - start


def cold_start(repeat: int, folder: Path) -> None:
    torch_import = statistics.median(_seconds(sys.executable, "-c", "import torch") for _ in range(repeat))
    one = statistics.median(_seconds("scarp", "complete", EXAMPLE, "-o", folder / "one.ply", "--category", "mug",
                                     "--overwrite") for _ in range(repeat))
    print(f"cold start: scarp complete one file {one:.2f} s; python -c 'import torch' {torch_import:.2f} s; "
          f"ratio {one / torch_import:.2f} (bar 1.1)")


def warm_call(repeat: int) -> None:
    import numpy as np

    from scarp import Completer
    from scarp.inference.completer import one_blas_thread, prepare_input
    from scarp.inference.weights import fit_state, read_pose_constants, read_weights, weights_folder
    from scarp.io import read_points
    from scarp.model import Scarp

    points = read_points(EXAMPLE).points
    completer = Completer.from_pretrained("mug")
    config = completer.model.config
    prepared = prepare_input(points, size=config.input_points, view_points=completer.view_points)
    inputs = prepared.local[None].astype(np.float32)
    with one_blas_thread():  # as the call runs it; the two in turn, as this machine's speed drifts
        network, whole = median_calls([lambda: completer.model(inputs), lambda: completer.complete(points)], repeat)
    others = {}
    for name, constants in (("torch, plain pose layers", read_pose_constants(weights_folder(), config)),
                            ("torch, e3nn's layers", None)):
        model = Scarp(config, constants)
        model.load_state_dict(fit_state(model, read_weights(completer.card["path"])))
        runner = Completer(model, "mug", completer.card)
        others[name] = median_call(lambda: runner.complete(points), repeat)
    print(f"warm call: Completer.complete {whole * 1e3:.1f} ms; network alone (numpy) {network * 1e3:.1f} ms; "
          f"ratio {whole / network:.2f} (bar 2); the call on "
          + "; ".join(f"{name} {t * 1e3:.1f} ms ({t / whole:.2f}x)" for name, t in others.items()))


def batch(files: int, folder: Path) -> None:
    scans = folder / "scans"
    scans.mkdir()
    for k in range(files):
        shutil.copy(EXAMPLE, scans / f"scan_{k:05d}.ply")
    mug = _seconds("scarp", "complete", scans, "-o", folder / "out_mug", "--category", "mug")
    auto = _seconds("scarp", "complete", scans, "-o", folder / "out_auto", "--category", "auto")
    print(f"batch of {files}: --category auto {files / auto:.1f} files/s (bar 60); --category mug "
          f"{files / mug:.1f} files/s; auto takes {auto / mug:.2f}x the time of one category")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--files", type=int, default=1000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        cold_start(args.repeat, Path(folder))
        warm_call(max(args.repeat, 10))
        batch(args.files, Path(folder))


if __name__ == "__main__":
    main()
