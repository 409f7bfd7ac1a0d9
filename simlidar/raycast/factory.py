"""Pick a ray-casting backend by name."""

from __future__ import annotations

import importlib.util

from simlidar.errors import fail
from simlidar.raycast.hits import RayCaster

# The default static caster is the fastest core backend, measured with `simlidar bench raycast` on
# the 2-core CPU machine (docs/RAYCAST.md): Mitsuba's packet traversal (coherent preliminary
# intersections) casts a sweep ~2x faster than embreex, and Open3D (an extra) in between. Which
# backend is used changes no result but at triangle edges: every backend's hit is finished
# exactly in float64 (simlidar/raycast/exact.py), so the same triangle gives the same bytes.
DEFAULT_BACKEND = "mitsuba"
# Posed bodies cast through a BVH (moving sensors) rebuild it per pose: embreex rebuilds a
# body-sized mesh fastest among the core backends (Open3D, an extra, faster still).
POSED_BVH_BACKEND = "embree"

_MODULES = {"embree": "embreex", "mitsuba": "mitsuba", "open3d": "open3d"}


def _loads(module: str) -> bool:
    if importlib.util.find_spec(module) is None:
        return False
    if module != "open3d":
        return True
    try:  # its wheel may be installed and still not load (a missing system libusb-1.0-0)
        import open3d  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def available_backends() -> list[str]:
    """Names of the backends whose library is importable here."""
    return [name for name, module in _MODULES.items() if _loads(module)]


def make_raycaster(backend: str = "default") -> RayCaster:
    """A new, empty caster: ``"embree"``, ``"mitsuba"``, ``"open3d"`` or ``"default"`` (DEFAULT_BACKEND)."""
    name = DEFAULT_BACKEND if backend == "default" else backend
    if name not in _MODULES:
        raise fail("raycast", "backend", f"one of {['default', *_MODULES]}, got {backend!r}")
    if name not in available_backends():
        raise fail("raycast", "backend", f"{name!r} needs the Python package {_MODULES[name]!r}, not installed")
    if name == "embree":
        from simlidar.raycast.embree_backend import EmbreeCaster

        return EmbreeCaster()
    if name == "open3d":
        from simlidar.raycast.open3d_backend import Open3DCaster

        return Open3DCaster()
    from simlidar.raycast.mitsuba_backend import MitsubaCaster

    return MitsubaCaster()
