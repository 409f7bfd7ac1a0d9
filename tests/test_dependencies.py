"""Imports go one way: lidarcap depends on simlidar, never the reverse (docs/ARCHITECTURE.md, Who calls what).

A clean interpreter imports every module of the simlidar package and then checks that no
``lidarcap`` module was loaded along the way.
"""

import json
import subprocess
import sys

SCRIPT = r"""
import importlib, json, pkgutil, sys
import simlidar
failed = {}
names = [m.name for m in pkgutil.walk_packages(simlidar.__path__, "simlidar.") if not m.name.endswith(".__main__")]
for name in names:
    try:
        importlib.import_module(name)
    except ImportError as e:  # an optional extra that is not installed (e.g. anny for body build)
        failed[name] = repr(e)
leaked = sorted(m for m in sys.modules if m == "lidarcap" or m.startswith("lidarcap."))
print(json.dumps({"modules": names, "failed": failed, "leaked": leaked}))
"""


def test_simlidar_never_imports_lidarcap():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True, timeout=600)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(report["modules"]) > 50  # the walk really found the package
    assert report["leaked"] == [], f"simlidar imported {report['leaked']}"
    # optional extras only: any other import failure is a bug, not a missing dependency
    assert all("lidarcap" not in err for err in report["failed"].values()), report["failed"]
    assert len(report["failed"]) <= 2, report["failed"]


def test_no_lidarcap_import_anywhere_in_simlidar():
    """Also the lazy ones: no ``import lidarcap...`` statement in any simlidar source file, inside
    functions included (``simlidar.formats.lidarcap`` is simlidar's own writer and is fine)."""
    import ast
    from pathlib import Path

    import simlidar

    root = Path(simlidar.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            offenders += [f"{path.relative_to(root)}:{node.lineno} {n}" for n in names if n.split(".")[0] == "lidarcap"]
    assert offenders == []
