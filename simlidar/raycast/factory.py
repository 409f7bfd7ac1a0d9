"""Pick a ray-casting backend by name."""

from __future__ import annotations

import importlib.util

from simlidar.errors import fail
from simlidar.raycast.hits import RayCaster

# Chosen by `simlidar bench raycast` on the 2-core CPU machine (docs/RAYCAST.md): Mitsuba casts a
# full static sweep ~1.7x faster, but generation casts the static scene once and then rebuilds
# and casts each moving body per block of columns, where Embree is 1.5-3.6x faster.
DEFAULT_BACKEND = "embree"

_MODULES = {"embree": "embreex", "mitsuba": "mitsuba"}


def available_backends() -> list[str]:
    """Names of the backends whose library is importable here."""
    return [name for name, module in _MODULES.items() if importlib.util.find_spec(module) is not None]


def make_raycaster(backend: str = "default") -> RayCaster:
    """A new, empty caster: ``"embree"``, ``"mitsuba"`` or ``"default"`` (DEFAULT_BACKEND)."""
    name = DEFAULT_BACKEND if backend == "default" else backend
    if name not in _MODULES:
        raise fail("raycast", "backend", f"one of {['default', *_MODULES]}, got {backend!r}")
    if name not in available_backends():
        raise fail("raycast", "backend", f"{name!r} needs the Python package {_MODULES[name]!r}, not installed")
    if name == "embree":
        from simlidar.raycast.embree_backend import EmbreeCaster

        return EmbreeCaster()
    from simlidar.raycast.mitsuba_backend import MitsubaCaster

    return MitsubaCaster()
