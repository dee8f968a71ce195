"""The SCARP network (torch and e3nn, imported when this package is)."""

from scarp.model.network import Scarp, ScarpConfig, count_parameters

__all__ = ["Scarp", "ScarpConfig", "count_parameters"]
