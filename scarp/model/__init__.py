"""The SCARP network and its learned baselines (torch and e3nn, imported when this package is)."""

from scarp.model.baselines import MODEL_KINDS, ShapeOnly, build_model, pca_frame
from scarp.model.network import Scarp, ScarpConfig, count_parameters

__all__ = ["MODEL_KINDS", "Scarp", "ScarpConfig", "ShapeOnly", "build_model", "count_parameters", "pca_frame"]
