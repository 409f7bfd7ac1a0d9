"""The ray-casting backends, one registry of kinds (``BACKENDS``), and picking one by name."""

from __future__ import annotations

import importlib.util

from simlidar.errors import fail
from simlidar.raycast.hits import RayCaster
from simlidar.registry import Registry

# The default static caster is the fastest core backend, measured with `simlidar bench raycast` on
# the 2-core CPU machine (docs/RAYCAST.md): Mitsuba's packet traversal (coherent preliminary
# intersections) casts a sweep ~2x faster than embreex, and Open3D (an extra) in between. Which
# backend is used changes no result but at triangle edges: every backend's hit is finished
# exactly in float64 (simlidar/raycast/exact.py), so the same triangle gives the same bytes.
DEFAULT_BACKEND = "mitsuba"
# Posed bodies cast through a BVH (moving sensors) rebuild it per pose: embreex rebuilds a
# body-sized mesh fastest among the core backends (Open3D, an extra, faster still).
POSED_BVH_BACKEND = "embree"

BACKENDS: Registry = Registry("ray-casting backend")


@BACKENDS.register
class EmbreeBackend:
    """Embree 3 through embreex (``simlidar.raycast.embree_backend``)."""

    type = "embree"
    package = "embreex"

    @staticmethod
    def caster() -> RayCaster:
        # lazy: a backend's package (embreex) loads only when the backend is chosen
        from simlidar.raycast.embree_backend import EmbreeCaster

        return EmbreeCaster()


@BACKENDS.register
class MitsubaBackend:
    """Mitsuba 3 / Dr.Jit (``simlidar.raycast.mitsuba_backend``), the default."""

    type = "mitsuba"
    package = "mitsuba"

    @staticmethod
    def caster() -> RayCaster:
        # lazy: a backend's package (mitsuba) loads only when the backend is chosen
        from simlidar.raycast.mitsuba_backend import MitsubaCaster

        return MitsubaCaster()


@BACKENDS.register
class Open3DBackend:
    """Open3D's RaycastingScene (``simlidar.raycast.open3d_backend``; the test and bench extras)."""

    type = "open3d"
    package = "open3d"

    @staticmethod
    def caster() -> RayCaster:
        # lazy: a backend's package (open3d) loads only when the backend is chosen
        from simlidar.raycast.open3d_backend import Open3DCaster

        return Open3DCaster()


def _loads(module: str) -> bool:
    if importlib.util.find_spec(module) is None:
        return False
    if module != "open3d":
        return True
    try:  # its wheel may be installed and still not load (a missing system libusb-1.0-0)
        # lazy: open3d is optional (the bench extra)
        import open3d  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def available_backends() -> list[str]:
    """Names of the backends whose library is importable here."""
    return [name for name in BACKENDS.types if _loads(BACKENDS[name].package)]


def check_backend(name: str) -> str:
    """``name`` when it is "default" or a registered backend (a config's ``simulation.backend``)."""
    if name != "default" and name not in BACKENDS:
        raise ValueError(f"one of {', '.join(repr(b) for b in ('default', *BACKENDS.types))}")
    return name


def make_raycaster(backend: str = "default") -> RayCaster:
    """A new, empty caster of a registered backend (``BACKENDS``: "embree", "mitsuba", "open3d") or
    "default" (DEFAULT_BACKEND). A new backend is a class with ``type``, ``package`` (the Python
    package it needs) and ``caster()``, registered with ``@BACKENDS.register``."""
    name = DEFAULT_BACKEND if backend == "default" else backend
    if name not in BACKENDS:
        raise fail("raycast", "backend", f"one of {['default', *BACKENDS.types]}, got {backend!r}")
    kind = BACKENDS[name]
    if not _loads(kind.package):
        raise fail("raycast", "backend", f"{name!r} needs the Python package {kind.package!r}, not installed")
    return kind.caster()
