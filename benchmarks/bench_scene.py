"""Tabletop scenes: objects found, spurious objects, categories right, completion against the
observed points, with and without the gravity prior; and the time of a 60,000-point scene with
three objects, end to end (segmentation, classifier, completion, joining, gravity, free space),
models loaded, beside the same without the free space (no viewpoint) as the reference.

Needs installed weights (``scarp models``). Run on demand, not in CI:

    python benchmarks/bench_scene.py [--scenes data/scenes] [--n 40] [--timing 10] [--json out.json]

``--scenes`` is a folder of ``scarp data scene`` (made with ``--n`` scenes, seed 0, if missing).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", default="data/scenes")
    parser.add_argument("--n", type=int, default=40)
    parser.add_argument("--timing", type=int, default=10, help="three-object scenes to time (0: none)")
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args()

    from scarp.data.scene import write_scenes
    from scarp.scene.evaluate import evaluate_scenes
    from scarp.scene.files import scene_models

    if not Path(args.scenes).is_dir():
        write_scenes(out=args.scenes, n=args.n, seed=0)
    models = scene_models(category="auto", weights=None)
    figures = {"with_gravity": evaluate_scenes(folder=args.scenes, models=models, limit=args.n, gravity=True),
               "without_gravity": evaluate_scenes(folder=args.scenes, models=models, limit=args.n, gravity=False)}
    if args.timing:
        figures["timing"] = _timing(models, args.timing)
    print(json.dumps(figures, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")


def _timing(models, count: int) -> dict:
    import numpy as np

    from scarp.data.scene import SceneConfig, make_scene
    from scarp.geometry.free_space import CAMERA_ORIGIN
    from scarp.scene.complete import complete_scene

    # 340 x 260 pixels give about 60,000 points of a table seen from 0.6-0.9 m.
    config = SceneConfig(objects=(3, 3), width=340, height=260)
    scenes = [make_scene(10_000 + k, config) for k in range(count)]
    complete_scene(scenes[0].points, models, viewpoint=CAMERA_ORIGIN)
    # Each scene also without the viewpoint (no free space), right after: the reference of the same run.
    seconds, reference = [], []
    for scene in scenes:
        for viewpoint, times in ((CAMERA_ORIGIN, seconds), (None, reference)):
            start = time.perf_counter()
            complete_scene(scene.points, models, viewpoint=viewpoint)
            times.append(time.perf_counter() - start)
    return dict(scenes=len(scenes), points=float(np.mean([len(s.points) for s in scenes])),
                seconds_mean=float(np.mean(seconds)), seconds_max=float(np.max(seconds)),
                without_free_space_mean=float(np.mean(reference)),
                ratio_to_without=float(np.sum(seconds) / np.sum(reference)))


if __name__ == "__main__":
    main()
