"""e3nn, imported without torch._dynamo.

e3nn 0.6 applies ``torch.compiler.disable`` to one function as it is
imported, and that call imports ``torch._dynamo``: 1.5 s of the cold start
of ``scarp complete``. The decorator only matters under ``torch.compile``,
which scarp never uses, so while e3nn loads it is a pass-through; torch is
put back as it was straight after.
"""

from __future__ import annotations

import sys
from types import ModuleType


def _pass_through(fn=None, *args, **kwargs):
    return fn if fn is not None else (lambda f: f)


def import_e3nn() -> ModuleType:
    """The ``e3nn`` package, with ``e3nn.o3``, ``e3nn.nn`` and ``e3nn.math`` loaded."""
    if "e3nn.o3" not in sys.modules and "torch._dynamo" not in sys.modules:
        import torch

        original = torch.compiler.disable
        torch.compiler.disable = _pass_through
        try:
            import e3nn.o3  # noqa: F401
        finally:
            torch.compiler.disable = original
    import e3nn
    import e3nn.math
    import e3nn.nn
    import e3nn.o3  # noqa: F401

    return e3nn
