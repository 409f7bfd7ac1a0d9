"""The sensor YAML schema (``docs/SENSORS.md``): degrees, microseconds, metres, hertz.

A sensor file describes the device only; where it stands is the scene's ``sensor.mount`` (and,
with moving platforms, the platform's). ``base:`` (a preset or file to start from) is resolved
before validation, so the model always sees the merged mapping.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from simlidar.schema import UNION_FIELDS, UNION_TAGS, Schema, field_error
from simlidar.sensor.beams import BEAM_MODELS, BeamModel
from simlidar.sensor.model import INTENSITY_CHANNELS, RETURN_MODES, SUBRAY_COUNTS
from simlidar.sensor.patterns import PATTERNS

Degrees = Annotated[float, Field(ge=-360.0, le=360.0)]


class _Defaulted(Schema):
    """A nested section whose unset fields come from the base sensor, else from ``defaults``
    (the one place they are declared): ``get(key)``."""

    defaults: ClassVar[dict] = {}

    def get(self, key: str):
        value = getattr(self, key)
        return self.defaults[key] if value is None else value


class BeamSection(_Defaulted):
    """The beam (``docs/SENSORS.md``). Unset fields come from the base sensor, else the
    defaults: a thin ray, no divergence. ``subrays`` above 1 selects the sub-ray reference."""

    defaults: ClassVar[dict] = {"model": "thin", "divergence_mrad": [0.0, 0.0], "subrays": 1}

    model: str | None = Field(
        None, description="the beam model (simlidar.sensor.beams): thin (one ray), edge (the Gaussian beam's edges on "
                          "people, the presets' default) or subrays (the sub-ray reference; set by subrays > 1)")
    divergence_mrad: list[Annotated[float, Field(ge=0.0, le=100.0)]] | None = Field(
        None, min_length=2, max_length=2, description="[horizontal, vertical] beam divergence, full width at half maximum, mrad")
    subrays: Literal[SUBRAY_COUNTS] | None = Field(
        None, description="sub-rays sampling the footprint: the centre and 1-4 rings of 6k (1 = a thin ray)")

    @field_validator("model")
    @classmethod
    def _registered(cls, v):
        if v is not None and v not in BEAM_MODELS:
            raise ValueError(f"one of {', '.join(BEAM_MODELS.types)}")
        return v

    @property
    def kind(self) -> type[BeamModel]:
        """The beam model this section selects: ``subrays`` when more than one sub-ray, else its
        ``model`` (default: thin)."""
        return BEAM_MODELS["subrays" if self.get("subrays") > 1 else self.get("model")]


class ReturnsSection(_Defaulted):
    """What the sensor reports from a pulse (``simlidar.sensor.waveform``). Unset fields come from
    the base sensor, else the defaults: the strongest return, 1 m range resolution."""

    defaults: ClassVar[dict] = {"mode": "strongest", "range_resolution_m": 1.0}

    mode: Literal[RETURN_MODES] | None = Field(
        None, description="strongest, last, dual (last + strongest, Velodyne) or dual_strongest (strongest + second, Ouster)")
    range_resolution_m: float | None = Field(None, gt=0.0, le=100.0,
                                             description="sub-ray hits closer than this merge into one return, m")


# ``beam``: a section, or the name of a model ("thin", "edge") standing for {model: name, subrays: 1}
Beam = Annotated[Union[Annotated[BeamSection, Tag("section")], Annotated[Literal[tuple(BEAM_MODELS.types)], Tag("model name")]],
                 Discriminator(lambda v: "model name" if isinstance(v, str) else "section")]
UNION_TAGS.update(("section", "model name"))
UNION_FIELDS.add("beam")


class SensorFile(Schema):
    """One LiDAR: a rotating multi-beam sensor (the default ``pattern``) or, with another
    ``pattern``, a one-laser scanner. Per-laser lists are in firing (laser) order."""

    moved: ClassVar[dict[str, str]] = {"mount": "a sensor file describes the device; the scene's sensor.mount places it"}

    name: str | None = Field(None, min_length=1, description="preset name (default: the file's stem)")
    source: str | None = Field(None, description="where the numbers come from (calibration file, datasheet)")
    elevation_deg: list[Annotated[float, Field(ge=-90.0, le=90.0)]] = Field(min_length=1, max_length=4096,
                                                                           description="per-laser elevation, deg, positive up")
    azimuth_offset_deg: list[Annotated[float, Field(gt=-180.0, lt=180.0)]] | None = Field(
        None, description="per-laser azimuth offset from the encoder angle, deg (default 0)")
    firing_offset_us: list[Annotated[float, Field(ge=0.0)]] | None = Field(
        None, description="per-laser firing time after the column start, us (default 0)")
    beam_origin_offset_m: float = Field(0.0, ge=0.0, le=1.0, description="Ouster beam-origin offset from the axis, m")
    columns: int = Field(ge=1, le=16384, description="firings (columns) per revolution")
    rate_hz: float = Field(gt=0.0, le=100.0, description="revolutions per second")
    direction: Literal["cw", "ccw"] = Field("cw", description="encoder rotation seen from above")
    start_azimuth_deg: Degrees = Field(180.0, description="encoder azimuth at t = 0 (column 0), deg")
    min_range_m: float = Field(0.0, ge=0.0)
    max_range_m: float = Field(gt=0.0, le=10000.0)
    noise_sigma_a_m: float = Field(0.0, ge=0.0, le=10.0, description="range noise sigma = a + b * range: a, m")
    noise_sigma_b: float = Field(0.0, ge=0.0, le=1.0, description="range noise sigma = a + b * range: b")
    drop_prob: float = Field(0.0, ge=0.0, le=1.0, description="random ray drop probability")
    weak_drop_intensity: float = Field(0.0, ge=0.0, description="returns whose raw energy is below this are dropped "
                                                                "(soft threshold), whatever intensity_channel reports")
    weak_drop_softness: float = Field(0.25, ge=0.0)
    intensity_ref_range_m: float = Field(10.0, gt=0.0)
    intensity_falloff_exp: float = Field(2.0, ge=0.0, le=8.0)
    intensity_channel: Literal[INTENSITY_CHANNELS] = Field(
        "energy", description="what a point's intensity reports: reflectivity (the driver's calibrated, range-compensated "
                              "reflectivity: Velodyne, Ouster REFLECTIVITY, Livox), signal (raw photon counts, falling "
                              "with range: Ouster SIGNAL) or energy (the model's raw return energy)")
    intensity_scale: float = Field(1.0, gt=0.0, le=1e6,
                                   description="reported value per unit: of reflectivity (1.0: [0, 1] as KITTI stores "
                                               "it; 100: Velodyne's 0-100 diffuse byte as nuScenes stores it), of "
                                               "energy for signal (counts); 1 for energy")
    intensity_gamma: float = Field(1.0, ge=0.1, le=1.0,
                                   description="the reflectivity channel's response: reported = scale x reflectivity^gamma "
                                               "(1: linear; below 1: weak returns read nearer strong ones, as a "
                                               "compressive detector reports them)")
    beam: Beam | None = Field(None, description="the beam: model, divergence, sub-rays (default: a thin ray); "
                                                       "'thin' or 'edge' for {model: ...}")
    returns: ReturnsSection | None = Field(None, description="return mode and range resolution (default: strongest, 1 m)")
    pattern: PATTERNS.field() | None = Field(None, description="scan pattern: {type: rotating} (default), risley, raster, ... "
                                                                 "(simlidar.sensor.patterns)")

    @field_validator("beam", mode="before")
    @classmethod
    def _beam_shorthand(cls, v):  # beam: thin / beam: edge
        return beam_shorthand(v)

    @model_validator(mode="after")
    def _per_laser_lists_match(self) -> SensorFile:
        n = len(self.elevation_deg)
        for key in ("azimuth_offset_deg", "firing_offset_us"):
            values = getattr(self, key)
            if values is not None and len(values) != n:
                raise field_error(key, f"expected {n} values (one per laser, as elevation_deg), found {len(values)}")
        period_us = 1e6 / (self.rate_hz * self.columns)
        if self.firing_offset_us is not None and max(self.firing_offset_us) >= period_us:
            raise field_error("firing_offset_us", f"expected offsets below the column period {period_us:.4g} us, "
                                                  f"found {max(self.firing_offset_us)}")  # fmt: skip
        if self.intensity_channel == "energy" and self.intensity_scale != 1.0:
            raise field_error("intensity_scale", f"expected 1 with intensity_channel: energy (the model's own unit; "
                                                 f"signal takes a counts scale), found {self.intensity_scale}")  # fmt: skip
        if self.intensity_gamma != 1.0 and self.intensity_channel != "reflectivity":
            raise field_error("intensity_gamma", f"expected 1 with intensity_channel: {self.intensity_channel} (a response "
                                                 f"curve belongs to a reflectivity channel), found {self.intensity_gamma}")  # fmt: skip
        if self.max_range_m <= self.min_range_m:
            raise field_error("max_range_m", f"expected more than min_range_m ({self.min_range_m}), found {self.max_range_m}")
        shots = self.pattern.shots_per_frame(self.rate_hz) if self.pattern is not None else None
        if shots is not None:  # a one-laser pattern (simlidar.sensor.patterns.OneLaser)
            kind = self.pattern.type
            if n != 1:
                raise field_error("elevation_deg", f"expected one laser ([0.0]) with the {kind} pattern, found {n}")
            if not (self.beam or BeamSection()).kind.any_pattern:
                raise field_error("beam", f"expected a thin ray with the {kind} pattern (a beam footprint needs "
                                          f"the rotating pattern), found {self.beam.model_dump(exclude_none=True)}")  # fmt: skip
            if abs(shots - self.columns) > 1e-6 * shots:
                raise field_error("columns", f"expected the shots per frame, pattern.shot_rate_hz / rate_hz = {shots:g}, "
                                             f"found {self.columns}")  # fmt: skip
        beam = self.beam or BeamSection()  # merged with the base: a section may be partial in an override
        beam.kind.check(beam)  # the beam model's own rules
        return self


def beam_shorthand(v):
    """``beam: thin`` / ``beam: edge`` (any registered model): the mapping ``{model: ..., subrays: 1}``
    (other values as they are)."""
    if isinstance(v, str) and v in BEAM_MODELS:
        return {"model": v, "subrays": 1}
    return v
