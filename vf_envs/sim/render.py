"""Off-screen and on-screen rendering of the scene, with the curve drawn in.

The curve is not part of the physics model (hundreds of visual geoms would
cost the simulation time every step); it is added to the rendered scene as
line segments between points of μ(s), through MuJoCo's public scene API.
"""

from __future__ import annotations

import mujoco
import numpy as np

from vf_envs.errors import VFError

__all__ = ["SceneRenderer"]

CURVE_RGBA = np.array([0.1, 0.25, 0.85, 1.0], dtype=np.float32)
#: Line width of the curve [pixels]. Lines, not capsules: hundreds of capsules
#: multiply the cost of a frame in software GL (~170 ms against ~25 ms).
CURVE_WIDTH = 3.0


def _add_polyline(scene: mujoco.MjvScene, points: np.ndarray) -> int:
    """Append line segments joining consecutive ``points`` to ``scene``; return how many fit."""
    added = 0
    for a, b in zip(points[:-1], points[1:]):
        if scene.ngeom >= scene.maxgeom:
            break
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), CURVE_RGBA)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, CURVE_WIDTH, a, b)
        scene.ngeom += 1
        added += 1
    return added


class SceneRenderer:
    """Renders ``rgb_array``, ``depth_array`` (off-screen) or ``human`` (a window).

    Args:
        model: the compiled scene.
        curve_points: (n, 3) points of the curve to draw (or an empty array).
        width, height: image size in pixels (off-screen buffer limits apply).
        camera: a camera name of the model (``front``, ``side``, ``top``).
        shadows: render shadows and reflections off-screen (slow without a GPU).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        curve_points: np.ndarray,
        width: int,
        height: int,
        camera: str,
        shadows: bool = False,
    ) -> None:
        limit_w, limit_h = model.vis.global_.offwidth, model.vis.global_.offheight
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise VFError(f"{name} must be an integer number of pixels, got {value!r}")
        if not isinstance(camera, str):
            raise VFError(f"camera must be a camera's name, got {camera!r}")
        if not (0 < width <= limit_w and 0 < height <= limit_h):
            raise VFError(f"width x height must be within 1..{limit_w} x 1..{limit_h}, got {width} x {height}")
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise VFError(f"unknown camera {camera!r}; available: {', '.join(names)}")
        self.model, self.points = model, np.asarray(curve_points, dtype=np.float64)
        self.width, self.height, self.camera = int(width), int(height), camera
        self.shadows = bool(shadows)
        self._offscreen: mujoco.Renderer | None = None
        self._viewer = None

    def render(self, data: mujoco.MjData, mode: str) -> np.ndarray | None:
        """An (h, w, 3) uint8 image, an (h, w) float depth map [m], or None (human)."""
        if mode == "human":
            return self._render_window(data)
        if self._offscreen is None:
            self._offscreen = mujoco.Renderer(self.model, self.height, self.width)
            # Shadows and reflections cost ~0.9 s a frame in software GL (Mesa
            # llvmpipe), against ~20 ms without; the scene reads fine without.
            self._offscreen.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
            self._offscreen.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.shadows
        r = self._offscreen
        if mode == "depth_array":
            r.enable_depth_rendering()
        else:
            r.disable_depth_rendering()
        r.update_scene(data, camera=self.camera)
        _add_polyline(r.scene, self.points)
        return r.render().copy()

    def _render_window(self, data: mujoco.MjData) -> None:
        import mujoco.viewer

        if self._viewer is None:
            self._viewer = mujoco.viewer.launch_passive(self.model, data, show_left_ui=False, show_right_ui=False)
            with self._viewer.lock():
                self._viewer.user_scn.ngeom = 0
                _add_polyline(self._viewer.user_scn, self.points)
        self._viewer.sync()
        return None

    def close(self) -> None:
        """Release the GL context and close any window."""
        if self._offscreen is not None:
            self._offscreen.close()
            self._offscreen = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
