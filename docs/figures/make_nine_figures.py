"""Draw docs/figures/nine_<category>.png: for three generated test views and one view of a real
object (where one exists), the partial, SCARP's completion and the truth, in the observed pose;
and docs/figures/readme_nine.png, the first test view of every category with its completion.

    python docs/figures/make_nine_figures.py [--data data] [--real data/real] [--only c1,c2]

``--only`` draws those categories' pictures alone, and not readme_nine.png (which needs all nine).

Completions come from the installed weights (`scarp complete --category <category>
--completion-only`): what the network adds, without the observed points that `scarp complete`
writes after it by default. Run from the repository root after `docs/scripts/train_nine.sh`, the exports and
`docs/scripts/real_views.sh`.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

from scarp.data.records import load_split
from scarp.data.shapes import CATEGORIES
from scarp.io import write_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="data")
    parser.add_argument("--real", default="data/real")
    parser.add_argument("--examples", type=int, default=3)
    parser.add_argument("--only")
    args = parser.parse_args()
    chosen = args.only.split(",") if args.only else list(CATEGORIES)
    unknown = sorted(set(chosen) - set(CATEGORIES))
    if unknown:
        parser.error(f"--only: unknown categories {', '.join(unknown)}")
    overview, names = [], []
    keep = Path(tempfile.mkdtemp())
    for name in chosen:
        with tempfile.TemporaryDirectory() as folder:
            work = Path(folder)
            rows = [(load_split(Path(args.data) / name, "test"), k, f"test {k}") for k in range(args.examples)]
            if (Path(args.real) / name / "meta.json").is_file():
                rows.append((load_split(Path(args.real) / name, "test"), 0, "real"))
            panels, titles = [], []
            for j, (data, k, label) in enumerate(rows):
                partial, truth, completed = (work / f"{j}_{part}.ply" for part in ("partial", "truth", "completed"))
                write_points(partial, data["partial"][k])
                write_points(truth, data["full_observed"][k])
                subprocess.run(["scarp", "complete", str(partial), "-o", str(completed), "--category", name,
                                "--completion-only"], check=True, capture_output=True)
                panels += [str(partial), f"{partial}+{completed}", f"{partial}+{truth}"]
                titles += [f"{label}: partial", "SCARP (red)", "truth (red)"]
                if j == 0:
                    first = [keep / f"{name}_{p.name}" for p in (partial, completed)]
                    for source, copy in zip((partial, completed), first):
                        copy.write_bytes(source.read_bytes())
                    overview.append("+".join(map(str, first)))
                    names.append(f"{name}: SCARP (red) on the partial")
            subprocess.run(["scarp", "render", *panels, "--grid", "3", "--titles", ",".join(titles),
                            "--point-size", "1.5", "-o", f"docs/figures/nine_{name}.png"], check=True)
        print(f"docs/figures/nine_{name}.png")
    if not args.only:
        subprocess.run(["scarp", "render", *overview, "--grid", "3", "--titles", ",".join(names),
                        "--point-size", "1.5", "-o", "docs/figures/readme_nine.png"], check=True)
    shutil.rmtree(keep)


if __name__ == "__main__":
    main()
