"""``simlidar config show CONFIG`` / ``simlidar config schema``: the resolved config and JSON Schema."""

from __future__ import annotations

import argparse
import json

from simlidar.atomic import write_text_atomic

KINDS = ("generation", "sensor", "scene")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print a config resolved (defaults filled), or write the JSON Schema of a config kind")
    cs = p.add_subparsers(dest="config_command", required=True)
    show = cs.add_parser("show", help="validate a generation config and print it with every default filled (YAML)")
    show.add_argument("config", help="generation config YAML")
    show.add_argument("--shards", action="store_true", help="also list the shards it expands into")
    show.set_defaults(func=run_show)
    schema = cs.add_parser("schema", help="JSON Schema of a config kind, for editors (yaml-language-server)")
    schema.add_argument("kind", nargs="?", default="generation", choices=KINDS)
    schema.add_argument("--out", help="write to this file (default: stdout)")
    schema.set_defaults(func=run_schema)


def run_show(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    import yaml

    from simlidar.generate.config import load_generation_config

    cfg = load_generation_config(args.config)  # every check, including the world's (sensors, scenes, paths)
    print(f"# {cfg.source}: {len(cfg.shards)} shard(s), config {cfg.config_hash}")
    print(yaml.safe_dump(cfg.model.resolved(), sort_keys=False, default_flow_style=None, width=100), end="")
    if args.shards:
        for spec in cfg.shards:
            print(f"# {spec.name}")
    return 0


def schema_of(kind: str) -> dict:
    """JSON Schema (draft 2020-12) of a config kind, as the YAML files are written (aliases)."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.generate.schema import GenerationFile
    from simlidar.scene.schema import SceneFile
    from simlidar.sensor.schema import SensorFile

    model = {"generation": GenerationFile, "sensor": SensorFile, "scene": SceneFile}[kind]
    out = model.model_json_schema(by_alias=True)
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return out


def run_schema(args: argparse.Namespace) -> int:
    text = json.dumps(schema_of(args.kind), indent=1, sort_keys=True) + "\n"
    if args.out:
        write_text_atomic(args.out, text)
        print(f"wrote {args.out}")
    else:
        print(text, end="")
    return 0
