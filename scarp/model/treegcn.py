"""Tree-GCN generator (TreeGAN, Shu et al. 2019): a feature vector grows into a point cloud.

Each layer gives every node ``degree`` children through a node-specific
branching matrix, adds a loop term (two linear maps) and the linear images of
all its ancestors, then a per-child bias and LeakyReLU (not on the last layer).
"""

from __future__ import annotations

import torch
from torch import nn


class TreeLayer(nn.Module):
    def __init__(self, ancestors: list[int], nodes: int, degree: int, out: int, support: int, activation: bool):
        super().__init__()
        width = ancestors[-1]
        self.nodes, self.degree, self.activation = nodes, degree, activation
        self.root = nn.ModuleList(nn.Linear(f, out, bias=False) for f in ancestors)
        self.branch = nn.Parameter(torch.empty(nodes, width, degree * width))
        nn.init.xavier_uniform_(self.branch, gain=nn.init.calculate_gain("relu"))
        self.loop = nn.Sequential(nn.Linear(width, support * width, bias=False), nn.Linear(support * width, out, bias=False))
        self.bias = nn.Parameter(torch.empty(1, degree, out).uniform_(-1 / out ** 0.5, 1 / out ** 0.5))

    def forward(self, tree: list[torch.Tensor]) -> torch.Tensor:
        """tree: features (B, n_k, f_k) of every level so far → (B, nodes·degree, out)."""
        last = tree[-1]
        b = last.shape[0]
        children = self.nodes * self.degree
        root = sum(layer(level).repeat_interleave(children // level.shape[1], dim=1)
                   for layer, level in zip(self.root, tree))
        branch = torch.einsum("bni,nio->bno", last, self.branch)
        branch = nn.functional.leaky_relu(branch, 0.2).reshape(b, children, -1)
        out = self.loop(branch) + root
        if self.activation:
            out = nn.functional.leaky_relu(out + self.bias.repeat(1, self.nodes, 1), 0.2)
        return out


class TreeGCN(nn.Module):
    """Generator from a (B, features[0]) code to (B, prod(degrees), 3) points.

    Args:
        features: widths of each level, the last being 3.
        degrees: children per node at each layer.
        support: width factor of the loop term.
    """

    def __init__(self, features=(128, 128, 128, 128, 64, 64, 32, 3), degrees=(2, 2, 2, 2, 2, 4, 8), support: int = 10):
        super().__init__()
        if len(features) != len(degrees) + 1 or features[-1] != 3:
            raise ValueError("features needs one more entry than degrees, ending in 3")
        layers, nodes = [], 1
        for i, degree in enumerate(degrees):
            layers.append(TreeLayer(list(features[: i + 1]), nodes, degree, features[i + 1], support,
                                    activation=i < len(degrees) - 1))
            nodes *= degree
        self.layers = nn.ModuleList(layers)
        self.points = nodes

    def forward(self, code: torch.Tensor) -> torch.Tensor:
        """code: (B, features[0]) → (B, points, 3)."""
        tree = [code[:, None, :]]
        for layer in self.layers:
            tree.append(layer(tree))
        return tree[-1]
