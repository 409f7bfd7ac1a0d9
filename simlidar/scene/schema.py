"""The scene YAML schema (``docs/SCENES.md``): metres and degrees, z-up world.

Objects are a discriminated union on ``type`` (ground, box, building, wall, cylinder, mesh). The
scene owns the sensor's default pose (``sensor.mount``) and the band where people stand.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, field_validator

from simlidar.scene.classes import SEMANTIC_CLASSES
from simlidar.schema import UNION_TAGS, Schema

Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Size2 = Annotated[list[Annotated[float, Field(gt=0.0)]], Field(min_length=2, max_length=2)]
Size3 = Annotated[list[Annotated[float, Field(gt=0.0)]], Field(min_length=3, max_length=3)]
OBJECT_CLASSES = tuple(c for c in SEMANTIC_CLASSES if c != "person")


class _Object(Schema):
    name: str | None = Field(None, min_length=1, description="unique name (default: type and index)")
    cls: str | None = Field(None, alias="class", description=f"semantic class: {', '.join(OBJECT_CLASSES)}")
    reflectivity: float = Field(0.3, ge=0.0, le=1.0, description="diffuse reflectivity in [0, 1]")
    yaw_deg: float = Field(0.0, ge=-360.0, le=360.0, description="rotation about z, deg")

    @field_validator("cls")
    @classmethod
    def _known_class(cls, v: str | None) -> str | None:
        if v is not None and v not in OBJECT_CLASSES:
            raise ValueError(f"one of {', '.join(OBJECT_CLASSES)}")
        return v


class Ground(_Object):
    type: Literal["ground"]
    size: Size2 = Field([200.0, 200.0], description="x, y extent, m")
    center: Vec2 = [0.0, 0.0]
    z: float = 0.0


class Box(_Object):
    type: Literal["box", "building"]
    size: Size3
    center: Vec3


class Wall(_Object):
    type: Literal["wall"]
    start: Vec2 = Field(alias="from")
    end: Vec2 = Field(alias="to")
    height: float = Field(3.0, gt=0.0)
    thickness: float = Field(0.3, gt=0.0)
    z: float = 0.0


class Cylinder(_Object):
    type: Literal["cylinder"]
    center: Vec3
    radius: float = Field(gt=0.0)
    height: float = Field(gt=0.0)
    sections: int = Field(24, ge=3, le=512)


class MeshObject(_Object):
    type: Literal["mesh"]
    file: str = Field(min_length=1, description="OBJ, PLY, GLB or STL, relative to the scene file")
    scale: float = Field(1.0, gt=0.0)
    translate: Vec3 = [0.0, 0.0, 0.0]


SceneObject = Annotated[Union[Ground, Box, Wall, Cylinder, MeshObject], Field(discriminator="type")]
UNION_TAGS.update({"ground", "box", "building", "wall", "cylinder", "mesh"})


class Mount(Schema):
    """The sensor's pose in the world: position (m) and roll, pitch, yaw (deg; positive pitch tilts
    the sensor's forward axis down)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 1.8
    roll_deg: float = Field(0.0, ge=-180.0, le=180.0)
    pitch_deg: float = Field(0.0, ge=-90.0, le=90.0)
    yaw_deg: float = Field(0.0, ge=-360.0, le=360.0)


class SensorPlacement(Schema):
    mount: Mount = Mount()


class PeopleBand(Schema):
    distance_m: Annotated[list[Annotated[float, Field(gt=0.0)]], Field(min_length=2, max_length=2)] = [12.0, 28.0]
    azimuth_deg: Annotated[list[Annotated[float, Field(ge=-180.0, le=180.0)]], Field(min_length=2, max_length=2)] = [-20.0, 20.0]

    @field_validator("distance_m", "azimuth_deg")
    @classmethod
    def _ordered(cls, v: list[float]) -> list[float]:
        if v[0] > v[1]:
            raise ValueError("[min, max] with min <= max")
        return v


class SceneFile(Schema):
    name: str | None = Field(None, min_length=1, description="scene name (default: the file's stem)")
    description: str = ""
    sensor: SensorPlacement = SensorPlacement()
    people: PeopleBand = PeopleBand()
    objects: list[SceneObject] = Field(min_length=1)
