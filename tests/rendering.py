"""Test helper: whether this process can make an OpenGL context for MuJoCo's renderer."""

from __future__ import annotations

import os


def gl_unavailable() -> str | None:
    """Why no OpenGL context can be made here (None: it can)."""
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        mujoco.Renderer(model, height=8, width=8).close()
    except Exception as exc:  # noqa: BLE001 - any GL failure
        return f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {exc}"
    return None
