"""Inference: :class:`Completer` for the Python API, and the file, folder and pipe batch runners."""

from scarp.inference.completer import Completer, Completion

__all__ = ["Completer", "Completion"]
