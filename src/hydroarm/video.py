"""Headless video of an episode: MuJoCo's renderer under OSMesa, written by mediapy.

Set ``MUJOCO_GL=osmesa`` before MuJoCo is imported (the ``hydroarm`` command does);
Debian's ``libosmesa6`` and ``ffmpeg`` must be installed (``make`` installs them).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import mujoco
import numpy as np

from hydroarm.outputs import atomic_path

#: Colour of the desired path in the scene (RGBA).
PATH_RGBA = (0.15, 0.95, 0.35, 0.9)


class RenderError(RuntimeError):
    """Rendering or video encoding is not possible here (no OpenGL, no ffmpeg)."""


def path_markers(
    points: np.ndarray, *, radius: float = 0.006, name: str = "path"
) -> Callable[[mujoco.MjSpec], None]:
    """An ``MjSpec`` edit drawing a polyline through ``points`` (N, 3) [m, base frame].

    Its geoms are named ``{name}_{i}``.

    The segments are capsules on the world body with no collision and no mass, so
    they change nothing in the dynamics.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise ValueError(f"points must have shape (N >= 2, 3), got {pts.shape}")

    def edit(spec: mujoco.MjSpec) -> None:
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
            if np.linalg.norm(b - a) < 1e-9:
                continue
            spec.worldbody.add_geom(
                name=f"{name}_{i}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*a, *b],
                size=[radius, 0, 0],
                rgba=list(PATH_RGBA),
                contype=0,
                conaffinity=0,
                group=1,
                mass=0.0,
            )

    return edit


def render_frames(
    model: mujoco.MjModel,
    time: np.ndarray,
    qpos: np.ndarray,
    *,
    fps: float = 20.0,
    width: int = 480,
    height: int = 360,
    camera: str = "front",
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Render the recorded joint angles at ``fps`` frames per simulated second.

    Args:
        model: the plant model the episode ran on (with path markers, if wanted).
        time: (N,) sample times [s], increasing.
        qpos: (N, nq) joint angles [rad] at those times.
        fps: frames per second of simulated time.
        width: frame width [px].
        height: frame height [px].
        camera: camera name in the scene.
        progress: called with 1 per frame.

    Returns:
        (F, height, width, 3) uint8 frames.
    """
    time = np.asarray(time, dtype=float)
    qpos = np.asarray(qpos, dtype=float)
    if time.ndim != 1 or qpos.shape != (len(time), model.nq):
        raise ValueError(
            f"time (N,) and qpos (N, {model.nq}) expected, got {time.shape}, {qpos.shape}"
        )
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - any GL failure means no rendering here
        raise RenderError(
            f"cannot create an OpenGL context ({exc}); install Debian's libosmesa6 and set "
            "MUJOCO_GL=osmesa"
        ) from exc
    frames = []
    try:
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = 1
        opt.sitegroup[:] = 0
        for t in np.arange(time[0], time[-1] + 1e-9, 1.0 / fps):
            k = min(int(np.searchsorted(time, t - 1e-9)), len(time) - 1)
            data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera=camera, scene_option=opt)
            # shadows and reflections cost most of a software-rendered frame
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            frames.append(renderer.render().copy())
            if progress is not None:
                progress(1)
    finally:
        renderer.close()
    return np.array(frames)


def write_video(path: str | os.PathLike[str], frames: np.ndarray, *, fps: float = 20.0) -> None:
    """Write ``frames`` (F, H, W, 3) uint8 to an MP4 at ``path``, atomically."""
    import mediapy

    try:
        with atomic_path(path) as tmp:
            mediapy.write_video(tmp, frames, fps=fps)
    except (RuntimeError, OSError) as exc:
        raise RenderError(f"cannot write {path}: {exc} (is Debian's ffmpeg installed?)") from exc
