"""Tabletop scenes: the support plane, the objects on it, and each one named, completed and posed.

:mod:`~scarp.scene.segment` finds the table and cuts the rest into pieces;
:mod:`~scarp.scene.complete` joins the pieces of each object with the shape
prior and completes it; :mod:`~scarp.scene.gravity` takes the table's normal
as the up axis of the objects that stand on it; :mod:`~scarp.scene.grasp`
keeps the grasps that clear the table and the other objects;
:mod:`~scarp.scene.files` runs it over files, :mod:`~scarp.scene.evaluate`
scores it against generated truth. Frames and units are the scene's own.
"""

from scarp.scene.complete import SceneObject, SceneResult, complete_scene
from scarp.scene.segment import Segmentation, segment_scene

__all__ = ["SceneObject", "SceneResult", "Segmentation", "complete_scene", "segment_scene"]
