"""Bad configuration input of every kind (generation configs, sensor YAML, scene YAML): each is
refused by ``simlidar generate`` with exit 2 and one line naming the file and the field, before
anything is written; unknown keys get the nearest valid names. Each refusal names a field path
of its file's schema (walked from the schema models, ``schema_paths``), or an unknown key whose
suggestion is one, and every value field of the generation file, walked from its schema, refuses
a wrong value that way. Also: the schema and the docs stay in step, and ``simlidar config show /
schema`` work."""

from __future__ import annotations

import copy
import json
import re
import typing
from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel

from simlidar.cli import main
from simlidar.errors import SimlidarError
from simlidar.generate.config import load_generation_config
from simlidar.generate.schema import GenerationFile
from simlidar.scene.schema import SceneFile
from simlidar.sensor.schema import SensorFile

BASE = {
    "name": "t", "duration_s": 0.2, "sensors": [{"preset": "vlp-16"}], "scenes": ["open-field"],
    "motions": ["walking"], "placements": [{"type": "standing", "distance": 14.0}], "simulation": {"store": "people"},
}
GOOD_SENSOR = {"elevation_deg": [-10.0, 0.0, 10.0], "columns": 512, "rate_hz": 10.0, "max_range_m": 100.0}
GOOD_SCENE = {"name": "s", "objects": [{"type": "ground", "size": [100.0, 100.0]}]}
NAN, INF = float("nan"), float("inf")


def _set(path: str, value):
    """A patch setting a dotted path (list indices as numbers) of the config."""
    def patch(cfg: dict) -> None:
        keys = [int(k) if k.isdigit() else k for k in path.split(".")]
        node = cfg
        for k in keys[:-1]:
            node = node.setdefault(k, {}) if isinstance(k, str) else node[k]
        node[keys[-1]] = value
    return patch


def _drop(path: str):
    def patch(cfg: dict) -> None:
        keys = path.split(".")
        node = cfg
        for k in keys[:-1]:
            node = node[int(k) if k.isdigit() else k]
        del node[keys[-1]]
    return patch


# (patch of BASE, field the message must name, text the message must hold)
GENERATION = {
    "typo at the top": (_set("duraton_s", 1.0), "duraton_s", "did you mean duration_s"),
    "typo in simulation": (_set("simulation.block_colums", 8), "simulation.block_colums", "did you mean block_columns"),
    "typo in bodies": (_set("bodies.cont", 2), "bodies.cont", "did you mean count"),
    "typo in export": (_set("export.test_fractio", 0.5), "export.test_fractio", "did you mean test_fraction"),
    "typo in a placement": (_set("placements.0.distnce", 3.0), "placements[0].distnce", "did you mean distance"),
    "typo in a motion": (_set("motions", [{"name": "walking", "sped": 1.2}]), "motions[0].sped", "did you mean speed"),
    "typo in a sensor override": (_set("sensors", [{"preset": "vlp-16", "colums": 512}]), "sensors[0].colums", "did you mean columns"),
    "truthy string for noise": (_set("simulation.noise", "no"), "simulation.noise", "boolean"),
    "truthy string for store_vertices": (_set("simulation.store_vertices", "yes"), "simulation.store_vertices", "boolean"),
    "number for a boolean": (_set("export.lidarcap", 1), "export.lidarcap", "boolean"),
    "fractional block_columns": (_set("simulation.block_columns", 2.5), "simulation.block_columns", "integer"),
    "fractional seed": (_set("seed", 1.5), "seed", "integer"),
    "fractional repeats": (_set("repeats", 2.5), "repeats", "integer"),
    "string for a number": (_set("duration_s", "ten"), "duration_s", "number"),
    "string count": (_set("bodies.count", "2"), "bodies.count", "integer"),
    "nan duration": (_set("duration_s", NAN), "duration_s", "finite"),
    "inf distance": (_set("placements.0.distance", INF), "placements[0].distance", "finite"),
    "nan reflectivity": (_set("simulation.reflectivity", [NAN, 0.5]), "simulation.reflectivity[0]", "finite"),
    "nan speed": (_set("motions", [{"name": "walking", "speed": NAN}]), "motions[0].speed", "finite"),
    "negative duration": (_set("duration_s", -1.0), "duration_s", "greater than"),
    "zero people": (_set("people_per_scene", 0), "people_per_scene", "greater than"),
    "too many people": (_set("people_per_scene", 99), "people_per_scene", "less than"),
    "negative seed": (_set("seed", -3), "seed", "greater than"),
    "test fraction above one": (_set("export.test_fraction", 1.5), "export.test_fraction", "less than"),
    "zero min_points": (_set("export.min_points", 0), "export.min_points", "greater than"),
    "sigma too large": (_set("bodies.sigma", 50.0), "bodies.sigma", "less than"),
    "reflectivity above one": (_set("simulation.reflectivity", [0.3, 1.7]), "simulation.reflectivity[1]", "less than"),
    "one-element reflectivity": (_set("simulation.reflectivity", [0.7]), "simulation.reflectivity", "at least 2"),
    "reversed reflectivity band": (_set("simulation.reflectivity", [0.7, 0.3]), "simulation.reflectivity", "min <= max"),
    "reversed distance band": (_set("placements.0.distance", [20.0, 12.0]), "placements[0].distance", "min <= max"),
    "empty sensors": (_set("sensors", []), "sensors", "at least 1"),
    "empty motions": (_set("motions", []), "motions", "at least 1"),
    "empty scenes": (_set("scenes", []), "scenes", "at least 1"),
    "empty placements": (_set("placements", []), "placements", "at least 1"),
    "unknown backend": (_set("simulation.backend", "embre"), "simulation.backend", "'embree'"),
    "unknown store": (_set("simulation.store", "persons"), "simulation.store", "'people'"),
    "unknown scope": (_set("simulation.scope", "some"), "simulation.scope", "'people'"),
    "unknown full_joints": (_set("export.full_joints", "smpl"), "export.full_joints", "'official'"),
    "unknown placement type": (_set("placements.0.type", "lin"), "placements[0].type", "one of standing, line, circle, random_walk"),
    "placement without type": (_drop("placements.0.type"), "placements[0].type", "required"),
    "line without to": (_set("placements", [{"type": "line", "from": 12.0}]), "placements[0].to", "required"),
    "line from equals to": (_set("placements", [{"type": "line", "from": 12.0, "to": 12.0}]), "placements[0].to", "different"),
    "random walk min above max": (_set("placements", [{"type": "random_walk", "min": 20.0, "max": 12.0}]), "placements[0].max", "more than min"),
    "distance beyond the range": (_set("placements.0.distance", 500.0), "placements[0].distance", "max range"),
    "motion with name and file": (_set("motions", [{"name": "walking", "file": "x.npz"}]), "motions[0].name", "exactly one"),
    "motion not a mapping": (_set("motions", [3]), "motions[0]", "mapping"),
    "unknown action": (_set("motions", ["moonwalking"]), "motions[0].name", "library action"),
    "missing motion file": (_set("motions", [{"file": "nowhere.npz"}]), "motions[0].file", "no file"),
    "unknown preset": (_set("sensors", ["os9-999"]), "sensors[0]", "unknown preset"),
    "missing sensor file": (_set("sensors", ["no/such/sensor.yaml"]), "sensors[0]", "no such sensor file"),
    "sensor override out of range": (_set("sensors", [{"preset": "vlp-16", "columns": 0}]), "sensors[0].columns", "greater than"),
    "sensor override in radians": (_set("sensors", [{"preset": "vlp-16", "start_azimuth_rad": 3.1}]), "sensors[0].start_azimuth_rad", "did you mean start_azimuth_deg"),
    "sensor override of subrays off the pattern": (_set("sensors", [{"preset": "vlp-16", "beam": {"subrays": 6}}]), "sensors[0].beam.subrays", "19, 37 or 61"),
    "sensor override of an unknown return mode": (_set("sensors", [{"preset": "vlp-16", "returns": {"mode": "first"}}]), "sensors[0].returns.mode", "'dual'"),
    "unknown scene": (_set("scenes", ["moon"]), "scenes[0]", "unknown scene"),
    "missing body model": (_set("bodies.model", "no/such/smpl.pkl"), "bodies.model", "no/such/smpl.pkl"),
    "betas not lists": (_set("bodies.betas", [0.1, 0.2]), "bodies.betas[0]", "list"),
    "unknown outfit": (_set("bodies.clothing", ["coat", "tshirt_jean"]), "bodies.clothing[1]", "(nearest: tshirt_jeans)"),
    "clothing neither none nor a list": (_set("bodies.clothing", "nothing"), "bodies.clothing", "'none' or a list of outfits"),
    "empty clothing list": (_set("bodies.clothing", []), "bodies.clothing", "at least 1"),
    "clothing entry not a name": (_set("bodies.clothing", [3]), "bodies.clothing[0]", "string"),
    "clothing as a mapping": (_set("bodies.clothing", {"coat": 1}), "bodies.clothing", "valid list"),
    "carried probability above 1": (_set("bodies.carried", {"probability": 1.5}), "bodies.carried.probability", "less than or equal to 1"),
    "carried probability missing": (_set("bodies.carried", {"items": ["backpack"]}), "bodies.carried.probability", "required"),
    "unknown carried item": (_set("bodies.carried", {"probability": 0.5, "items": ["suitcase"]}), "bodies.carried.items[0]",
                             "'backpack' or 'shoulder_bag'"),
    "typo in clothing": (_set("bodies.clothin", "none"), "bodies.clothin", "did you mean clothing"),
    "unknown population": (_set("bodies.population", "tall"), "bodies.population", "'realistic', 'paper' or 'mean'"),
    "population not a name": (_set("bodies.population", 3), "bodies.population", "'realistic'"),
    "realistic crop without the scene's points": (_set("export.crop", "realistic"), "export", "simulation.store must be 'all'"),
    "unknown crop": (_set("export.crop", "tight"), "export.crop", "'realistic'"),
    "top level not a mapping": (lambda cfg: cfg.clear() or cfg.update({"__list__": True}), None, "mapping"),
}

SENSOR = {  # a sensor file of ours, referenced by the generation config
    "typo": ({"rate_hzz": 10.0}, "rate_hzz", "did you mean rate_hz"),
    "mount in the sensor": ({"mount": {"z_m": 5.0}}, "mount", "scene's sensor.mount"),
    "text columns": ({"columns": "many"}, "columns", "integer"),
    "nan elevation": ({"elevation_deg": [NAN, 0.0, 10.0]}, "elevation_deg[0]", "finite"),
    "elevation above 90": ({"elevation_deg": [-10.0, 0.0, 95.0]}, "elevation_deg[2]", "less than"),
    "per-laser list length": ({"azimuth_offset_deg": [0.0, 1.0]}, "azimuth_offset_deg", "3 values"),
    "firing past the column": ({"firing_offset_us": [0.0, 1.0, 500.0]}, "firing_offset_us", "column period"),
    "direction": ({"direction": "up"}, "direction", "'cw'"),
    "max below min": ({"min_range_m": 200.0}, "max_range_m", "more than min_range_m"),
    "drop probability above one": ({"drop_prob": 2.0}, "drop_prob", "less than"),
    "subrays off the pattern": ({"beam": {"divergence_mrad": [3.0, 1.5], "subrays": 5}}, "beam.subrays", "1, 7, 19, 37 or 61"),
    "subrays without a divergence": ({"beam": {"subrays": 7}}, "beam.divergence_mrad", "divergence above 0"),
    "negative divergence": ({"beam": {"divergence_mrad": [-1.0, 1.5]}}, "beam.divergence_mrad[0]", "greater than or equal"),
    "one divergence value": ({"beam": {"divergence_mrad": [3.0]}}, "beam.divergence_mrad", "at least 2"),
    "text subrays": ({"beam": {"divergence_mrad": [3.0, 3.0], "subrays": "7"}}, "beam.subrays", "found '7'"),
    "typo in beam": ({"beam": {"subray": 7}}, "beam.subray", "did you mean subrays"),
    "beam not a mapping": ({"beam": 7}, "beam", "mapping"),
    "unknown return mode": ({"returns": {"mode": "first"}}, "returns.mode", "'strongest'"),
    "zero range resolution": ({"returns": {"range_resolution_m": 0.0}}, "returns.range_resolution_m", "greater than"),
    "nan range resolution": ({"returns": {"range_resolution_m": NAN}}, "returns.range_resolution_m", "finite"),
}

SCENE = {
    "typo in an object": ({"objects": [{"type": "ground", "sise": [1.0, 1.0]}]}, "objects[0].sise", "did you mean size"),
    "unknown object type": ({"objects": [{"type": "pyramid"}]}, "objects[0].type", "'ground'"),
    "unknown class": ({"objects": [{"type": "ground", "class": "lava"}]}, "objects[0].class", "one of"),
    "negative size": ({"objects": [{"type": "box", "size": [1.0, -1.0, 1.0], "center": [0.0, 0.0, 0.0]}]}, "objects[0].size[1]", "greater than"),
    "box without center": ({"objects": [{"type": "box", "size": [1.0, 1.0, 1.0]}]}, "objects[0].center", "required"),
    "mount pitch in range": ({"sensor": {"mount": {"pitch_deg": 120.0}}}, "sensor.mount.pitch_deg", "less than"),
    "mount typo": ({"sensor": {"mount": {"pitch": 12.0}}}, "sensor.mount.pitch", "did you mean pitch_deg"),
    "empty objects": ({"objects": []}, "objects", "at least 1"),
    "reflectivity as text": ({"objects": [{"type": "ground", "reflectivity": "dark"}]}, "objects[0].reflectivity", "number"),
    "missing mesh file": ({"objects": [{"type": "mesh", "file": "nowhere.obj"}]}, "objects[0].file", "no file"),
}


def _models_in(annotation) -> list[type[BaseModel]]:
    """The schema models a field's annotation can hold: through unions, lists, ``Annotated`` and a
    registry field's sections (its validator's declared input type)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found = []
    for meta in getattr(annotation, "__metadata__", ()):
        if getattr(meta, "json_schema_input_type", None) is not None:
            found += _models_in(meta.json_schema_input_type)
    for arg in typing.get_args(annotation):
        found += _models_in(arg)
    return found


def _holds_list(annotation) -> bool:
    if typing.get_origin(annotation) is list:
        return True
    if typing.get_origin(annotation) in (typing.Union, typing.Annotated) or type(annotation).__name__ == "UnionType":
        return any(_holds_list(a) for a in typing.get_args(annotation))
    return False


def schema_paths(model: type[BaseModel], prefix: str = "", depth: int = 0) -> set[str]:
    """Every field path of a schema as its errors spell it (``a.b``, a list's items ``a[]``), the
    keys it names as moved elsewhere included."""
    paths = {prefix + key for key in getattr(model, "moved", {})}
    for name, info in model.model_fields.items():
        key = prefix + (info.alias or name)
        is_list = _holds_list(info.annotation)
        paths |= {key, key + "[]"} if is_list else {key}
        for sub in _models_in(info.annotation) if depth < 6 else ():
            paths |= schema_paths(sub, key + ("[]" if is_list else "") + ".", depth + 1)
    return paths


GENERATION_PATHS, SENSOR_PATHS, SCENE_PATHS = schema_paths(GenerationFile), schema_paths(SensorFile), schema_paths(SceneFile)


def _names_a_schema_field(path: str, message: str, paths: set[str]) -> bool:
    """A field path of the schema, or an unknown key under one whose suggestion is one."""
    norm = re.sub(r"\[\d+\]", "[]", path)
    if norm in paths:
        return True
    parent = norm.rsplit(".", 1)[0] + "." if "." in norm else ""
    suggestion = re.search(r"did you mean ([A-Za-z_0-9]+)", message)
    return (parent == "" or parent[:-1] in paths) and suggestion is not None and parent + suggestion.group(1) in paths


def _refused(tmp_path: Path, config: dict | str, field: str | None, text: str, capsys, named: Path,
             paths: set[str] | None = None) -> None:
    cfg_path = tmp_path / "bad.yaml"
    cfg_path.write_text(config if isinstance(config, str) else yaml.safe_dump(config))
    out = tmp_path / "out"
    assert main(["generate", str(cfg_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(named) in err, err
    if field is not None:
        assert f": {field}:" in err, err
    assert text in err, err
    assert not out.exists()  # nothing written on failure
    if paths is not None and field is not None:  # the line names a real field of the file's schema
        named_path, message = err.strip().split(f"{named}: ", 1)[1].split(": ", 1)
        assert _names_a_schema_field(named_path, message, paths), err


@pytest.mark.parametrize("case", sorted(GENERATION))
def test_bad_generation_config(tmp_path, capsys, case):
    patch, field, text = GENERATION[case]
    cfg = copy.deepcopy(BASE)
    patch(cfg)
    body = "- a\n- list\n" if cfg.get("__list__") else cfg
    _refused(tmp_path, body, field, text, capsys, tmp_path / "bad.yaml", GENERATION_PATHS)


@pytest.mark.parametrize("case", sorted(SENSOR))
def test_bad_sensor_file(tmp_path, capsys, case):
    bad, field, text = SENSOR[case]
    sensor = tmp_path / "mine.yaml"
    sensor.write_text(yaml.safe_dump({**GOOD_SENSOR, **bad}))
    _refused(tmp_path, {**BASE, "sensors": [str(sensor)]}, field, text, capsys, sensor, SENSOR_PATHS)
    assert main(["sensors", str(sensor)]) == 2  # the same line from the sensors command
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("case", sorted(SCENE))
def test_bad_scene_file(tmp_path, capsys, case):
    bad, field, text = SCENE[case]
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({**GOOD_SCENE, **bad}))
    _refused(tmp_path, {**BASE, "scenes": [str(scene)]}, field, text, capsys, scene, SCENE_PATHS)


_LISTS = ("sensors", "scenes", "motions", "placements")
SCALAR_LEAVES = sorted(p for p in GENERATION_PATHS if "[]" not in p and not p.startswith(_LISTS)
                       and not any(q.startswith(p + ".") for q in GENERATION_PATHS))


@pytest.mark.parametrize("path", SCALAR_LEAVES)
def test_every_field_of_the_generation_schema_refuses_a_mapping_in_one_line_naming_it(path):
    """Walked from the schema, not listed: a mapping where a field of the generation file holds a
    value is refused with one line, the file then that field's path."""
    cfg = copy.deepcopy(BASE)
    _set(path, {"not": "a value"})(cfg)
    with pytest.raises(SimlidarError) as refused:
        load_generation_config(cfg, "bad.yaml")
    line = str(refused.value)
    assert "\n" not in line and line.startswith(f"bad.yaml: {path}"), line
    named = line[len("bad.yaml: "):].split(": ", 1)[0]
    assert _names_a_schema_field(named, line, GENERATION_PATHS), line


def test_the_schema_walk_sees_the_sections():
    """The walk behind the property tests reaches the nested sections and the registry kinds."""
    for path in ("simulation.block_columns", "bodies.carried.probability", "placements[].distance", "sensors[].columns",
                 "export.test_fraction"):
        assert path in GENERATION_PATHS, path
    assert {"beam.subrays", "returns.mode", "elevation_deg[]"} <= SENSOR_PATHS
    assert {"objects[].size", "sensor.mount.pitch_deg"} <= SCENE_PATHS


def test_malformed_yaml_names_the_line(tmp_path, capsys):
    _refused(tmp_path, "name: t\nsensors: [vlp-16\nscenes: [patio]\n", "line 3", "malformed YAML", capsys, tmp_path / "bad.yaml")


def test_good_sensor_and_scene_files_pass(tmp_path):
    from simlidar.generate.config import load_generation_config

    sensor, scene = tmp_path / "mine.yaml", tmp_path / "scene.yaml"
    sensor.write_text(yaml.safe_dump(GOOD_SENSOR))
    scene.write_text(yaml.safe_dump(GOOD_SCENE))
    cfg = load_generation_config({**BASE, "sensors": [str(sensor)], "scenes": [str(scene)]})
    spec = cfg.shards[0]
    assert spec.sensor.num_beams == 3 and spec.scene.name == "s" and spec.simulation.store == "people"


def test_sensor_overrides_are_in_degrees(tmp_path):
    from simlidar.generate.config import load_generation_config

    cfg = load_generation_config({**BASE, "sensors": [{"preset": "vlp-16", "start_azimuth_deg": 90.0, "columns": 512}]})
    s = cfg.shards[0].sensor
    assert s.columns == 512 and abs(s.start_azimuth_rad - 1.5707963) < 1e-6


def test_config_show_fills_every_default_and_schema_covers_the_example(tmp_path, capsys):
    example = Path(__file__).parents[1] / "configs" / "example.yaml"
    assert main(["config", "show", str(example)]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["simulation"]["block_columns"] == 1 and shown["export"]["full_joints"] == "official"
    assert main(["config", "schema", "--out", str(tmp_path / "gen.json")]) == 0
    schema = json.loads((tmp_path / "gen.json").read_text())
    assert set(yaml.safe_load(example.read_text())) <= set(schema["properties"])


def test_docs_and_example_name_every_field():
    """Every field of the generation schema appears in configs/example.yaml and docs/GENERATE.md;
    every sensor field in docs/SENSORS.md and every scene field in docs/SCENES.md."""
    from simlidar.generate.schema import GenerationFile
    from simlidar.scene.schema import Box, Cylinder, Ground, MeshObject, Mount, PeopleBand, Wall
    from simlidar.sensor.schema import BeamSection, ReturnsSection, SensorFile

    root = Path(__file__).parents[1]
    example = (root / "configs" / "example.yaml").read_text()
    generate_doc = (root / "docs" / "GENERATE.md").read_text()

    def names(model) -> set[str]:
        return {f.alias or n for n, f in model.model_fields.items()}

    sections = [GenerationFile] + [GenerationFile.model_fields[k].annotation for k in ("bodies", "simulation", "export")]
    for model in sections:
        for name in names(model):
            assert f"{name}:" in example, f"configs/example.yaml lacks {model.__name__}.{name}"
            assert f"`{name}`" in generate_doc, f"docs/GENERATE.md lacks {model.__name__}.{name}"
    sensors_doc = (root / "docs" / "SENSORS.md").read_text()
    for model in (SensorFile, BeamSection, ReturnsSection):
        for name in names(model):
            assert f"`{name}`" in sensors_doc, f"docs/SENSORS.md lacks {model.__name__}.{name}"
    scenes_doc = (root / "docs" / "SCENES.md").read_text()
    for model in (Ground, Box, Wall, Cylinder, MeshObject, Mount, PeopleBand):
        for name in names(model):
            assert f"`{name}`" in scenes_doc, f"docs/SCENES.md lacks {model.__name__}.{name}"
