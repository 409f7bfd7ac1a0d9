"""Static scenes from YAML (ground, boxes, buildings, walls, poles, meshes via trimesh)."""

from simlidar.scene.classes import CLASS_NAMES, PERSON_CLASS, SEMANTIC_CLASSES
from simlidar.scene.model import Scene, SceneMesh, list_scenes, load_scene

__all__ = ["Scene", "SceneMesh", "load_scene", "list_scenes", "SEMANTIC_CLASSES", "CLASS_NAMES", "PERSON_CLASS"]
