"""Beam models: how a pulse's beam meets the scene and the people, and becomes returns.

The sensor file's ``beam.model`` names the kind (``BEAM_MODELS``, a ``simlidar.registry``
registry, by its ``type``; ``beam.subrays`` > 1 selects ``subrays``), one module each:

- ``thin`` (``thin.py``): one thin ray per pulse, every hit its own return;
- ``edge`` (``edge.py``, the presets' default): the thin ray for the static scene, the Gaussian
  beam's part on each person (``simlidar.raycast.edge``), the two resolved by the waveform;
- ``subrays`` (``subrays.py``, the reference): N thin sub-ray grids per pulse (the footprint,
  ``simlidar.sensor.footprint``), each pulse's sub-ray hits resolved by the waveform.

The loaded ``Sensor.beam`` is an instance of the kind (a frozen dataclass: ``divergence_rad``,
``subrays``); everything downstream calls it and never compares its name. What a kind owns:

- the sensor file: ``check(section)`` (its rules on the merged ``beam`` section, raising
  ``simlidar.schema.field_error``), ``any_pattern`` (False: it needs the rotating grid);
- the device: ``reach_half_widths`` (how far off its axis a beam still returns, in half widths
  at half maximum: the people's windows), ``reports_return_fields`` (its points carry
  ``return_index`` and ``mixed``);
- the scene scan: ``scene_grids(sensor)`` (the sensors of the scene's other ray grids, cast with
  the centre's and kept with the scan: ``SceneScan.subrays``) and ``people_beam()`` (the beam
  the people casters measure, a ``BeamShape``, or None);
- the people cast and the return step of one sweep, in one call:
  ``sweep_returns(sweep, caster, rng) -> list[ReturnPart]``. ``sweep`` is the sweep's ray state
  (``simlidar.simulate.sweep.RayState``, the ``Sweep`` protocol below: the static hits of every
  simulated ray, per grid, its people with their plans, the helpers that label a hit on a
  person), ``caster`` the people caster of the sweep's grids (``simlidar.simulate.subrays
  .SubrayCaster``: ``cast_posed``, ``rays``), ``rng`` the sweep's generator (the kind draws
  every random number of the sweep's returns from it, in pulse order). It returns the parts
  the point assembler consumes (``simlidar.simulate.sweep._points``): each a ``ReturnPart``,
  the returns (``simlidar.sensor.waveform.PulseReturns``), each return's simulated ray and the
  label tables its ``source`` indexes; parts hold disjoint pulses, each sorted by pulse.

A new kind is one module: a ``BeamModel`` subclass (a frozen dataclass) with ``type`` and the
methods above, decorated with ``@BEAM_MODELS.register``; ``tests/test_registry.py`` registers
one of its own and generates with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, Protocol

import numpy as np

from simlidar.registry import Registry

if TYPE_CHECKING:
    from simlidar.sensor.model import Sensor
    from simlidar.sensor.waveform import PulseReturns


class ReturnPart(NamedTuple):
    """Returns of a sweep for the point assembler: ``returns`` (sorted by pulse), ``ray`` (each
    return's index among the sweep's simulated rays, ``Sweep.num_rays``) and ``tables`` (label, instance,
    geom, prim, part, body vertex arrays indexed by ``returns.source``)."""

    returns: PulseReturns
    ray: np.ndarray
    tables: tuple


class Sweep(Protocol):
    """What a beam model gets of one sweep (``simlidar.simulate.sweep.RayState``). Per-entry
    tables (length G x num_rays: grid g's entry of simulated ray i at g * num_rays + i; ``num_rays`` rays, ray i
    of the sweep's ray ``ray_ids[i]``, or i itself when ``ray_ids`` is None), the static hits first: ``t``
    (range, inf: none), ``geom``, ``prim``, ``label``, ``strength`` (return intensity),
    ``p_weak`` (each hit's weak-drop probability, one grid and one slot only, else None),
    ``instance``, ``part``, ``body_vertex``; ``tables`` the label tables in that order."""

    sensor: Sensor
    scans: list  # the grids' scene scans (simlidar.simulate.scene_scan.SceneScan), the centre first
    ray_ids: np.ndarray | None
    num_rays: int
    people: list  # (k, body, plan): person k (1-based), its BodyInstance and PersonPlan
    person_class: int  # the label of a person's hit
    t: np.ndarray
    geom: np.ndarray
    prim: np.ndarray
    label: np.ndarray
    strength: np.ndarray
    p_weak: np.ndarray | None
    instance: np.ndarray
    part: np.ndarray
    body_vertex: np.ndarray

    @property
    def tables(self) -> tuple: ...

    def person_hits(self, caster: Any, body: Any, plan: Any) -> Any:
        """Person ``body``'s hits on every grid (``PosedHits``; cast beforehand or now)."""

    def keep_nearer(self, hits: Any, caster: Any, body: Any, plan: Any, k: int) -> None:
        """Write person k's ``hits`` where nearer than what the tables hold (every field)."""

    def geom_id(self, k: int) -> int:
        """The mesh id of person k."""

    def reflectivity(self, body: Any, prim: np.ndarray) -> np.ndarray:
        """The person's reflectivity at its triangles ``prim`` (float32, broadcast)."""

    def body_labels(self, body: Any, plan: Any, pose: np.ndarray, prim: np.ndarray,
                    points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(body vertex, part) of hits at ``points`` (world) on triangles ``prim`` in poses ``pose``."""


@dataclass(frozen=True)
class BeamModel:
    """A beam model (the base of the kinds): ``divergence_rad`` (horizontal, vertical) full widths
    at half maximum of a Gaussian beam, ``subrays`` sub-rays per pulse. ``model``: its name in
    sensor files (``type``). See the module docstring for the interface."""

    type: ClassVar[str] = ""
    any_pattern: ClassVar[bool] = False  # the rotating pattern only (a footprint shifts its beam table)
    reports_return_fields: ClassVar[bool] = True  # its points carry return_index and mixed

    divergence_rad: tuple[float, float]  # the defaults are the sensor file's (simlidar.sensor.schema.BeamSection)
    subrays: int

    @property
    def model(self) -> str:
        return self.type

    @classmethod
    def check(cls, section) -> None:
        """Raise ``simlidar.schema.field_error`` when the merged ``beam`` section (a
        ``simlidar.sensor.schema.BeamSection``) does not fit this kind."""

    @property
    def reach_half_widths(self) -> float:
        """How far from its axis a beam still returns, in half widths at half maximum (0: a thin ray)."""
        return 0.0

    def scene_grids(self, sensor: Sensor) -> list[Sensor]:
        """The sensors of the other ray grids the static scene is cast for (none: the centre's only)."""
        return []

    def people_beam(self):
        """The Gaussian beam the people casters measure (``BeamShape``), or None."""
        return None

    def sweep_returns(self, sweep: Sweep, caster, rng: np.random.Generator) -> list[ReturnPart]:
        """Cast the sweep's people and resolve every pulse into returns (see the module docstring)."""
        raise NotImplementedError


BEAM_MODELS: Registry[BeamModel] = Registry("beam model")


from simlidar.sensor.beams import thin, edge, subrays  # noqa: E402, I001  (the built-in kinds register themselves, in this order)
from simlidar.sensor.beams.edge import BeamShape, EdgeBeam  # noqa: E402
from simlidar.sensor.beams.subrays import SubrayBeam  # noqa: E402
from simlidar.sensor.beams.thin import ThinBeam  # noqa: E402

__all__ = ["BEAM_MODELS", "BeamModel", "BeamShape", "EdgeBeam", "ReturnPart", "SubrayBeam", "Sweep", "ThinBeam",
           "edge", "subrays", "thin"]
