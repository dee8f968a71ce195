"""Classifiers alone on views made by ../shared/eval/make_views.py: the share of views named right,
per category and per object, with the inputs prepared as `scarp complete --category auto` prepares
them (docs/results.md, "Category detection").

    python docs/scripts/classifier_views.py VIEWS --model weights/classifier.json [--model RUN ...]

A model is a card or a `scarp train-classifier` run folder. An object is a view's file name without
its trailing `_<k>`.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np


def main() -> None:
    from scarp.inference.classify import Classifier
    from scarp.inference.completer import TRAINING_VIEW_POINTS, prepare_inputs
    from scarp.io import read_points

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("views")
    parser.add_argument("--model", action="append", required=True)
    args = parser.parse_args()
    files = sorted(Path(args.views).glob("*/*.ply"))
    truth = np.array([f.parent.name for f in files])
    objects = np.array([f.stem.rsplit("_", 1)[0] for f in files])
    prepared = prepare_inputs([read_points(f).points for f in files], size=256, view_points=TRAINING_VIEW_POINTS)
    for path in args.model:
        classifier = Classifier.load(path)
        inputs = np.stack([p.sampled(classifier.input_points) for p in prepared])
        named = np.array(classifier.categories)[classifier.probabilities(inputs).argmax(axis=1)]
        right = named == truth
        print(f"{path}: {right.mean():.4f} of {len(files)} views right")
        for name in sorted(set(truth)):
            print(f"  {name}: {right[truth == name].mean():.3f}")
        for name in sorted(set(objects)):
            mine = objects == name
            wrong = Counter(map(str, named[mine & ~right])).most_common()
            print(f"  {name}: {right[mine].sum()}/{mine.sum()}" + (f" (as {dict(wrong)})" if wrong else ""))


if __name__ == "__main__":
    main()
