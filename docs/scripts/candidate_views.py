"""Every candidate category of `--category auto` on views made by ../shared/eval/make_views.py, and
how rules that choose between them would score.

    python docs/scripts/candidate_views.py VIEWS --out CANDIDATES.json [--top 3]
    python docs/scripts/candidate_views.py --read CANDIDATES.json

The first form completes each view (camera at the origin) with the classifier's ``--top`` most
probable categories and writes, per view and candidate, the probability, ``score``, ``free_space``,
``agreement``, ``typicality``, ``confidence`` and the output's CD against the truth (x10^3, over the true radius),
beside the scan's own CD. The second prints, for rules "below a probability of T, run the N most probable
categories and keep the best evidence (log probability + W log agreement)", the share of views
named right, the mean of the category ratios (output / scan CD, as docs/scripts/score_views.py
gives them) and the share of views that run more than one candidate; then the shipped rule's mean
ratio where ``--min-confidence`` writes the scan unchanged below 0.5 and 0.6.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

THRESHOLDS = (0.5, 0.8, 0.9, 0.95, 1.01)
WEIGHTS = (0.0, 8.0, 16.0, 32.0, 1e6)
TOPS = (2, 3)
MIN_CONFIDENCES = (0.0, 0.5, 0.6)


def candidates(views: str, top: int) -> list[dict]:
    from dataclasses import replace

    from scarp.inference.batch import completers, written_points
    from scarp.inference.completer import prepare_inputs
    from scarp.io import read_points
    from scarp.metrics import chamfer_distance

    auto = completers(category="auto", weights=None)[0]
    # Every view as one camera's and never sure enough: the `top` most probable, as the rule runs them.
    auto.camera_threshold, auto.camera_top = np.inf, top
    rows = []
    for folder in sorted(p for p in Path(views).iterdir() if p.is_dir()):
        truths = sorted(folder.glob("*.npz"))
        clouds = [read_points(t.with_suffix(".ply")).points for t in truths]
        prepared = prepare_inputs(clouds, size=auto.input_points, view_points=auto.view_points)
        inputs = np.stack([p.sampled(auto.classifier.input_points) for p in prepared])
        probabilities, typical = auto.classifier.assess(inputs)
        choices = auto.candidates(probabilities, [True] * len(clouds))
        runs = auto._run(prepared, [np.zeros(3)] * len(clouds), choices)
        typical = [None] * len(clouds) if typical is None else [float(t) for t in typical]
        for truth, cloud, options, done, typicality in zip(truths, clouds, choices, runs, typical):
            record = np.load(truth)
            s, full = float(record["s"]), record["full"] / float(record["s"])
            # _run returns each view's completions by category name; keep the options' order. The
            # view's typicality enters each candidate's confidence, as in AutoCompleter.
            by_name = {c.category: replace(c, typicality=typicality) for c in done}
            rows.append(dict(view=str(truth.with_suffix(".ply")), category=folder.name,
                             scan=chamfer_distance(cloud / s, full) * 1e3, candidates=[
                                 dict(category=name, probability=c.probability, score=c.score,
                                      free_space=c.free_space, agreement=c.agreement, typicality=c.typicality,
                                      confidence=c.confidence,
                                      cd=chamfer_distance(written_points(c, cloud) / s, full) * 1e3)
                                 for name, c in ((name, by_name[name]) for name, _ in options)]))
    return rows


def with_evidence(threshold: float, weight: float, top: int):
    """AutoCompleter's rule with the camera's evidence, at these settings, as a function of a row:
    the most probable, or below ``threshold`` the best
    :func:`~scarp.inference.classify.evidence` of the ``top`` most probable (a view without the
    camera's evidence keeps the most probable)."""
    from scarp.inference.classify import evidence

    def choose(row: dict) -> dict:
        first = row["candidates"][0]
        if first["probability"] >= threshold or first["agreement"] is None:
            return first
        return max(row["candidates"][:top], key=lambda c: evidence(c["probability"], c["agreement"], weight))

    return choose


def without_evidence(row: dict) -> dict:
    """The rule without the camera's evidence: the runner-up below 0.5, the better score wins."""
    first, *rest = row["candidates"]
    return first if first["probability"] >= 0.5 or not rest else max([first, rest[0]], key=lambda c: c["score"])


def summary(rows: list[dict], choose) -> tuple[float, float]:
    """(share named right, mean over categories of mean output CD / mean scan CD) where each row
    keeps ``choose(row)``."""
    chosen = [choose(row) for row in rows]
    right = float(np.mean([c["category"] == row["category"] for c, row in zip(chosen, rows)]))
    ratios = []
    for name in sorted({row["category"] for row in rows}):
        members = [(c, row) for c, row in zip(chosen, rows) if row["category"] == name]
        ratios.append(np.mean([c["cd"] for c, _ in members]) / np.mean([row["scan"] for _, row in members]))
    return right, float(np.mean(ratios))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("views", nargs="?")
    parser.add_argument("--out")
    parser.add_argument("--read")
    parser.add_argument("--top", type=int, default=3)
    args = parser.parse_args()
    if args.views:
        Path(args.out).write_text(json.dumps(candidates(args.views, args.top)))
        return
    from scarp.inference.classify import AGREEMENT_WEIGHT

    rows = json.loads(Path(args.read).read_text())
    print("| below | weight | candidates | named right | mean ratio | views with more than one |")
    print("|---|---|---|---|---|---|")
    for threshold in THRESHOLDS:
        extra = float(np.mean([row["candidates"][0]["probability"] < threshold for row in rows]))
        for weight in WEIGHTS:
            for top in TOPS:
                right, ratio = summary(rows, with_evidence(threshold, weight, top))
                print(f"| {threshold:g} | {weight:g} | {top} | {right:.3f} | {ratio:.3f} | {extra:.2f} |")
    print("without the camera's evidence (second below 0.5, better score): named right {:.3f}, "
          "mean ratio {:.3f}".format(*summary(rows, without_evidence)))
    shipped = with_evidence(0.9, AGREEMENT_WEIGHT, 3)
    for floor in MIN_CONFIDENCES:
        # --min-confidence: below it the scan is written unchanged, at the scan's own CD.
        def fallback(row: dict, floor: float = floor) -> dict:
            chosen = shipped(row)
            low = chosen["confidence"] is not None and chosen["confidence"] < floor
            return dict(chosen, cd=row["scan"], low=True) if low else chosen

        share = float(np.mean([fallback(row).get("low", False) for row in rows]))
        print(f"shipped rule, --min-confidence {floor:g}: mean ratio {summary(rows, fallback)[1]:.3f} "
              f"(the scan written for {share:.2f} of the views)")

if __name__ == "__main__":
    main()
