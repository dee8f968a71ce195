"""`scarp complete` throughput over a folder, and one file from a cold start, as whole processes;
with ``--ray``, the same folder on a local Ray started by the command, in the same run; with
``--auto``, the same folder with ``--category auto`` (the classifier, then one model a file), with
the default ``--jobs`` (one process per core), in one process, and writing the completion alone
(``--completion-only``).

Needs installed weights (``scarp models``). Run on demand, not in CI:

    python benchmarks/bench_complete.py [--files 1000] [--category mug] [--ray] [--auto]
        [--mixed data]

``--mixed ROOT`` fills the folder with test views of every category that has a dataset
``ROOT/<category>`` (in turn), instead of copies of the README's example.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--files", type=int, default=1000)
    parser.add_argument("--category", default="mug")
    parser.add_argument("--ray", action="store_true", help="also time --ray local (needs scarp[ray])")
    parser.add_argument("--auto", action="store_true", help="also time --category auto")
    parser.add_argument("--mixed", help="dataset root: use test views of its categories as the files")
    parser.add_argument("--example", default=str(Path(__file__).parents[1] / "examples" / "mug_partial.ply"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        scans = Path(folder, "scans")
        scans.mkdir()
        if args.mixed:
            _mixed_views(Path(args.mixed), scans, args.files)
        else:
            for k in range(args.files):
                shutil.copy(args.example, scans / f"scan_{k:05d}.ply")
        out = Path(folder)
        seconds = _timed("scarp", "complete", scans, "-o", out / "out", "--category", args.category)
        print(f"folder of {args.files}: {seconds:.1f} s, {args.files / seconds:.1f} files/s (target 30)")
        if args.auto:
            auto = _timed("scarp", "complete", scans, "-o", out / "out_auto", "--category", "auto")
            print(f"the same with --category auto: {auto:.1f} s, {args.files / auto:.1f} files/s "
                  f"({seconds / auto:.2f}x --category {args.category})")
            alone = _timed("scarp", "complete", scans, "-o", out / "out_auto_1", "--category", "auto", "--jobs", "1")
            print(f"--category auto in one process (--jobs 1): {alone:.1f} s, {args.files / alone:.1f} files/s "
                  f"({alone / auto:.2f}x slower than the default --jobs)")
            only = _timed("scarp", "complete", scans, "-o", out / "out_auto_only", "--category", "auto",
                          "--completion-only")
            print(f"--category auto --completion-only (no observed points written): {only:.1f} s, "
                  f"{args.files / only:.1f} files/s (the default takes {auto / only:.2f}x its time)")
        if args.ray:
            on_ray = _timed("scarp", "complete", scans, "-o", out / "out_ray", "--category", args.category,
                            "--ray", "local")
            print(f"the same on --ray local (Ray start-up included): {on_ray:.1f} s, "
                  f"{args.files / on_ray:.1f} files/s ({seconds / on_ray:.2f}x the local path)")
        cold = _timed("scarp", "complete", args.example, "-o", out / "one.ply", "--category", args.category)
        bare = _timed(sys.executable, "-c", "pass")
        print(f"one file, whole process: {cold:.2f} s (target 4 s; bare python {bare:.2f} s)")


def _timed(*command) -> float:
    """Seconds a command takes to run, start-up included; it must succeed."""
    start = time.perf_counter()
    subprocess.run([str(part) for part in command], check=True, capture_output=True)
    return time.perf_counter() - start


def _mixed_views(root: Path, folder: Path, count: int) -> None:
    from scarp.data.records import load_split
    from scarp.data.shapes import CATEGORIES
    from scarp.io import write_points

    views = [load_split(root / name, "test")["partial"] for name in CATEGORIES if (root / name / "meta.json").is_file()]
    for k in range(count):
        write_points(folder / f"scan_{k:05d}.ply", views[k % len(views)][k // len(views) % len(views[k % len(views)])])


if __name__ == "__main__":
    main()
