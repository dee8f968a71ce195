"""SCARP network cost: parameters, inference time at batch 1 (the network alone, and
``Completer.complete`` of the README's example with the shipped mug weights, with and
without the ICP refinement) and training-step time at batch 16, against the step of
the configuration before the speed-up, measured in the same run: fully connected
tensor products in the pose branch at its widths then (16x0e + 8x1o + 4x2e), the
loss's neighbour search by a dense cdist and argmin, and no posed-output loss.

Run on demand, not in CI, on an idle machine:

    python benchmarks/bench_model.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import dataclasses

import torch

import scarp.train.losses as losses_module
from scarp import Completer
from scarp.io import read_points
from scarp.model import Scarp, ScarpConfig, count_parameters
from scarp.train.losses import scarp_losses


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    torch.manual_seed(0)
    config = ScarpConfig()
    model = Scarp(config)
    print(f"parameters {count_parameters(model):,} (pose {count_parameters(model.pose):,}, "
          f"PointNet++ {count_parameters(model.shape):,}, generator {count_parameters(model.generator):,}); "
          f"fp32 {4 * count_parameters(model) / 2 ** 20:.1f} MiB; threads {torch.get_num_threads()}")
    model.eval()
    x = torch.randn(1, config.input_points, 3)
    with torch.no_grad():
        model(x)
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            model(x)
            times.append(time.perf_counter() - start)
    network = sorted(times)[len(times) // 2]
    print(f"inference, batch 1: median {1e3 * network:.1f} ms")
    cloud = read_points(Path(__file__).parents[1] / "examples" / "mug_partial.ply").points
    for refine in (False, True):
        completer = Completer.from_pretrained("mug", refine=refine)
        completer.complete(cloud)
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            completer.complete(cloud)
            times.append(time.perf_counter() - start)
        median = sorted(times)[len(times) // 2]
        print(f"Completer.complete, README example ({len(cloud):,} points), refine={refine}: "
              f"median {1e3 * median:.1f} ms ({median / network:.2f}x the network alone)")
    now = _step_time(config, posed_weight=1.0, repeat=max(5, args.repeat // 2))
    search = losses_module._nearest_indices
    losses_module._nearest_indices = _dense_search
    try:
        before = _step_time(dataclasses.replace(config, product="full", pose_widths=(16, 8, 4)), posed_weight=0.0,
                            repeat=max(5, args.repeat // 2))
    finally:
        losses_module._nearest_indices = search
    print(f"training step, batch 16: median {now:.3f} s; the configuration before: {before:.3f} s "
          f"({before / now:.2f}x)")


def _dense_search(x: torch.Tensor, y: torch.Tensor):
    """The loss's neighbour search before the KD-tree: dense distances, then argmin both ways."""
    d = torch.cdist(x, y)
    return d.argmin(dim=2), d.argmin(dim=1)


def _step_time(config: ScarpConfig, *, posed_weight: float, repeat: int) -> float:
    """Median seconds of a training step at batch 16 on random targets (after two warm-up steps)."""
    torch.manual_seed(0)
    model = Scarp(config).train()
    optimiser = torch.optim.Adam(model.parameters())
    full = torch.rand(16, model.output_points, 3) - 0.5
    batch = dict(full=full, full_observed=full, rotation=torch.eye(3).expand(16, 3, 3),
                 translation=torch.zeros(16, 3), scale=torch.ones(16))
    times = []
    for _ in range(repeat + 2):
        start = time.perf_counter()
        losses = scarp_losses(model(torch.randn(16, config.input_points, 3)), batch, symmetric=False,
                              posed_weight=posed_weight)
        optimiser.zero_grad()
        losses["total"].backward()
        optimiser.step()
        times.append(time.perf_counter() - start)
    times = sorted(times[2:])
    return times[len(times) // 2]


if __name__ == "__main__":
    main()
