"""The generation-config schema (``docs/GENERATE.md``, ``configs/example.yaml``): one typed model
per section, one default per setting, degrees and metres as people write them.

``GenerationFile`` validates types, ranges and names of fields; ``simlidar.generate.config``
then resolves what needs the world (sensor presets and files, scenes, motion files, bodies,
distances against each sensor's range, paths through obstacles) before anything is written.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, Union

from pydantic import AfterValidator, Discriminator, Field, Tag, create_model, field_validator, model_validator

from pydantic_core import PydanticCustomError

from simlidar.body.clothing import CARRIED, check_clothing_name, clothing_names
from simlidar.body.population import POPULATIONS
from simlidar.camera.schema import CameraEntry, check_names
from simlidar.raycast import PEOPLE_CASTERS
from simlidar.raycast.factory import BACKENDS, check_backend
from simlidar.schema import UNION_FIELDS, UNION_TAGS, ConfigPath, Schema, field_error
from simlidar.placement import PLACEMENTS, default_placements, ordered_band
from simlidar.platform import PLATFORMS
from simlidar.scene.schema import Mount
from simlidar.sensor.schema import SensorFile


def _kind(v: Any) -> str:
    return "name" if isinstance(v, str) else "entry"


PlacementEntry = PLACEMENTS.field()  # standing, line, circle, random_walk, ... (simlidar.placement)
UNION_TAGS.update(("name", "entry"))

# a sensor entry: a preset or file plus any sensor-file field as an override, in YAML units
_SENSOR_OVERRIDES = {n: ((Annotated[f.annotation, *f.metadata] if f.metadata else f.annotation) | None, None)
                     for n, f in SensorFile.model_fields.items() if n not in ("name", "source")}  # the file's types and bounds


class _SensorEntryBase(Schema):
    """A sensor entry's own checks: its cameras' names are unique (each names a folder and a group)."""

    @model_validator(mode="after")
    def _unique_camera_names(self):
        check_names(self.cameras)
        return self


SensorEntry = create_model("SensorEntry", __base__=_SensorEntryBase, preset=(str, Field(min_length=1)),
                           platform=(PLATFORMS.field() | None, Field(None, description="what carries the sensor (default: static on the scene's mount)")),
                           deskew=(bool | None, Field(None, description="moving platform: also store points motion-compensated into the sweep-start sensor frame")),
                           cameras=(list[CameraEntry] | None, Field(None, description="cameras on this sensor's rig, rendered with every sequence (docs/GENERATE.md, Cameras)")),
                           **_SENSOR_OVERRIDES)


class MotionEntry(Schema):
    name: str | None = Field(None, min_length=1, description="a library action (simlidar motion list) or a motion file")
    file: ConfigPath | None = Field(None, min_length=1, description="AMASS .npz, BVH or native .npz, relative to the config file")
    speed: float | None = Field(None, gt=0.0, le=10.0)
    amplitude: float | None = Field(None, gt=0.0, le=10.0)
    variation: float | None = Field(None, ge=0.0, le=10.0)
    fps: float | None = Field(None, gt=0.0, le=1000.0)

    @model_validator(mode="after")
    def _one_source(self) -> MotionEntry:
        if (self.name is None) == (self.file is None):
            raise field_error("name", "exactly one of 'name' (a library action) or 'file'")
        return self


class SceneEntry(Schema):
    """A shipped or user scene with its sensor mount changed: ``{scene: street, mount: {z: 1.73}}``
    (the mount fields given replace the scene's own; the others stay the scene's)."""

    scene: str = Field(min_length=1, description="a scene name (simlidar/scene/data/*.yaml) or a scene YAML path")
    mount: Mount = Field(description="the sensor's pose in the world, fields given replace the scene's (m, deg)")
    name: str | None = Field(None, min_length=1, description="the scene's name in shard names and labels (default: the scene's)")

    def mount_overrides(self) -> dict[str, float]:
        """The mount fields the entry sets (m, deg)."""
        return self.mount.model_dump(exclude_unset=True)


def _no_clothing(v: str) -> str:
    if v != "none":
        raise ValueError(f"'none' or a list of outfits or garments ({', '.join(clothing_names())})")
    return v


Clothing = Annotated[Union[Annotated[Annotated[str, AfterValidator(_no_clothing)], Tag("none")],
                           Annotated[list[Annotated[str, AfterValidator(check_clothing_name)]], Field(min_length=1), Tag("outfits")]],
                     Discriminator(lambda v: "none" if isinstance(v, str) else "outfits")]
UNION_TAGS.update(("none", "outfits"))
UNION_FIELDS.add("clothing")


class CarriedSection(Schema):
    """Things people carry (docs/BODY.md, Clothing): each person holds one of ``items``, drawn
    with the person's seed, with ``probability``."""

    items: list[Literal[CARRIED]] = Field(list(CARRIED), min_length=1, description="what may be carried (default: all)")
    probability: float = Field(ge=0.0, le=1.0, description="the share of people carrying one")


class Bodies(Schema):
    model: str = Field("open", min_length=1, description="open, or a path to an SMPL .pkl/.npz")
    population: Literal["realistic", "paper", "mean"] = Field(
        "realistic", description="who the bodies are (docs/BODY.md, Populations): realistic: adults, half men, half "
                                 "women, NHANES 2015-2018 heights (Fryar et al. 2021), each person in an outfit of the "
                                 "catalogue; paper: LiDARHuman26M's volunteers (heights ~ N(1.72, 0.07) m, everyday "
                                 "clothes); mean: body 0 the mean shape, the others betas ~ N(0, sigma), unclothed")
    count: int = Field(1, ge=1, le=1_000_000, description="bodies drawn from the population (mean: body 0 = mean shape)")
    betas: list[Annotated[list[float], Field(min_length=1)]] | None = Field(None, min_length=1,
                                                                          description="explicit betas per body (count and "
                                                                                      "the population's shapes ignored)")
    sigma: float = Field(1.0, ge=0.0, le=5.0, description="population mean: std of the drawn betas")
    clothing: Clothing | None = Field(None, description="none (unclothed), or outfits/garments of the catalogue "
                                                        "(docs/BODY.md), one drawn per person with the person's seed "
                                                        "(default: the population's outfits; mean: none)")

    carried: CarriedSection | None = Field(None, description="things carried (backpack, shoulder bag): "
                                                           "{probability: 0.3, items: [backpack]} (default: none)")

    def canonical(self, out: dict) -> dict:
        """``out`` (this section's dump) as configs record it (``carried`` only when set): ``population`` only when not
        ``mean`` and ``clothing`` only when set and, for ``mean``, not ``none`` (as
        ``Export.late_fields``, but omitted where they ask for the unclothed mean-shape bodies
        rather than at the schema default: such a config's canonical dict and hash do not name
        them; for another population ``none`` differs from unset)."""
        if self.population == "mean":
            del out["population"]
        if self.clothing is None or (self.clothing == "none" and self.population == "mean"):
            del out["clothing"]
        if self.carried is None:
            del out["carried"]
        return out

    @property
    def clothing_entries(self) -> tuple[str, ...]:
        """The outfits or garments drawn per person: ``clothing``, else the population's (() = unclothed)."""
        if self.clothing is None:
            return POPULATIONS[self.population].clothing
        return () if self.clothing == "none" else tuple(self.clothing)


class Simulation(Schema):
    block_columns: int = Field(1, ge=1, le=65536, description="rolling shutter: columns sharing one body pose")
    backend: Annotated[str, AfterValidator(check_backend)] = Field(
        "default", description="static-scene ray caster: default or a registered backend (simlidar.raycast.factory.BACKENDS)",
        json_schema_extra={"enum": ["default", *BACKENDS.types]})
    noise: bool = Field(True, description="range noise, ray drop and weak-return drop from the sensor YAML")
    store: Literal["all", "people"] = Field("all", description="which points are written")
    scope: Literal["all", "people"] = Field("all", description="simulate whole sweeps or only the people's columns")
    store_vertices: bool = Field(False, description="also store posed vertices per frame and person")
    reflectivity: Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=2, max_length=2)] = Field(
        [0.3, 0.7], description="band of clothing reflectivity drawn per person")
    people_caster: Annotated[str, AfterValidator(PEOPLE_CASTERS.check_name)] = Field(
        "auto", description="auto: the compiled angular caster (a rotating sensor on a static mount), else the compiled "
                            "any-ray clustered caster; or a registered people caster (simlidar.raycast.PEOPLE_CASTERS): "
                            "angular, clustered: that one (angular takes a fixed rotating grid only); angular-numpy: the "
                            "angular caster's numpy reference; bvh: the Embree BVH rebuilt per pose (the reference, "
                            "slow); warp: the batched Warp caster, 16 sweeps per launch, on a GPU when Warp sees one",
        json_schema_extra={"enum": list(PEOPLE_CASTERS.names)})

    _band = field_validator("reflectivity")(classmethod(lambda cls, v: ordered_band(v)))

    # recorded in the canonical config only when not at their default (see Export.late_fields)
    late_fields: ClassVar[tuple[str, ...]] = ("people_caster",)


class Export(Schema):
    lidarcap: bool = Field(True, description="write lidarcap_train.hdf5 / lidarcap_test.hdf5")
    test_fraction: float = Field(0.25, ge=0.0, le=1.0, description="fraction of motions and of bodies held out for test")
    full_joints: Literal["official", "fk", "posed"] = Field("official", description="official: J_regressor x posed vertices, beta = 0")
    min_points: int = Field(1, ge=1, le=100_000, description="frames with fewer person points end a LiDARCap sequence")
    crop: Literal["exact", "segmented", "realistic"] = Field(
        "exact", description="exact: the person's points only; segmented: those less the mixed returns (what a "
        "background-erasing segmentation keeps, as LiDARHuman26M's); realistic: a tracker's box around the person, "
        "ground removed by a plane fit")
    crop_margin_m: float = Field(0.3, ge=0.0, le=2.0, description="realistic crop: margin of the box around the joints, m")
    ground_threshold_m: float = Field(0.1, ge=0.0, le=1.0, description="realistic crop: points this close to the fitted ground are removed, m")

    # recorded in the canonical config only when not at their default: a config that does not
    # set them has the hash and the bytes of one written without these fields
    late_fields: ClassVar[tuple[str, ...]] = ("crop", "crop_margin_m", "ground_threshold_m")


class GenerationFile(Schema):
    """A generation config: sensors x scenes x motions x bodies x placements x repeats shards."""

    name: str = Field("dataset", min_length=1, description="dataset name (recorded in the manifest)")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="master seed")
    duration_s: float = Field(10.0, ge=0.05, le=3600.0, description="length of each sequence, s")
    sensors: list[Annotated[Union[Annotated[str, Tag("name")], Annotated[SensorEntry, Tag("entry")]], Discriminator(_kind)]] = Field(
        ["lidarhuman26m"], min_length=1, description="preset names, sensor YAML paths, or {preset: ..., <sensor field>: value}")
    scenes: list[Annotated[Union[Annotated[Annotated[str, Field(min_length=1)], Tag("name")], Annotated[SceneEntry, Tag("entry")]], Discriminator(_kind)]] = Field(
        ["patio"], min_length=1, description="scene names or YAML paths, or {scene: ..., mount: {...}} to move the sensor")
    motions: list[Annotated[Union[Annotated[str, Tag("name")], Annotated[MotionEntry, Tag("entry")]], Discriminator(_kind)]] = Field(
        ["walking"], min_length=1, description="library actions, motion files, or {name|file: ..., speed: ...}")
    bodies: Bodies = Bodies()
    people_per_scene: int = Field(1, ge=1, le=16)
    placements: list[PlacementEntry] = Field(default_factory=default_placements, min_length=1)
    repeats: int = Field(1, ge=1, le=1_000_000, description="seeds per combination")
    simulation: Simulation = Simulation()
    export: Export = Export()

    @field_validator("sensors", "scenes", "motions", "placements", mode="before")
    @classmethod
    def _one_is_a_list(cls, v: Any) -> Any:
        return [v] if isinstance(v, (str, dict)) else v

    @model_validator(mode="after")
    def _realistic_crop_needs_the_scene(self) -> GenerationFile:
        if self.export.crop == "realistic" and self.simulation.store != "all":
            raise PydanticCustomError("field", "crop: realistic needs the points around the person: simulation.store must be "
                                      "'all', found {store!r}", {"key": "export", "store": self.simulation.store})  # fmt: skip
        return self

    def canonical(self) -> dict:
        """The config as the manifest and the sequence files record it (and its hash is taken
        of): every section's defaults filled, list entries as written (motions and sensors as
        mappings, motion files absolute)."""
        out = self.model_dump(by_alias=True, exclude={"sensors", "motions", "placements", "scenes"})
        out["scenes"] = [s if isinstance(s, str) else s.model_dump(exclude_unset=True) for s in self.scenes]
        out["bodies"] = self.bodies.canonical(out["bodies"])
        for section in ("simulation", "export"):
            model = getattr(self, section)
            for name in getattr(model, "late_fields", ()):
                if getattr(model, name) == type(model).model_fields[name].default:
                    del out[section][name]
        out["sensors"] = [{"preset": s} if isinstance(s, str) else s.model_dump(by_alias=True, exclude_unset=True, exclude_none=True)
                          for s in self.sensors]  # fmt: skip
        out["motions"] = [{"name": m} if isinstance(m, str) else m.model_dump(by_alias=True, exclude_unset=True, exclude_none=True)
                          for m in self.motions]  # fmt: skip
        out["placements"] = [p.model_dump(by_alias=True, exclude_unset=True, exclude_none=True) for p in self.placements]
        return out

    def resolved(self) -> dict:
        """Every field with its value or default (``simlidar config show``)."""
        out = self.model_dump(by_alias=True)
        out["sensors"] = [{"preset": s} if isinstance(s, str) else s.model_dump(by_alias=True, exclude_none=True)
                          for s in self.sensors]  # fmt: skip
        out["motions"] = [{"name": m} if isinstance(m, str) else m.model_dump(by_alias=True, exclude_none=True)
                          for m in self.motions]  # fmt: skip
        out["placements"] = [{"type": p["type"], **p} for p in out["placements"]]  # null = drawn per shard
        return out
