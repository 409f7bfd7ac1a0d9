"""Sensor YAML: presets, user files, validation and the resolved dump.

YAML uses degrees and microseconds (what people read in datasheets); ``Sensor`` uses radians and
seconds. The file is validated by its schema (``simlidar.sensor.schema.SensorFile``) and the
conversion happens here, once. Every user mistake raises SimlidarError naming the file and the
field. The sensor's pose in the world is not the sensor's business: the scene's
``sensor.mount`` places it.
"""

from __future__ import annotations

import dataclasses
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml  # the resolved dump

from simlidar.errors import fail
from simlidar.schema import read_yaml, validate
from simlidar.sensor.beams import BeamModel
from simlidar.sensor.model import FIRING_FIELDS, Firing, ReturnModel, Sensor
from simlidar.sensor.patterns.rotating import RotatingSection
from simlidar.sensor.schema import BeamSection, ReturnsSection, SensorFile, beam_shorthand
from simlidar.sensor.waveform import reports_return_fields

# device field -> (YAML key, factor: YAML value x factor = code value); other device fields keep their name and unit
_CONVERTED = {
    "elevation_rad": ("elevation_deg", math.pi / 180.0),
    "azimuth_offset_rad": ("azimuth_offset_deg", math.pi / 180.0),
    "firing_offset_s": ("firing_offset_us", 1e-6),
    "start_azimuth_rad": ("start_azimuth_deg", math.pi / 180.0),
}
# the fields with_overrides takes by name: the device's and the pattern's (Firing's)
_DEVICE = ("name", "source", "beam_origin_offset_m", "columns", "rate_hz", "direction", *_CONVERTED)
# the return model's fields at the top level of a sensor file (the rest are in its ``returns`` section)
_RETURNS_TOP = ("min_range_m", "max_range_m", "noise_sigma_a_m", "noise_sigma_b", "drop_prob", "weak_drop_intensity",
                "weak_drop_softness", "intensity_ref_range_m", "intensity_falloff_exp", "intensity_channel",
                "intensity_scale", "intensity_gamma")
# return-model fields added after the first release: dumped only when not at their default (the
# schema's), so the files of every sensor that does not use them keep their bytes
_LATE_RETURNS = {k: SensorFile.model_fields[k].default for k in ("intensity_gamma",)}
_TEXT_RETURNS = ("intensity_channel",)  # the return model's top-level fields that are not numbers
_SECTIONS = ("beam", "returns")  # nested mappings: a base or an override replaces only the keys it names
YAML_KEYS = tuple(f.alias or n for n, f in SensorFile.model_fields.items())
_PRESET_DIR = resources.files("simlidar.sensor") / "presets"


def list_presets() -> list[str]:
    """Names of the shipped presets, sorted."""
    return sorted(p.name[: -len(".yaml")] for p in _PRESET_DIR.iterdir() if p.name.endswith(".yaml"))


def _is_path(name: str) -> bool:
    return name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name or Path(name).is_file()


def sensor_source(name_or_path: str | os.PathLike) -> tuple[Path, str]:
    """(file, source label) of a preset name or a sensor YAML path; an unknown preset is an error."""
    text = os.fspath(name_or_path)
    if _is_path(text):
        return Path(text), text
    if text not in list_presets():
        raise fail(f"sensor '{text}'", None, f"unknown preset; expected one of {', '.join(list_presets())} or a path to a .yaml file")
    path = Path(str(_PRESET_DIR / f"{text}.yaml"))
    return path, f"preset {text} ({path})"


def _raw(name_or_path: str | os.PathLike, depth: int = 0) -> tuple[dict[str, Any], str]:
    """The YAML mapping of a preset or file, with ``base:`` resolved; returns (mapping, source)."""
    path, source = sensor_source(name_or_path)
    data = read_yaml(path, "sensor")
    if not isinstance(data, dict):
        raise fail(source, None, "expected a YAML mapping of sensor fields at the top level")
    if "base" in data:
        data = dict(data)
        base = data.pop("base")
        if not isinstance(base, str) or depth > 8:
            raise fail(source, "base", "expected a preset name or a path to a sensor YAML (no cycles)")
        if _is_path(base) and not Path(base).is_absolute():
            base = str(path.parent / base)
        merged, _ = _raw(base, depth + 1)
        merged.pop("name", None)
        data = _merge(merged, data)
    return data, source


def _merge(data: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """``data`` with ``changes`` applied; the sections (``beam``, ``returns``) merge key by key."""
    changes = {**changes, "beam": beam_shorthand(changes["beam"])} if "beam" in changes else changes
    out = {**data, **changes}
    for key in _SECTIONS:
        if isinstance(data.get(key), dict) and isinstance(changes.get(key), dict):
            out[key] = {**data[key], **changes[key]}
    return out


def sensor_file(name_or_path: str | os.PathLike, overrides: dict[str, Any] | None = None, where: str | None = None) -> SensorFile:
    """The validated sensor file (YAML units) of a preset or path, ``overrides`` (YAML keys and
    units, e.g. ``{"columns": 1024, "start_azimuth_deg": 0}``) applied on top. Errors name
    ``where`` (e.g. ``config.yaml: sensors[1]``) when given, else the sensor file."""
    data, source = _raw(name_or_path)
    if overrides:
        data = _merge(data, overrides)
    data.setdefault("name", Path(os.fspath(name_or_path)).stem)
    return validate(SensorFile, data, where or source)


def _from_file(f: SensorFile, source: str) -> Sensor:
    """The Sensor (radians, seconds) of a validated sensor file (degrees, microseconds): the file's
    schema has checked every field, this converts units and resolves the beam model."""
    n = len(f.elevation_deg)
    beam, returns = f.beam or BeamSection(), f.returns or ReturnsSection()
    arrays = {}
    for field, (key, factor) in _CONVERTED.items():
        v = getattr(f, key)
        a = np.asarray(v if v is not None else np.zeros(n), dtype=np.float64) * factor
        if a.ndim:
            a.setflags(write=False)
        arrays[field] = a if a.ndim else float(a)
    top = {k: getattr(f, k) if k in _TEXT_RETURNS else float(getattr(f, k)) for k in _RETURNS_TOP}
    pattern = Firing(section=f.pattern or RotatingSection(type="rotating"), columns=int(f.columns), rate_hz=float(f.rate_hz),
                     direction=f.direction, **{k: arrays.pop(k) for k in FIRING_FIELDS if k in arrays})
    return Sensor(
        name=f.name, source=f.source or source, beam_origin_offset_m=float(f.beam_origin_offset_m), **arrays,
        return_model=ReturnModel(**top, mode=returns.get("mode"), range_resolution_m=float(returns.get("range_resolution_m"))),
        beam=beam.kind(divergence_rad=tuple(float(x) * 1e-3 for x in beam.get("divergence_mrad")),
                       subrays=int(beam.get("subrays"))),
        pattern=pattern,
    )  # fmt: skip


def sensor_mapping(sensor: Sensor, exact: bool = True) -> dict[str, Any]:
    """The sensor as the mapping of a sensor file (YAML keys and units), the one dump: ``exact``
    (what ``with_overrides`` validates again): every field and section, values unrounded; else
    as a file records it (``sensor_to_yaml``): degrees to 1e-10, microseconds to 1e-6, the
    fields added after the first release only when set, ``beam`` and ``returns`` only when they
    change the simulation (``simlidar.sensor.waveform.reports_return_fields``)."""
    def converted(field: str) -> Any:
        factor = _CONVERTED[field][1]
        v = getattr(sensor, field)
        if exact:
            return (np.asarray(v, dtype=np.float64) / factor).tolist()
        return [round(float(x) * 1e6, 6) for x in v] if field == "firing_offset_s" else _deg(v)

    rm, beam = sensor.return_model, sensor.beam
    out: dict[str, Any] = {"name": sensor.name, "source": sensor.source, "elevation_deg": converted("elevation_rad"),
                           "azimuth_offset_deg": converted("azimuth_offset_rad"),
                           "firing_offset_us": converted("firing_offset_s"),
                           "beam_origin_offset_m": sensor.beam_origin_offset_m, "columns": sensor.columns,
                           "rate_hz": sensor.rate_hz, "direction": sensor.direction,
                           "start_azimuth_deg": converted("start_azimuth_rad")}
    out.update({k: getattr(rm, k) for k in _RETURNS_TOP
                if exact or k not in _LATE_RETURNS or getattr(rm, k) != _LATE_RETURNS[k]})
    if exact or reports_return_fields(sensor):  # a thin-ray single-return sensor's file has neither (its files' bytes)
        out["beam"] = {"model": beam.model, "divergence_mrad": [v * 1e3 if exact else round(v * 1e3, 9)
                                                                for v in beam.divergence_rad], "subrays": beam.subrays}
        out["returns"] = {"mode": rm.mode, "range_resolution_m": rm.range_resolution_m}
    if sensor.pattern_type != "rotating":  # the default pattern's section is not written (its files' bytes)
        out["pattern"] = sensor.pattern.section.model_dump()
    return out


def with_overrides(sensor: Sensor, beam: dict[str, Any] | None = None, return_model: dict[str, Any] | None = None,
                   **device: Any) -> Sensor:
    """A copy of ``sensor`` with fields replaced in code units (radians, seconds, metres), checked
    by the sensor file's schema: the device's and the pattern's fields by name (``columns=512``,
    ``start_azimuth_rad=0.0``: ``Sensor.pattern``'s, ``replaced``), the beam's and the return model's as mappings of their fields
    (``beam={"model": "thin"}``, ``return_model={"mode": "dual", "drop_prob": 0.0}``). Replaced
    values are kept exactly as given, the others exactly as they were. Raises SimlidarError
    naming the field (its sensor-file key) when a value is invalid."""
    where = f"sensor '{sensor.name}' overrides"
    for given, known, what in ((device, _DEVICE, "a device field"), (beam or {}, ("model", *BeamModel.__dataclass_fields__), "beam."),
                               (return_model or {}, ReturnModel.__dataclass_fields__, "return_model.")):  # fmt: skip
        unknown = sorted(set(given) - set(known))
        if unknown:
            raise fail(where, unknown[0], f"unknown field; expected {what if what.endswith('field') else what + '*'} "
                                          f"among {sorted(known)}")  # fmt: skip
    changed = replaced(sensor, **{k: v for k, v in device.items() if k not in _CONVERTED})
    mapping = sensor_mapping(changed)
    for field, value in device.items():
        if field in _CONVERTED:
            key, factor = _CONVERTED[field]
            try:
                mapping[key] = (np.asarray(value, dtype=np.float64) / factor).tolist()
            except (TypeError, ValueError):
                raise fail(where, key, f"expected numbers, got {value!r}") from None
    b = dict(beam or {})
    if "divergence_rad" in b:
        b["divergence_mrad"] = [float(v) * 1e3 for v in b.pop("divergence_rad")]
    mapping["beam"] = {**mapping["beam"], **b}
    r = dict(return_model or {})
    mapping["returns"] = {**mapping["returns"], **{k: r.pop(k) for k in ("mode", "range_resolution_m") if k in r}}
    mapping.update(r)
    built = _from_file(validate(SensorFile, mapping, where), sensor.source)
    # what went through a unit conversion keeps its exact bits: the caller's value, else the sensor's
    exact = {f: np.array(device[f], dtype=np.float64) if f in device else getattr(sensor, f) for f in _CONVERTED}
    for f, v in exact.items():
        if isinstance(v, np.ndarray):
            if v.ndim:
                v.setflags(write=False)
            else:
                exact[f] = float(v)
    div = tuple(float(x) for x in (beam or {}).get("divergence_rad", sensor.beam.divergence_rad))
    return replaced(built, **exact, beam=dataclasses.replace(built.beam, divergence_rad=div))


def replaced(sensor: Sensor, **fields: Any) -> Sensor:
    """``dataclasses.replace`` of a sensor by field, the pattern's (``columns``, ``rate_hz``,
    ``direction``, ``start_azimuth_rad``, ``firing_offset_s``: ``Firing``) included; unchecked
    (``with_overrides`` checks)."""
    firing = {k: fields.pop(k) for k in FIRING_FIELDS if k in fields}
    if firing:
        fields["pattern"] = dataclasses.replace(fields.get("pattern", sensor.pattern), **firing)
    return dataclasses.replace(sensor, **fields)


def load_sensor(name_or_path: str | os.PathLike, yaml_overrides: dict[str, Any] | None = None, **overrides: Any) -> Sensor:
    """A preset by name (see ``list_presets``) or a user YAML file, validated.

    ``yaml_overrides`` replace fields in YAML keys and units (degrees, microseconds) before
    validation, as a generation config's ``sensors: [{preset: ..., columns: 1024}]`` does;
    ``overrides`` are ``with_overrides``'s, in code units (radians, seconds), e.g. ``columns=512``
    or ``beam={"model": "thin"}``.
    """
    f = sensor_file(name_or_path, yaml_overrides)
    sensor = _from_file(f, sensor_source(name_or_path)[1])
    return with_overrides(sensor, **overrides) if overrides else sensor


def _deg(a: np.ndarray | float) -> Any:
    d = np.round(np.degrees(a), 10)
    return [float(v) for v in d] if np.ndim(d) else float(d)


def sensor_to_yaml(sensor: Sensor) -> str:
    """The resolved sensor as YAML, loadable by ``load_sensor``: ``sensor_mapping`` as a file
    records it (``exact=False``): a thin-ray single-return sensor, whatever its datasheet
    divergence, dumps without ``beam`` and ``returns`` (its files equal the thin-ray model's);
    ``pattern`` is written for a non-rotating pattern only."""
    return yaml.safe_dump(sensor_mapping(sensor, exact=False), sort_keys=False, default_flow_style=None, width=100)
