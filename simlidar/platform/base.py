"""The platform interface: the sensor's world pose at any time, vectorised over times.

Frames: ``world_from_sensor(t)`` (N,4,4) float64 maps sensor-frame points into the z-up world at
absolute sequence time t (seconds since the sequence start): ``p_w = R p_s + p``. Every platform
is rebuilt from its ``record()`` (a JSON-able dict the sequence file stores), so a reader can
pose any point at its own firing time without the config (``simlidar.formats.points_in_world``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numba
import numpy as np

from simlidar.registry import Registry
from simlidar.schema import Schema


def pose_matrices(rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(N,4,4) float64 rigid poses from rotations (N,3,3) and positions (N,3), metres."""
    n = len(positions)
    out = np.zeros((n, 4, 4), dtype=np.float64)
    out[:, :3, :3] = rotations
    out[:, :3, 3] = positions
    out[:, 3, 3] = 1.0
    return out


def transform_points(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,3) float64: point i moved by pose i (``poses`` (N,4,4), ``points`` (N,3))."""
    poses, pts = _rigid_inputs(poses, points)
    out = np.empty_like(pts)
    _apply_poses(poses, pts, True, out)
    return out


def points_at_firing(xyz_sensor: np.ndarray, times_s: np.ndarray | None, world_from_sensor_at) -> np.ndarray:
    """(N,3) float64 world points (m) of sensor-frame points ``xyz_sensor`` (N,3) fired at absolute
    times ``times_s`` (N,): ``world_from_sensor_at`` a (4,4) pose (a static sensor; times unused)
    or a function of times (N,) -> poses (N,4,4) (a platform's ``world_from_sensor``)."""
    xyz = np.asarray(xyz_sensor, dtype=np.float64).reshape(-1, 3)
    if not callable(world_from_sensor_at):
        T = np.asarray(world_from_sensor_at, dtype=np.float64)
        return xyz @ T[:3, :3].T + T[:3, 3]
    return transform_points(world_from_sensor_at(np.asarray(times_s, dtype=np.float64)), xyz)


def rotate_vectors(poses: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(N,3) float64: vector i rotated by pose i (no translation)."""
    poses, vec = _rigid_inputs(poses, vectors)
    out = np.empty_like(vec)
    _apply_poses(poses, vec, False, out)
    return out


def rays_in_world(rotation: np.ndarray, positions: np.ndarray, origins: np.ndarray, directions: np.ndarray):
    """World rays of sensor-frame rays (``origins``, ``directions`` (N,3)) under poses that share
    one ``rotation`` (3,3) and differ in ``positions`` (N,3), metres: (origins_w, directions_w),
    float64, the same numbers as ``transform_points``/``rotate_vectors`` with the poses built."""
    o, d = (np.ascontiguousarray(a, dtype=np.float64) for a in (origins, directions))
    out_o, out_d = np.empty_like(o), np.empty_like(d)
    _apply_rotation(np.ascontiguousarray(rotation, dtype=np.float64), np.ascontiguousarray(positions, dtype=np.float64),
                    o, d, out_o, out_d)
    return out_o, out_d


def _rigid_inputs(poses, points):
    return (np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 4, 4),
            np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3))


# each sum as (x0 + x2) + x1, in this fixed order: the recorded sequences' bits, on every CPU
# (no SIMD path reorders it)
@numba.njit(cache=True, nogil=True)
def _apply_poses(poses, pts, translate, out):
    for n in range(len(pts)):
        for i in range(3):
            v = (poses[n, i, 0] * pts[n, 0] + poses[n, i, 2] * pts[n, 2]) + poses[n, i, 1] * pts[n, 1]
            out[n, i] = v + poses[n, i, 3] if translate else v


@numba.njit(cache=True, nogil=True)
def _apply_firing_poses(R, p, index, o, d, out_o, out_d):
    # ray n under pose index[n] (rotation R[k], position p[k]): ``_apply_poses``' sums, in its order
    for n in range(len(o)):
        k = index[n]
        for i in range(3):
            out_o[n, i] = ((R[k, i, 0] * o[n, 0] + R[k, i, 2] * o[n, 2]) + R[k, i, 1] * o[n, 1]) + p[k, i]
            out_d[n, i] = (R[k, i, 0] * d[n, 0] + R[k, i, 2] * d[n, 2]) + R[k, i, 1] * d[n, 1]


@numba.njit(cache=True, nogil=True)
def _apply_rotation(R, p, o, d, out_o, out_d):
    for n in range(len(o)):
        for i in range(3):
            out_o[n, i] = ((R[i, 0] * o[n, 0] + R[i, 2] * o[n, 2]) + R[i, 1] * o[n, 1]) + p[n, i]
            out_d[n, i] = (R[i, 0] * d[n, 0] + R[i, 2] * d[n, 2]) + R[i, 1] * d[n, 1]


class Platform(ABC):
    """Carries the sensor: its world pose as a function of absolute time (s). A kind has ``type``,
    ``Section`` (its config schema), ``build(section, mount, people, span_s)`` (from the validated
    section: ``mount`` (4,4) the scene's world-from-sensor, ``people`` the sequence's
    ``simlidar.simulate.people.Person``, ``span_s`` the times the sequence covers) and
    ``from_record(record)`` (from what a sequence file stores), and is added to ``PLATFORMS``.
    What a generation asks of a kind before building it: ``moves`` (False: the sensor stays on
    the scene's mount, the simulator's fast path), ``check(section, end_s, people)`` (the
    section fits the sequence) and ``wearer(section)`` (the person carrying the sensor)."""

    type: ClassVar[str] = ""
    moves: ClassVar[bool] = True

    @classmethod
    def check(cls, section, end_s: float, people: int) -> None:
        """Refuse a ``section`` that cannot carry the sensor through a sequence of ``people``
        people whose sweeps end at ``end_s`` (s): a ``SimlidarError`` reading ``key: expected``
        (the section's key). Default: every section fits."""

    @classmethod
    def wearer(cls, section) -> int | None:
        """0-based index of the person of the sequence who carries the sensor (not cast, not seen
        by the rig's cameras), or None."""
        return None

    @abstractmethod
    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        """(N,4,4) float64 world-from-sensor poses at absolute times ``times_s`` (N,), seconds."""

    def rays_in_world(self, times_s: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        """World rays (origins_w, directions_w) (N,3) float64 of sensor-frame rays fired at
        absolute times ``times_s`` (N,) s, each posed at its own time."""
        poses = self.world_from_sensor(times_s)
        return transform_points(poses, origins), rotate_vectors(poses, directions)

    def rays_at_firings(self, instants_s: np.ndarray, index: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        """``rays_in_world`` of rays fired in firing blocks: ray i at ``instants_s[index[i]]`` (the
        distinct firing instants of a sweep, absolute s; ``index`` (N,) int). One pose per
        instant, applied to its rays in one compiled pass: the same numbers as ``rays_in_world``
        at ``instants_s[index]`` (a pose depends on its time alone), without a (N,4,4) pose per
        ray. A kind whose ``rays_in_world`` builds no poses (a straight line, a static mount)
        keeps its own."""
        R, p = (np.ascontiguousarray(a, dtype=np.float64) for a in self.rotations_positions(np.asarray(instants_s, dtype=np.float64)))
        o, d = (np.ascontiguousarray(a, dtype=np.float64) for a in (origins, directions))
        out_o, out_d = np.empty_like(o), np.empty_like(d)
        _apply_firing_poses(R.reshape(-1, 3, 3), p.reshape(-1, 3), np.ascontiguousarray(index, dtype=np.int64), o, d, out_o, out_d)
        return out_o, out_d

    def rotations_positions(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (N,3,3), positions (N,3)) of ``world_from_sensor(times_s)``, the same
        numbers; a kind that has them before building the (N,4,4) poses returns them as they are."""
        poses = self.world_from_sensor(times_s)
        return poses[:, :3, :3], poses[:, :3, 3]

    @abstractmethod
    def record(self) -> dict:
        """A JSON-able definition from which ``simlidar.platform.from_record`` rebuilds this platform."""

    @classmethod
    @abstractmethod
    def build(cls, section, mount: np.ndarray, people: list | None, span_s: tuple[float, float]) -> Platform:
        """The platform of a validated config section."""

    @classmethod
    @abstractmethod
    def from_record(cls, record: dict) -> Platform:
        """The platform a sequence file stored (``record()``)."""

    def pose(self, time_s: float) -> np.ndarray:
        """(4,4) float64 pose at one time."""
        return self.world_from_sensor(np.array([float(time_s)]))[0]

    def max_travel(self, t0: float, t1: float, samples: int = 9) -> tuple[float, float]:
        """Upper estimate of how far the sensor moves (m) and turns (rad) from the pose at the middle
        of [t0, t1] within it (sampled at ``samples`` times; used to pad angular windows)."""
        times = np.linspace(t0, t1, samples)
        poses = self.world_from_sensor(times)
        mid = self.world_from_sensor(np.array([0.5 * (t0 + t1)]))[0]
        dist = float(np.linalg.norm(poses[:, :3, 3] - mid[:3, 3], axis=1).max())
        rel = np.einsum("ji,njk->nik", mid[:3, :3], poses[:, :3, :3])  # mid^T R(t)
        cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
        return dist, float(np.arccos(cos).max())


PLATFORMS: Registry[Platform] = Registry("platform")
PlatformSection = Schema  # a platform kind's validated config section (its ``Section``, with ``type``)
