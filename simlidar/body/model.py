"""``BodyModel``: an SMPL-format body as a torch module (pose, betas, trans -> vertices, joints)."""

from __future__ import annotations

import numpy as np
import torch

from simlidar.body.arrays import BodyArrays
from simlidar.body.lbs import forward_kinematics, lbs, shape_joints, skin
from simlidar.body.output import BodyOutput
from simlidar.body.rotations import axis_angle_to_matrix
from simlidar.body.skeleton import NUM_JOINTS
from simlidar.errors import fail


class BodyModel(torch.nn.Module):
    """SMPL-format body. Model frame: y-up, facing +z, body's left at +x, metres; T-pose rest.

    Call ``body(pose, betas=None, trans=None)``: pose (B, 72) axis-angle (root first), or
    (B, 24, 3) axis-angle, or (B, 24, 3, 3) local rotation matrices; betas (B, <= num_betas) or
    None (zeros); trans (B, 3) or None. Numpy or torch inputs. Returns ``BodyOutput``.
    """

    def __init__(self, arrays: BodyArrays, device: torch.device | str | None = None, dtype: torch.dtype = torch.float32):
        super().__init__()
        self.source = arrays.source
        self.meta = dict(arrays.meta)
        self.num_betas = arrays.num_betas
        self.num_vertices = arrays.num_vertices
        self.parents_list = [int(p) for p in arrays.parents]

        def buf(name: str, a: np.ndarray, dt: torch.dtype = dtype) -> None:
            self.register_buffer(name, torch.as_tensor(np.ascontiguousarray(a), dtype=dt, device=device))

        buf("v_template", arrays.v_template)
        buf("shapedirs", arrays.shapedirs)
        buf("shapedirs_flat", arrays.shapedirs.reshape(self.num_vertices * 3, -1).T)
        buf("weights", arrays.weights)
        buf("j_regressor", arrays.j_regressor)
        # regressor applied to template and shape directions once (exact by linearity; float64)
        buf("j_template", arrays.j_regressor @ arrays.v_template)
        buf("j_shapedirs", np.einsum("jv,vdk->jdk", arrays.j_regressor, arrays.shapedirs))
        if arrays.posedirs is not None:
            buf("posedirs", arrays.posedirs.reshape(self.num_vertices * 3, -1).T)
        else:
            self.posedirs = None
        # the vertices the joint regressor reads (a few hundred): regressed joints skin only these
        support = np.flatnonzero(np.abs(arrays.j_regressor).sum(0) > 0)
        sub = arrays.shapedirs[support]
        buf("reg_support", support, torch.int64)
        buf("reg_matrix", arrays.j_regressor[:, support])
        buf("reg_v_template", arrays.v_template[support])
        buf("reg_shapedirs_flat", sub.reshape(len(support) * 3, -1).T)
        buf("reg_weights", arrays.weights[support])
        if arrays.posedirs is not None:
            buf("reg_posedirs", arrays.posedirs[support].reshape(len(support) * 3, -1).T)
        else:
            self.reg_posedirs = None
        buf("faces", arrays.faces, torch.int64)
        buf("parents", arrays.parents, torch.int64)
        buf("vertex_parts", arrays.weights.argmax(1), torch.int64)
        self.faces_np = arrays.faces.astype(np.int32)

    @property
    def dtype(self) -> torch.dtype:
        return self.v_template.dtype

    def _tensor(self, x, name: str) -> torch.Tensor:
        if isinstance(x, np.ndarray) and not x.flags.writeable:
            x = np.array(x)  # torch cannot wrap read-only numpy memory (e.g. np.broadcast_to)
        t = torch.as_tensor(x, device=self.v_template.device)
        if not t.is_floating_point():
            t = t.to(self.dtype)
        elif t.dtype != self.dtype:
            t = t.to(self.dtype)
        if not bool(torch.isfinite(t).all()):
            raise fail("body", name, "finite numbers (found NaN or inf)")
        return t

    def _betas(self, betas, batch: int) -> torch.Tensor:
        if betas is None:
            return torch.zeros(batch, self.num_betas, dtype=self.dtype, device=self.v_template.device)
        b = self._tensor(betas, "betas")
        if b.ndim == 1:
            b = b.expand(batch, -1)
        if b.ndim != 2 or b.shape[0] != batch or b.shape[1] > self.num_betas:
            raise fail("body", "betas", f"shape ({batch}, <= {self.num_betas}), got {tuple(b.shape)}")
        if b.shape[1] < self.num_betas:  # missing components are zero
            b = torch.nn.functional.pad(b, (0, self.num_betas - b.shape[1]))
        return b

    def rotations(self, pose) -> torch.Tensor:
        """Pose in any accepted form -> local rotation matrices (B, 24, 3, 3)."""
        p = self._tensor(pose, "pose")
        if p.ndim == 4 and p.shape[1:] == (NUM_JOINTS, 3, 3):
            return p
        if p.ndim == 2 and p.shape[1] == NUM_JOINTS * 3:
            p = p.reshape(-1, NUM_JOINTS, 3)
        if p.ndim != 3 or p.shape[1:] != (NUM_JOINTS, 3):
            raise fail("body", "pose", f"shape (B, 72) axis-angle or (B, 24, 3, 3) rotations, got {tuple(p.shape)}")
        return axis_angle_to_matrix(p)

    def rest_joints(self, betas=None, batch: int = 1) -> torch.Tensor:
        """Joints (B, 24, 3) at zero pose for betas (B, K) (zeros if None), model frame, metres."""
        b = self._betas(betas, batch if betas is None else np.shape(betas)[0])
        return shape_joints(b, self.j_template, self.j_shapedirs)

    def posed_joints(self, pose, betas=None, trans=None) -> torch.Tensor:
        """Posed joints (B, 24, 3) without skinning the mesh (forward kinematics only)."""
        rot = self.rotations(pose)
        batch = rot.shape[0]
        b = self._betas(betas, batch)
        rest = shape_joints(b, self.j_template, self.j_shapedirs)
        joints = forward_kinematics(rot.double(), rest.double(), self.parents_list)[0].to(self.dtype)
        if trans is not None:
            joints = joints + self._trans(trans, batch)[:, None]
        return joints

    def regressed_joints(self, pose, betas=None, trans=None) -> torch.Tensor:
        """SMPL's regressed joints (B, 24, 3): ``J_regressor`` applied to the posed vertices, the
        joints the official LiDARCap code and metrics use (not the FK skeleton; they differ by up
        to ~70 mm on the open body). Exact, but only the regressor's vertices are skinned."""
        rot = self.rotations(pose)
        b = self._betas(betas, rot.shape[0])
        verts, _ = lbs(
            b, rot, self.reg_v_template, self.reg_shapedirs_flat, self.j_template, self.j_shapedirs,
            self.parents_list, self.reg_weights, self.reg_posedirs,
        )  # fmt: skip
        joints = torch.einsum("js,bsd->bjd", self.reg_matrix, verts)
        return joints if trans is None else joints + self._trans(trans, rot.shape[0])

    def regress(self, vertices: torch.Tensor) -> torch.Tensor:
        """``J_regressor`` applied to posed full meshes (B, V, 3) -> (B, 24, 3), same frame."""
        support = self.reg_support
        return torch.einsum("js,bsd->bjd", self.reg_matrix.to(vertices.dtype), vertices[:, support])

    def skin_points(self, points, weights, pose, betas=None, trans=None) -> torch.Tensor:
        """Pose surfaces carried by the body (clothing): ``points`` (N, 3) in the rest (T-pose)
        model frame of the body shaped by ``betas``, with skin ``weights`` (N, 24); returns
        (B, N, 3), model frame plus ``trans``, metres. The body's own forward kinematics and
        skinning (``simlidar.body.lbs``): a point with the weights and rest position of a
        body vertex lands exactly where that vertex does."""
        return self.surface_skinner(points, weights)(pose, betas, trans)

    def surface_skinner(self, points, weights):
        """``skin_points`` for one surface posed many times: ``points`` and ``weights`` are checked
        and converted once; the returned function takes (pose, betas=None, trans=None)."""
        p, w = self._tensor(points, "points"), self._tensor(weights, "weights")

        def pose_surface(pose, betas=None, trans=None) -> torch.Tensor:
            rot = self.rotations(pose)
            batch = rot.shape[0]
            rest = shape_joints(self._betas(betas, batch), self.j_template, self.j_shapedirs)
            _, transforms = forward_kinematics(rot.double(), rest.double(), self.parents_list)
            return skin(p.expand(batch, -1, -1), transforms, w, trans=None if trans is None else self._trans(trans, batch))

        return pose_surface

    def _trans(self, trans, batch: int) -> torch.Tensor:
        t = self._tensor(trans, "trans")
        if t.shape != (batch, 3):
            raise fail("body", "trans", f"shape ({batch}, 3), got {tuple(t.shape)}")
        return t

    def forward(self, pose, betas=None, trans=None) -> BodyOutput:
        rot = self.rotations(pose)
        batch = rot.shape[0]
        b = self._betas(betas, batch)
        verts, joints = lbs(
            b, rot, self.v_template, self.shapedirs_flat, self.j_template, self.j_shapedirs,
            self.parents_list, self.weights, self.posedirs, trans=None if trans is None else self._trans(trans, batch),
        )  # fmt: skip
        return BodyOutput(vertices=verts, joints=joints)

    def extra_repr(self) -> str:
        return f"source={self.source!r}, vertices={self.num_vertices}, betas={self.num_betas}"
