"""Static scenes: named triangle meshes with a semantic class and a reflectivity, in the z-up world.

A scene YAML file (see ``docs/SCENES.md``; schema ``simlidar.scene.schema.SceneFile``) lists
objects (ground, box, building, wall, cylinder, mesh), the sensor's mount (the one owner of the
sensor's pose) and the band of distances where people stand. Lengths in metres, angles in
degrees in YAML and radians in code.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from simlidar.errors import fail
from simlidar.scene.classes import SEMANTIC_CLASSES
from simlidar.scene.mesh_file import check_mesh_header
from simlidar.scene.schema import Box, Cylinder, Ground, SceneFile, SceneObject, Wall
from simlidar.schema import read_yaml, validate

SCENES_DIR = Path(__file__).resolve().parent / "data"  # package data: a wheel install has them too


@dataclass
class SceneMesh:
    """One static mesh. ``vertices`` (V,3) float64 world metres, ``faces`` (F,3) int32."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    semantic: str
    semantic_id: int
    reflectivity: float


@dataclass
class Scene:
    """A static scene in the z-up world (metres).

    ``sensor_mount`` is (x, y, z, roll, pitch, yaw) in metres and radians (positive pitch tilts the
    sensor's forward axis down). ``people_distance_m`` is the horizontal distance band from the
    sensor where people stand, ``people_azimuth_rad`` the azimuth band (world frame, 0 on +x).
    """

    name: str
    meshes: list[SceneMesh]
    sensor_mount: tuple[float, float, float, float, float, float]
    people_distance_m: tuple[float, float]
    people_azimuth_rad: tuple[float, float]
    ground_z: float = 0.0
    source: str = ""
    description: str = ""
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def num_triangles(self) -> int:
        return int(sum(len(m.faces) for m in self.meshes))

    def obstacle_meshes(self) -> list[SceneMesh]:
        """Meshes a person cannot stand inside (everything but the ground)."""
        return [m for m in self.meshes if m.semantic != "ground"]

    def point_inside_obstacle(self, xy: np.ndarray, z: float = 0.5, margin: float = 0.25) -> np.ndarray:
        """Bool (N,) for horizontal positions ``xy`` (N,2) whose footprint (radius ``margin``) at
        height ``z`` above ground lies inside an obstacle's axis-aligned bounds."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        inside = np.zeros(len(xy), dtype=bool)
        for m in self.obstacle_meshes():
            lo, hi = m.vertices.min(0), m.vertices.max(0)
            zz = self.ground_z + z
            if not (lo[2] <= zz <= hi[2]):
                continue
            inside |= np.all((xy >= lo[:2] - margin) & (xy <= hi[:2] + margin), axis=1)
        return inside


def list_scenes() -> list[str]:
    """Names of the shipped scenes (``simlidar/scene/data/*.yaml``)."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))


def resolve_scene_path(name_or_path: str | os.PathLike) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise fail(str(p), None, "scene file not found")
        return p
    cand = SCENES_DIR / f"{name_or_path}.yaml"
    if cand.is_file():
        return cand
    raise fail("scene", str(name_or_path), f"unknown scene; expected one of {', '.join(list_scenes())} or a .yaml path")


def load_scene(name_or_path: str | os.PathLike) -> Scene:
    """Load a shipped scene by name or a user's scene YAML, validated by ``SceneFile``."""
    path = resolve_scene_path(name_or_path)
    src = str(path)
    raw = read_yaml(path, "scene")
    cfg = validate(SceneFile, raw, src)
    meshes: list[SceneMesh] = []
    names: set[str] = set()
    for i, obj in enumerate(cfg.objects):
        mesh = _build_object(obj, src, f"objects[{i}]", path.parent)
        if mesh.name in names:
            raise fail(src, f"objects[{i}].name", f"a unique name, found {mesh.name!r} twice")
        names.add(mesh.name)
        meshes.append(mesh)
    m = cfg.sensor.mount
    mount = (m.x, m.y, m.z, math.radians(m.roll_deg), math.radians(m.pitch_deg), math.radians(m.yaw_deg))
    dist = (float(cfg.people.distance_m[0]), float(cfg.people.distance_m[1]))
    az = cfg.people.azimuth_deg
    ground = [mm for mm in meshes if mm.semantic == "ground"]
    ground_z = float(ground[0].vertices[:, 2].max()) if ground else 0.0
    return Scene(
        name=cfg.name or path.stem,
        meshes=meshes,
        sensor_mount=mount,
        people_distance_m=dist,
        people_azimuth_rad=(math.radians(az[0]), math.radians(az[1])),
        ground_z=ground_z,
        source=src,
        description=cfg.description,
        config=raw,
    )


_DEFAULT_CLASS = {"ground": "ground", "building": "building", "wall": "wall", "cylinder": "pole"}


def _build_object(obj: SceneObject, src: str, where: str, base: Path) -> SceneMesh:
    """One validated scene object -> its triangle mesh in the world."""
    cls = obj.cls or _DEFAULT_CLASS.get(obj.type, "prop")
    yaw = math.radians(obj.yaw_deg)
    if isinstance(obj, Ground):
        (sx, sy), (cx, cy), z = obj.size, obj.center, obj.z
        v = np.array([[cx - sx / 2, cy - sy / 2, z], [cx + sx / 2, cy - sy / 2, z],
                      [cx + sx / 2, cy + sy / 2, z], [cx - sx / 2, cy + sy / 2, z]])
        tm = trimesh.Trimesh(v, np.array([[0, 1, 2], [0, 2, 3]]), process=False)
    elif isinstance(obj, Box):
        tm = trimesh.creation.box(extents=obj.size, transform=_pose(obj.center, yaw))
    elif isinstance(obj, Wall):
        a, b = np.asarray(obj.start), np.asarray(obj.end)
        length = float(np.linalg.norm(b - a))
        if length <= 0:
            raise fail(src, f"{where}.to", f"a point other than 'from', found {obj.end}")
        mid = (a + b) / 2
        ang = math.atan2(b[1] - a[1], b[0] - a[0])
        tm = trimesh.creation.box(extents=[length, obj.thickness, obj.height],
                                  transform=_pose([mid[0], mid[1], obj.z + obj.height / 2], ang))
    elif isinstance(obj, Cylinder):
        tm = trimesh.creation.cylinder(radius=obj.radius, height=obj.height, sections=obj.sections,
                                       transform=_pose(obj.center, yaw))
    else:
        mpath = (base / obj.file) if not Path(obj.file).is_absolute() else Path(obj.file)
        if not mpath.is_file():
            raise fail(src, f"{where}.file", f"an existing mesh file, found no file {mpath}")
        check_mesh_header(mpath)  # a declared count the file cannot hold is refused before trimesh allocates it
        try:
            tm = trimesh.load(mpath, force="mesh", process=False)
        except Exception as e:  # trimesh raises many types for corrupt files
            raise fail(str(mpath), None, f"could not read mesh ({e})") from None
        if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
            raise fail(str(mpath), None, "expected a triangle mesh with at least one face")
        T = _pose(obj.translate, yaw)
        T[:3, :3] *= obj.scale
        tm = tm.copy()
        tm.apply_transform(T)
    name = obj.name or f"{obj.type}{where[where.index('['):]}"
    return SceneMesh(name=name, vertices=np.asarray(tm.vertices, dtype=np.float64),
                     faces=np.asarray(tm.faces, dtype=np.int32), semantic=cls,
                     semantic_id=SEMANTIC_CLASSES[cls], reflectivity=obj.reflectivity)


def _pose(center, yaw: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = center
    return T
