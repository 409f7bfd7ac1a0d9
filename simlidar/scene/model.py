"""Static scenes: named triangle meshes with a semantic class and a reflectivity, in the z-up world.

A scene YAML file (see ``docs/SCENES.md``) lists objects (ground, box, building, wall, cylinder,
mesh), a default sensor mount and the band of distances where people stand. Lengths in metres,
angles in degrees in YAML and radians in code.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yaml

from simlidar.errors import fail
from simlidar.scene.classes import SEMANTIC_CLASSES

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes"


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
    """Names of the shipped scenes (``scenes/*.yaml``)."""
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
    """Load a shipped scene by name or a user's scene YAML; every field is validated."""
    path = resolve_scene_path(name_or_path)
    src = str(path)
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else None
        raise fail(src, where, f"malformed YAML ({getattr(e, 'problem', e)})") from None
    if not isinstance(cfg, dict):
        raise fail(src, None, "expected a mapping with 'objects', 'sensor' and 'people'")
    objects = cfg.get("objects")
    if not isinstance(objects, list) or not objects:
        raise fail(src, "objects", "expected a non-empty list of objects")
    meshes: list[SceneMesh] = []
    names: set[str] = set()
    for i, obj in enumerate(objects):
        mesh = _build_object(obj, src, f"objects[{i}]", path.parent)
        if mesh.name in names:
            raise fail(src, f"objects[{i}].name", f"duplicate name {mesh.name!r}")
        names.add(mesh.name)
        meshes.append(mesh)
    sensor = cfg.get("sensor", {}) or {}
    m = sensor.get("mount", {}) or {}
    mount = (
        _num(m, "x", 0.0, src, "sensor.mount"),
        _num(m, "y", 0.0, src, "sensor.mount"),
        _num(m, "z", 1.8, src, "sensor.mount"),
        math.radians(_num(m, "roll_deg", 0.0, src, "sensor.mount")),
        math.radians(_num(m, "pitch_deg", 0.0, src, "sensor.mount")),
        math.radians(_num(m, "yaw_deg", 0.0, src, "sensor.mount")),
    )
    people = cfg.get("people", {}) or {}
    dist = _pair(people, "distance_m", (12.0, 28.0), src, "people")
    if not 0 < dist[0] <= dist[1]:
        raise fail(src, "people.distance_m", f"expected 0 < min <= max, got {list(dist)}")
    az = _pair(people, "azimuth_deg", (-20.0, 20.0), src, "people")
    ground = [mm for mm in meshes if mm.semantic == "ground"]
    ground_z = float(ground[0].vertices[:, 2].max()) if ground else 0.0
    return Scene(
        name=str(cfg.get("name", path.stem)),
        meshes=meshes,
        sensor_mount=mount,
        people_distance_m=dist,
        people_azimuth_rad=(math.radians(az[0]), math.radians(az[1])),
        ground_z=ground_z,
        source=src,
        description=str(cfg.get("description", "")),
        config=cfg,
    )


def _num(d: dict, key: str, default: float | None, src: str, where: str) -> float:
    v = d.get(key, default)
    if v is None:
        raise fail(src, f"{where}.{key}", "required number is missing")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise fail(src, f"{where}.{key}", f"expected a finite number, got {v!r}")
    return float(v)


def _vec(d: dict, key: str, n: int, default, src: str, where: str) -> np.ndarray:
    v = d.get(key, default)
    if v is None:
        raise fail(src, f"{where}.{key}", f"required list of {n} numbers is missing")
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise fail(src, f"{where}.{key}", f"expected a list of {n} finite numbers, got {v!r}")
    return a


def _pair(d: dict, key: str, default, src: str, where: str) -> tuple[float, float]:
    a = _vec(d, key, 2, default, src, where)
    return float(a[0]), float(a[1])


def _positive(a: np.ndarray, src: str, field_: str) -> np.ndarray:
    if np.any(a <= 0):
        raise fail(src, field_, f"expected positive sizes, got {a.tolist()}")
    return a


def _build_object(obj: Any, src: str, where: str, base: Path) -> SceneMesh:
    if not isinstance(obj, dict):
        raise fail(src, where, "expected a mapping with a 'type'")
    kind = obj.get("type")
    default_class = {"ground": "ground", "building": "building", "wall": "wall", "cylinder": "pole"}.get(kind, "prop")
    cls = obj.get("class", default_class)
    if cls not in SEMANTIC_CLASSES or cls == "person":
        raise fail(src, f"{where}.class", f"unknown class {cls!r}; expected one of {', '.join(c for c in SEMANTIC_CLASSES if c != 'person')}")
    refl = _num(obj, "reflectivity", 0.3, src, where)
    if not 0.0 <= refl <= 1.0:
        raise fail(src, f"{where}.reflectivity", f"expected a value in [0, 1], got {refl}")
    yaw = math.radians(_num(obj, "yaw_deg", 0.0, src, where))
    if kind == "ground":
        sx, sy = _positive(_vec(obj, "size", 2, [200.0, 200.0], src, where), src, f"{where}.size")
        cx, cy = _vec(obj, "center", 2, [0.0, 0.0], src, where)
        z = _num(obj, "z", 0.0, src, where)
        v = np.array([[cx - sx / 2, cy - sy / 2, z], [cx + sx / 2, cy - sy / 2, z],
                      [cx + sx / 2, cy + sy / 2, z], [cx - sx / 2, cy + sy / 2, z]])
        tm = trimesh.Trimesh(v, np.array([[0, 1, 2], [0, 2, 3]]), process=False)
    elif kind in ("box", "building"):
        size = _positive(_vec(obj, "size", 3, None, src, where), src, f"{where}.size")
        center = _vec(obj, "center", 3, None, src, where)
        tm = trimesh.creation.box(extents=size, transform=_pose(center, yaw))
    elif kind == "wall":
        a = _vec(obj, "from", 2, None, src, where)
        b = _vec(obj, "to", 2, None, src, where)
        h = _num(obj, "height", 3.0, src, where)
        th = _num(obj, "thickness", 0.3, src, where)
        length = float(np.linalg.norm(b - a))
        if length <= 0 or h <= 0 or th <= 0:
            raise fail(src, where, "expected a wall with from != to and positive height and thickness")
        z0 = _num(obj, "z", 0.0, src, where)
        mid = (a + b) / 2
        ang = math.atan2(b[1] - a[1], b[0] - a[0])
        tm = trimesh.creation.box(extents=[length, th, h], transform=_pose([mid[0], mid[1], z0 + h / 2], ang))
    elif kind == "cylinder":
        center = _vec(obj, "center", 3, None, src, where)
        r = _num(obj, "radius", None, src, where)
        h = _num(obj, "height", None, src, where)
        if r <= 0 or h <= 0:
            raise fail(src, where, "expected positive radius and height")
        tm = trimesh.creation.cylinder(radius=r, height=h, sections=int(obj.get("sections", 24)),
                                       transform=_pose(center, yaw))
    elif kind == "mesh":
        rel = obj.get("file")
        if not isinstance(rel, str):
            raise fail(src, f"{where}.file", "expected a mesh file path (OBJ, PLY, GLB, STL)")
        mpath = (base / rel) if not Path(rel).is_absolute() else Path(rel)
        if not mpath.is_file():
            raise fail(src, f"{where}.file", f"mesh file not found: {mpath}")
        try:
            tm = trimesh.load(mpath, force="mesh", process=False)
        except Exception as e:  # trimesh raises many types for corrupt files
            raise fail(str(mpath), None, f"could not read mesh ({e})") from None
        if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
            raise fail(str(mpath), None, "expected a triangle mesh with at least one face")
        scale = _num(obj, "scale", 1.0, src, where)
        T = _pose(_vec(obj, "translate", 3, [0.0, 0.0, 0.0], src, where), yaw)
        T[:3, :3] *= scale
        tm = tm.copy()
        tm.apply_transform(T)
    else:
        raise fail(src, f"{where}.type", f"unknown object type {kind!r}; expected ground, box, building, wall, cylinder or mesh")
    name = str(obj.get("name", f"{kind}{where[where.index('['):]}"))
    return SceneMesh(name=name, vertices=np.asarray(tm.vertices, dtype=np.float64),
                     faces=np.asarray(tm.faces, dtype=np.int32), semantic=cls,
                     semantic_id=SEMANTIC_CLASSES[cls], reflectivity=refl)


def _pose(center, yaw: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = center
    return T
