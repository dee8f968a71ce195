"""The SCARP network and its learned baselines in torch and e3nn, and their numpy runtime.

The torch modules load on first use of a name below: :mod:`scarp.model.config` and
:mod:`scarp.model.numpy_runtime` work without torch.
"""

import importlib

_WHERE = {"MODEL_KINDS": "baselines", "ShapeOnly": "baselines", "build_model": "baselines", "pca_frame": "baselines",
          "Scarp": "network", "count_parameters": "network", "ScarpConfig": "config"}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"scarp.model.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'scarp.model' has no attribute {name!r}")
