"""``{type: attached, joint, person, offset_m}``: the sensor rides on a person's joint (a helmet or
backpack unit).

The sensor's pose follows joint j of person k: with the joint's world rotation R_j(t) and
position p_j(t) from forward kinematics of the person's motion,

    R(t) = R_j(t) @ B,    p(t) = p_j(t) + R_j(t) @ offset_m

where ``offset_m`` is given in the joint's frame (SMPL joint frames are the body's axes at rest:
x left, y up, z forward) and B maps the sensor frame (x forward, y left, z up) onto those axes, so
at rest the sensor looks where the body faces, level. The wearer's own body is not cast
(``BodyInstance.cast = False``): a unit on the head would otherwise see the inside of its own
skull and shoulders, which a real one blanks by its minimum range; the wearer's ground truth is
still written, with no points.

Pose at any time needs the body and the motion, so the sequence file stores the path sampled at
``sample_rate_hz`` plus the motion's own frame times (where its velocity changes abruptly;
``record``): readers rebuild it as a trajectory (linear + slerp between samples).
"""

from __future__ import annotations

from typing import Annotated, Callable, Literal

import numpy as np
from pydantic import Field, field_validator
from scipy.spatial.transform import Rotation

from simlidar.body.skeleton import SMPL_JOINT_NAMES
from simlidar.errors import fail
from simlidar.platform.base import PLATFORMS, Platform, pose_matrices
from simlidar.schema import Schema

# columns: the sensor's x (forward), y (left), z (up) axes in SMPL body axes (x left, y up, z forward)
BODY_FROM_SENSOR = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


class AttachedSection(Schema):
    """Rides on a person's joint (a head- or backpack-mounted unit, simlidar.platform.attached); the
    wearer's own body is not cast."""

    type: Literal["attached"]
    joint: str = Field("head", description="SMPL joint name (head, spine3, pelvis, ...)")
    person: int = Field(1, ge=1, le=16, description="which person of the sequence wears it (1-based)")
    offset_m: Annotated[list[Annotated[float, Field(ge=-2.0, le=2.0)]], Field(min_length=3, max_length=3)] = Field(
        [0.0, 0.25, 0.05], description="sensor origin in the joint's frame (x left, y up, z forward), m")

    @field_validator("joint")
    @classmethod
    def _smpl_joint(cls, v: str) -> str:
        if v not in SMPL_JOINT_NAMES:
            raise ValueError(f"one of {', '.join(SMPL_JOINT_NAMES)}")
        return v


@PLATFORMS.register
class AttachedPlatform(Platform):
    """Rides on a joint: ``joint_frames(times) -> (R (N,3,3), p (N,3))``, the joint's world rotation
    and position at absolute times (s); ``offset_m`` (3,) in the joint's frame; ``span_s`` the
    times the stored samples cover."""

    type = "attached"
    Section = AttachedSection

    def __init__(self, joint_frames: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], joint: str, person: int,
                 offset_m=(0.0, 0.25, 0.05), span_s: tuple[float, float] = (0.0, 1.0), sample_rate_hz: float = 1000.0,
                 breakpoints_fps: float | None = None):
        self.joint_frames = joint_frames
        self.joint = str(joint)
        self.person = int(person)
        self.offset = np.asarray(offset_m, dtype=np.float64).reshape(3)
        self.span_s = (float(span_s[0]), float(span_s[1]))
        self.sample_rate_hz = float(sample_rate_hz)
        self.breakpoints_fps = breakpoints_fps  # the motion's frame rate: its velocity kinks sit at k / fps

    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        rj, pj = self.joint_frames(t)
        return pose_matrices(rj @ BODY_FROM_SENSOR, pj + np.einsum("nij,j->ni", rj, self.offset))

    def record(self) -> dict:
        """The definition plus the path sampled over ``span_s`` as t, x, y, z, roll, pitch, yaw rows."""
        lo, hi = self.span_s
        t = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) * self.sample_rate_hz)) + 1))
        if self.breakpoints_fps:  # sample the motion's own frame times too: no kink falls between samples
            k = np.arange(np.ceil(lo * self.breakpoints_fps), np.floor(hi * self.breakpoints_fps) + 1)
            t = np.unique(np.concatenate([t, k / self.breakpoints_fps]))
            t = t[np.concatenate([[True], np.diff(t) > 1e-7])]
        poses = self.world_from_sensor(t)
        ypr = np.degrees(Rotation.from_matrix(poses[:, :3, :3]).as_euler("ZYX"))  # R = Rz(yaw) Ry(pitch) Rx(roll)
        samples = np.column_stack([t, poses[:, :3, 3], ypr[:, 2], ypr[:, 1], ypr[:, 0]])
        return {"type": "attached", "joint": self.joint, "person": self.person, "offset_m": self.offset.tolist(),
                "sample_rate_hz": self.sample_rate_hz, "samples": samples.tolist()}

    @classmethod
    def check(cls, section: AttachedSection, end_s: float, people: int) -> None:
        if section.person > people:
            raise fail("person", None, f"a person of the sequence (people_per_scene is {people}), found {section.person}")

    @classmethod
    def wearer(cls, section: AttachedSection) -> int:
        return section.person - 1

    @classmethod
    def build(cls, section: AttachedSection, mount: np.ndarray, people=None, span_s=(0.0, 1.0)) -> AttachedPlatform:
        """Rides on ``people[section.person - 1]``; the path is sampled over ``span_s`` for the file."""
        person = people[section.person - 1]
        j = SMPL_JOINT_NAMES.index(section.joint)

        def joint_frames(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            rot, pos = person.joint_frames(t)
            return rot[:, j], pos[:, j]

        return cls(joint_frames, SMPL_JOINT_NAMES[j], section.person, section.offset_m, span_s,
                   breakpoints_fps=float(getattr(person.motion, "fps", 0.0)) or None)

    @classmethod
    def from_record(cls, record: dict):
        """The path as sampled when the file was written (a ``TrajectoryPlatform``)."""
        trajectory = PLATFORMS["trajectory"]  # through the registry: importing it here would register it before this kind
        return trajectory(np.asarray(record["samples"]), record.get("file", f"attached to {record.get('joint', '')}"))
