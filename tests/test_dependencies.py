"""Imports go one way (docs/ARCHITECTURE.md, "Layers (enforced by tests/test_dependencies.py)").

``LAYERS`` is the table of the docs, lowest first: a package may import packages of its own layer
or of a lower one, never of a higher one, and no two packages may import each other (directly
or round a longer cycle). Every import counts, the lazy ones inside functions included. A
function-level import stays only where it stands for an optional or deferred dependency, and says
why in a ``# lazy: <reason>`` comment (on its line, or on a comment line of the import block
above it).

The walk is static (``ast``), so it sees every import whether or not its branch runs. A clean
interpreter also imports every simlidar module and checks that no ``lidarcap`` module was loaded.
"""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("simlidar", "lidarcap")

# lowest first. "simlidar": the top-level modules (errors, atomic, limits, schema, registry,
# parallel, interrupts, safe_pickle, point_fields and the package's own __init__)
LAYERS: tuple[tuple[str, ...], ...] = (
    ("simlidar",),
    ("body", "sensor", "scene", "placement"),
    ("motion", "raycast", "platform"),
    ("camera", "simulate"),
    ("formats",),
    ("generate", "realscan"),
    ("studies", "viz", "bench"),
    ("fidelity",),
    ("cli",),
    ("lidarcap",),
)
LAYER_OF = {name: i for i, layer in enumerate(LAYERS) for name in layer}

def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def unit(module: str) -> str | None:
    """The package of the table a module belongs to (None: not ours)."""
    parts = module.split(".")
    if parts[0] == "lidarcap":
        return "lidarcap"
    if parts[0] != "simlidar":
        return None
    if len(parts) > 1 and (ROOT / "simlidar" / parts[1]).is_dir():
        return parts[1]
    return "cli" if parts[1:2] == ["__main__"] else "simlidar"  # a top-level module, or a name of simlidar/__init__.py


def source_files():
    for top in PACKAGES:
        yield from sorted((ROOT / top).rglob("*.py"))


def imports_of(path: Path):
    """(line, imported module, inside a function) of every import statement of ``path``; a
    ``from package import name`` also yields ``package.name`` (it may be a module)."""
    tree = ast.parse(path.read_text(), str(path))
    mod = module_name(path)
    lazy = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in ast.walk(f) if isinstance(n, (ast.Import, ast.ImportFrom))}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node, a.name, id(node) in lazy
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield node, target, id(node) in lazy
            if target in PACKAGES:  # "from simlidar import x": x names the unit
                for a in node.names:
                    yield node, f"{target}.{a.name}", id(node) in lazy


def package_edges():
    """{(from unit, to unit): ["file:line module", ...]} over every import, lazy ones included."""
    edges: dict[tuple[str, str], list[str]] = {}
    for path in source_files():
        src = unit(module_name(path))
        for node, target, _ in imports_of(path):
            if target in PACKAGES and isinstance(node, ast.ImportFrom):
                continue  # counted through its names
            dst = unit(target)
            if dst is not None and dst != src:
                edges.setdefault((src, dst), []).append(f"{path.relative_to(ROOT)}:{node.lineno} {target}")
    return edges


def test_every_package_has_a_layer():
    found = {unit(module_name(p)) for p in source_files()}
    assert found - set(LAYER_OF) == set(), f"packages missing from LAYERS: {sorted(found - set(LAYER_OF))}"
    assert set(LAYER_OF) - found == set(), f"LAYERS names packages that do not exist: {sorted(set(LAYER_OF) - found)}"


def test_no_import_runs_up_the_layers():
    up = [f"{where} ({src}, layer {LAYER_OF[src]} -> {dst}, layer {LAYER_OF[dst]})"
          for (src, dst), sites in sorted(package_edges().items()) if LAYER_OF[dst] > LAYER_OF[src] for where in sites]
    assert up == [], "imports up the table of layers:\n" + "\n".join(up)


def test_no_two_packages_import_each_other():
    edges = package_edges()
    graph: dict[str, set[str]] = {}
    for src, dst in edges:
        graph.setdefault(src, set()).add(dst)

    def reaches(a: str, b: str) -> list[str] | None:
        stack, seen = [(a, [a])], set()
        while stack:
            x, path = stack.pop()
            for y in sorted(graph.get(x, ())):
                if y == b:
                    return path + [y]
                if y not in seen:
                    seen.add(y)
                    stack.append((y, path + [y]))
        return None

    cycles = []
    for src, dst in sorted(edges):
        back = reaches(dst, src)
        if back:
            cycles.append(f"{src} -> {' -> '.join(back)}: {edges[(src, dst)][0]}")
    assert cycles == [], "cycles between packages:\n" + "\n".join(cycles)


def test_the_architecture_doc_holds_the_same_table():
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    section = text.split("## Layers (enforced by tests/test_dependencies.py)", 1)[1].split("\n## ", 1)[0]
    rows = [re.findall(r"`([a-z_0-9]+)`", line.split("|")[2]) for line in section.splitlines()
            if re.match(r"\| \d+ \|", line)]
    assert tuple(tuple(sorted(r)) for r in rows) == tuple(tuple(sorted(layer)) for layer in LAYERS)


LAZY = re.compile(r"#\s*lazy:\s*\S")


def unreasoned_lazy_imports(path: Path) -> list[str]:
    """Function-level imports of ``path`` without a ``# lazy:`` reason: on the import's first line,
    or on a comment line above it with only comments, blank lines and imports in between; an
    ``import pkg.sub`` after a reasoned import of ``pkg`` in the same function shares its reason."""
    lines = path.read_text().splitlines()
    tree = ast.parse("\n".join(lines), str(path))
    import_lines = {i for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
                    for i in range(n.lineno, n.end_lineno + 1)}
    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        reasoned: set[str] = set()
        nested = {id(n) for f in ast.walk(fn) if f is not fn and isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                  for n in ast.walk(f)}
        for node in sorted((n for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in nested),
                           key=lambda n: n.lineno):
            tops = {a.name.split(".")[0] for a in node.names} if isinstance(node, ast.Import) else {(node.module or ".").split(".")[0]}
            ok = bool(LAZY.search(lines[node.lineno - 1]))
            k = node.lineno - 1  # 1-based line above
            while not ok and k >= 1:
                line = lines[k - 1].strip()
                if line.startswith("#"):
                    ok = bool(LAZY.search(line))
                elif not (line == "" or k in import_lines):
                    break
                k -= 1
            if not ok and isinstance(node, ast.Import) and tops <= reasoned:
                ok = True
            if ok:
                reasoned |= tops
            else:
                out.append(f"{path.relative_to(ROOT)}:{node.lineno} {lines[node.lineno - 1].strip()}")
    return out


def test_function_level_imports_give_a_reason():
    offenders = [o for p in source_files() for o in unreasoned_lazy_imports(p)]
    assert offenders == [], "function-level imports without a '# lazy: <reason>' comment (move them to the top):\n" + "\n".join(offenders)


HELP_SCRIPT = r"""
import json, sys
import simlidar.cli
simlidar.cli.build_parser()
print(json.dumps(sorted(m.split(".")[0] for m in sys.modules)))
"""


def test_help_loads_no_machinery():
    """What the command modules' lazy imports are for: ``simlidar --help`` builds every parser
    with no more than numpy (no torch, numba, h5py, scipy, pydantic, mitsuba)."""
    out = subprocess.run([sys.executable, "-c", HELP_SCRIPT], capture_output=True, text=True, check=True, timeout=120)
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    heavy = {"torch", "numba", "h5py", "scipy", "pydantic", "yaml", "trimesh", "mitsuba", "drjit", "matplotlib", "warp"}
    assert loaded & heavy == set(), f"simlidar --help loads {sorted(loaded & heavy)}"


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
    offenders = [f"{p.relative_to(ROOT)}:{node.lineno} {target}" for p in sorted((ROOT / "simlidar").rglob("*.py"))
                 for node, target, _ in imports_of(p) if target.split(".")[0] == "lidarcap"]
    assert offenders == []
