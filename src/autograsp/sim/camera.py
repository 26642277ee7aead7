"""The simulated camera: a look-at pose and pinhole intrinsics, shared by rendering and truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autograsp.io.camera import Camera


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """4x4 T_world_camera for a camera at ``eye`` looking at ``target``.

    Camera frame as in OpenCV: x right, y down (image rows), z forward. ``up`` is the world direction
    that appears toward the top of the image.
    """
    eye = np.asarray(eye, float)
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    up = np.asarray(up, float)
    y = -(up - np.dot(up, z) * z)
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass
class SimCamera:
    intr: Camera
    T_world_camera: np.ndarray
    near: float = 0.05
    far: float = 3.0

    def project(self, pts_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) -> pixels (N, 2) and camera-frame depth z (N,)."""
        p = np.asarray(pts_world, float).reshape(-1, 3)
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        pc = (p - t) @ R
        z = pc[:, 2]
        u = self.intr.fx * pc[:, 0] / z + self.intr.cx
        v = self.intr.fy * pc[:, 1] / z + self.intr.cy
        return np.stack([u, v], axis=1), z

    def backproject_world(self, u, v, z) -> np.ndarray:
        pc = self.intr.backproject(u, v, z)
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        return pc @ R.T + t

    def gl_matrices(self) -> tuple[list, list]:
        """pybullet view and projection matrices (column-major lists) matching the intrinsics."""
        T = self.T_world_camera
        # OpenGL camera: x right, y up, looking along -z  ->  flip y and z of the OpenCV frame.
        R_gl = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        view = np.eye(4)
        view[:3, :3] = R_gl.T
        view[:3, 3] = -R_gl.T @ T[:3, 3]
        w, h, n, f = self.intr.width, self.intr.height, self.near, self.far
        fx, fy, cx, cy = self.intr.fx, self.intr.fy, self.intr.cx, self.intr.cy
        # pixel centres at integer coordinates: NDC x = (2 (u + 0.5) / w) - 1
        proj = np.array(
            [
                [2 * fx / w, 0, 1 - 2 * (cx + 0.5) / w, 0],
                [0, 2 * fy / h, 2 * (cy + 0.5) / h - 1, 0],
                [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0, 0, -1, 0],
            ]
        )
        return view.T.reshape(-1).tolist(), proj.T.reshape(-1).tolist()

    def linear_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """OpenGL depth buffer in [0, 1] -> z-depth in metres (0 where nothing was hit)."""
        n, f = self.near, self.far
        z = f * n / (f - (f - n) * zbuf)
        return np.where(zbuf >= 1.0, 0.0, z).astype(np.float32)
