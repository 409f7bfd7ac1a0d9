"""Sensor YAML: presets, user files, validation and the resolved dump.

YAML uses degrees and microseconds (what people read in datasheets); ``Sensor`` uses radians and
seconds. The conversion happens here, once. Every user mistake raises SimlidarError naming the
file and the field.
"""

from __future__ import annotations

import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from simlidar.errors import SimlidarError, fail
from simlidar.sensor.model import Sensor

# code field -> (YAML key, factor YAML value x factor = code value); other fields keep their name and unit
_ARRAY_KEYS = {
    "elevation_rad": ("elevation_deg", math.pi / 180.0),
    "azimuth_offset_rad": ("azimuth_offset_deg", math.pi / 180.0),
    "firing_offset_s": ("firing_offset_us", 1e-6),
}
_SCALAR_KEYS = {"start_azimuth_rad": ("start_azimuth_deg", math.pi / 180.0)}
_MOUNT_KEYS = ("x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg")
_MODEL_KEYS = (
    "min_range_m", "max_range_m", "noise_sigma_a_m", "noise_sigma_b", "drop_prob", "weak_drop_intensity",
    "weak_drop_softness", "intensity_ref_range_m", "intensity_falloff_exp",
)
YAML_KEYS = (
    "name", "source", "elevation_deg", "azimuth_offset_deg", "firing_offset_us", "beam_origin_offset_m", "columns",
    "rate_hz", "direction", "start_azimuth_deg", "min_range_m", "max_range_m", "noise_sigma_a_m", "noise_sigma_b",
    "drop_prob", "weak_drop_intensity", "weak_drop_softness", "intensity_ref_range_m", "intensity_falloff_exp",
    "mount",
)
# defaults for a user file written from scratch (a preset, or ``base:``, gives all of them)
_DEFAULTS = {
    "beam_origin_offset_m": 0.0, "direction": "cw", "start_azimuth_deg": 180.0, "min_range_m": 0.0,
    "noise_sigma_a_m": 0.0, "noise_sigma_b": 0.0, "drop_prob": 0.0, "weak_drop_intensity": 0.0,
    "weak_drop_softness": 0.25, "intensity_ref_range_m": 10.0, "intensity_falloff_exp": 2.0,
}
_REQUIRED = ("elevation_deg", "columns", "rate_hz", "max_range_m")
_PRESET_DIR = resources.files("simlidar.sensor") / "presets"


def list_presets() -> list[str]:
    """Names of the shipped presets, sorted."""
    return sorted(p.name[: -len(".yaml")] for p in _PRESET_DIR.iterdir() if p.name.endswith(".yaml"))


def _is_path(name: str) -> bool:
    return name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name or Path(name).is_file()


def _read_yaml(path: Path, source: str) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise fail(source, None, "no such sensor file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise fail(source, None, f"cannot read sensor file ({e.__class__.__name__})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise fail(source, None, f"malformed YAML{where}: expected a mapping of sensor fields") from None
    if not isinstance(data, dict):
        raise fail(source, None, "expected a YAML mapping of sensor fields at the top level")
    return data


def _raw(name_or_path: str | os.PathLike, depth: int = 0) -> tuple[dict[str, Any], str]:
    """The YAML mapping of a preset or file, with ``base:`` resolved; returns (mapping, source)."""
    text = os.fspath(name_or_path)
    if _is_path(text):
        path = Path(text)
        source = str(path)
    else:
        if text not in list_presets():
            raise fail(f"sensor '{text}'", None, f"unknown preset; expected one of {', '.join(list_presets())} or a path to a .yaml file")
        path = Path(str(_PRESET_DIR / f"{text}.yaml"))
        source = f"preset {text} ({path})"
    data = _read_yaml(path, source)
    unknown = sorted(set(data) - set(YAML_KEYS) - {"base"})
    if unknown:
        raise fail(source, unknown[0], f"unknown field; expected one of {', '.join(YAML_KEYS + ('base',))}")
    if "base" in data:
        base = data.pop("base")
        if not isinstance(base, str) or depth > 8:
            raise fail(source, "base", "expected a preset name or a path to a sensor YAML (no cycles)")
        if _is_path(base) and not Path(base).is_absolute():
            base = str(path.parent / base)
        merged, _ = _raw(base, depth + 1)
        merged.pop("name", None)
        merged.update(data)
        data = merged
    return data, source


def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(source, key, f"expected a number, got {value!r}")
    return float(value)


def _array(value: Any, source: str, key: str) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise fail(source, key, "expected a list of numbers (one per laser, in firing order)")
    return np.asarray(value, dtype=np.float64)


def _from_yaml(data: dict[str, Any], source: str, default_name: str) -> Sensor:
    """Convert a YAML mapping (degrees, microseconds) into a validated Sensor."""
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise fail(source, missing[0], "missing (required for a sensor without 'base')")
    data = {**_DEFAULTS, **data}
    values: dict[str, Any] = {"name": data.get("name", default_name), "source": data.get("source", source)}
    for field, (key, factor) in _ARRAY_KEYS.items():
        if key in data:
            values[field] = _array(data[key], source, key) * factor
    n = len(values["elevation_rad"])
    values.setdefault("azimuth_offset_rad", np.zeros(n))
    values.setdefault("firing_offset_s", np.zeros(n))
    for field, (key, factor) in _SCALAR_KEYS.items():
        values[field] = _number(data[key], source, key) * factor
    for key in ("beam_origin_offset_m", "rate_hz") + _MODEL_KEYS:
        values[key] = _number(data[key], source, key)
    columns = data["columns"]
    if isinstance(columns, bool) or not isinstance(columns, int):
        raise fail(source, "columns", f"expected a positive integer, got {columns!r}")
    values["columns"] = columns
    values["direction"] = data["direction"]
    mount = data.get("mount", {}) or {}
    if not isinstance(mount, dict) or set(mount) - set(_MOUNT_KEYS):
        raise fail(source, "mount", f"expected a mapping with keys {', '.join(_MOUNT_KEYS)}")
    m = [_number(mount.get(k, 0.0), source, f"mount.{k}") for k in _MOUNT_KEYS]
    values["mount"] = (m[0], m[1], m[2], math.radians(m[3]), math.radians(m[4]), math.radians(m[5]))
    return build_sensor(values, source, yaml_names=True)


def build_sensor(values: dict[str, Any], source: str, yaml_names: bool = False) -> Sensor:
    """Validate every field (code units) and build a Sensor; errors name ``source`` and the field."""
    names = {f: k for f, (k, _) in {**_ARRAY_KEYS, **_SCALAR_KEYS}.items()} if yaml_names else {}

    def bad(field: str, expected: str) -> SimlidarError:
        return fail(source, names.get(field, field), expected)

    def scalar(field: str, lo: float, hi: float = math.inf, lo_open: bool = False) -> float:
        v = values[field]
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise bad(field, f"expected a number, got {v!r}") from None
        if not math.isfinite(v) or v < lo or (lo_open and v == lo) or v > hi:
            interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi == math.inf else ']'}"
            raise bad(field, f"expected a finite number in {interval}, got {v!r}")
        return v

    name = values.get("name")
    if not isinstance(name, str) or not name:
        raise bad("name", "expected a non-empty string")
    arrays = {}
    for field in _ARRAY_KEYS:
        try:
            a = np.array(values[field], dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise bad(field, "expected a list of numbers") from None
        if not np.all(np.isfinite(a)):
            raise bad(field, "expected finite numbers")
        a.setflags(write=False)
        arrays[field] = a
    n = arrays["elevation_rad"].shape[0]
    if n == 0:
        raise bad("elevation_rad", "expected at least one beam (got zero)")
    for field in ("azimuth_offset_rad", "firing_offset_s"):
        if arrays[field].shape[0] != n:
            raise bad(field, f"expected {n} values (one per beam, like the elevation table), got {arrays[field].shape[0]}")
    if np.any(np.abs(arrays["elevation_rad"]) > math.pi / 2):
        raise bad("elevation_rad", "expected elevations within [-90, 90] deg")
    if np.any(np.abs(arrays["azimuth_offset_rad"]) >= math.pi):
        raise bad("azimuth_offset_rad", "expected azimuth offsets within (-180, 180) deg")
    columns = values["columns"]
    if isinstance(columns, bool) or not isinstance(columns, (int, np.integer)) or columns < 1:
        raise bad("columns", f"expected a positive integer, got {columns!r}")
    rate = scalar("rate_hz", 0.0, lo_open=True)
    period = 1.0 / (rate * int(columns))
    off = arrays["firing_offset_s"]
    if np.any(off < 0) or np.any(off >= period):
        raise bad("firing_offset_s", f"expected offsets in [0, column period = {period * 1e6:.4g} us)")
    if values["direction"] not in ("cw", "ccw"):
        raise bad("direction", f"expected 'cw' or 'ccw', got {values['direction']!r}")
    min_r = scalar("min_range_m", 0.0)
    max_r = scalar("max_range_m", 0.0, lo_open=True)
    if max_r <= min_r:
        raise bad("max_range_m", f"expected max_range_m > min_range_m ({min_r})")
    try:
        mount = tuple(float(v) for v in np.asarray(values["mount"], dtype=np.float64).reshape(6))
    except (TypeError, ValueError):
        raise bad("mount", "expected (x, y, z, roll, pitch, yaw)") from None
    if not all(math.isfinite(v) for v in mount):
        raise bad("mount", "expected finite numbers")
    return Sensor(
        name=name,
        elevation_rad=arrays["elevation_rad"],
        azimuth_offset_rad=arrays["azimuth_offset_rad"],
        beam_origin_offset_m=scalar("beam_origin_offset_m", 0.0, 1.0),
        columns=int(columns),
        rate_hz=rate,
        direction=values["direction"],
        firing_offset_s=off,
        min_range_m=min_r,
        max_range_m=max_r,
        noise_sigma_a_m=scalar("noise_sigma_a_m", 0.0),
        noise_sigma_b=scalar("noise_sigma_b", 0.0),
        drop_prob=scalar("drop_prob", 0.0, 1.0),
        weak_drop_intensity=scalar("weak_drop_intensity", 0.0),
        weak_drop_softness=scalar("weak_drop_softness", 0.0),
        intensity_ref_range_m=scalar("intensity_ref_range_m", 0.0, lo_open=True),
        intensity_falloff_exp=scalar("intensity_falloff_exp", 0.0),
        mount=mount,  # type: ignore[arg-type]
        source=str(values.get("source", source)),
        start_azimuth_rad=scalar("start_azimuth_rad", -math.inf),
    )


def load_sensor(name_or_path: str | os.PathLike, **overrides: Any) -> Sensor:
    """A preset by name (see ``list_presets``) or a user YAML file, validated.

    ``overrides`` replace fields in code units (radians, seconds), e.g. ``columns=512``.
    """
    data, source = _raw(name_or_path)
    default_name = Path(os.fspath(name_or_path)).stem
    sensor = _from_yaml(data, source, default_name)
    return sensor.with_overrides(**overrides) if overrides else sensor


def _deg(a: np.ndarray | float) -> Any:
    d = np.round(np.degrees(a), 10)
    return [float(v) for v in d] if np.ndim(d) else float(d)


def sensor_to_yaml(sensor: Sensor) -> str:
    """The resolved sensor as YAML (degrees to 1e-10, microseconds to 1e-6), loadable by ``load_sensor``."""
    x, y, z, roll, pitch, yaw = sensor.mount
    body = {
        "name": sensor.name,
        "source": sensor.source,
        "elevation_deg": _deg(sensor.elevation_rad),
        "azimuth_offset_deg": _deg(sensor.azimuth_offset_rad),
        "firing_offset_us": [round(float(v) * 1e6, 6) for v in sensor.firing_offset_s],
        "beam_origin_offset_m": sensor.beam_origin_offset_m,
        "columns": sensor.columns,
        "rate_hz": sensor.rate_hz,
        "direction": sensor.direction,
        "start_azimuth_deg": _deg(sensor.start_azimuth_rad),
        **{k: getattr(sensor, k) for k in _MODEL_KEYS},
        "mount": dict(zip(_MOUNT_KEYS, [x, y, z, _deg(roll), _deg(pitch), _deg(yaw)])),
    }
    return yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)
