"""Optional MP4 video of a replay: a stick figure of the robot, rendered offscreen.

The scene has no visual geometry (:mod:`~gaitfix.replay.scene` drops the
URDF's meshes so any URDF works), so :func:`add_stick_figure` draws one
capsule from every body's origin to each child's, plus the sole boxes: massless
and colliding with nothing, they change neither the dynamics nor the contacts.
:class:`VideoRecorder` renders a camera tracking the root body at ``fps`` and
encodes H.264 through ``imageio-ffmpeg`` (``pip install gaitfix[video]``).

Offscreen rendering needs an OpenGL context without a display: MuJoCo reads
``MUJOCO_GL`` when it is first imported, so the command line sets it to
``egl`` (unless already set, e.g. to ``osmesa``) before importing MuJoCo.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from gaitfix.errors import InputError
from gaitfix.io.atomic import atomic_path, cannot_write

LIMB_RADIUS = 0.015
"""[m] Radius of the stick figure's capsules."""
FPS = 30
"""[1/s] Frames per second of the video."""
SIZE = (480, 640)
"""(height, width) [px] of the video."""


def add_stick_figure(spec: mujoco.MjSpec) -> None:
    """Add a visual-only capsule from each body of ``spec`` to each of its children (before compiling)."""
    spec.compiler.discardvisual = False  # the URDF importer's default drops geoms that collide with nothing
    for body in spec.bodies:
        parent = body.parent
        if parent is None or parent == spec.worldbody or parent.name == spec.worldbody.name:
            continue
        offset = np.asarray(body.pos, dtype=float)
        shape = dict(contype=0, conaffinity=0, mass=0.0, group=1, rgba=[0.25, 0.45, 0.8, 1.0])
        if np.linalg.norm(offset) < 1e-6:
            parent.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.5 * LIMB_RADIUS, 0, 0], **shape)
        else:
            parent.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[LIMB_RADIUS, 0, 0],
                            fromto=[0.0, 0.0, 0.0, *offset], **shape)
    spec.worldbody.add_light(pos=[0.0, 0.0, 4.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)


class VideoRecorder:
    """Frames of a replay at :data:`FPS`, written to an MP4 file by :meth:`close`."""

    def __init__(self, model: mujoco.MjModel, path, root_body: int):
        """Args: the scene's compiled ``model`` (with :func:`add_stick_figure`), the output ``path``, the
        body the camera follows.

        Raises:
            InputError: the path is not an ``.mp4``, imageio-ffmpeg is not installed, or there is no
                offscreen OpenGL context (MUJOCO_GL).
        """
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise InputError(f"--video {path}: the video is written as MP4; give a file name ending in .mp4")
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise InputError("--video needs imageio-ffmpeg: pip install 'gaitfix[video]'") from None
        try:
            self.renderer = mujoco.Renderer(model, *SIZE)
        except Exception as error:  # MuJoCo raises plain exceptions for missing GL back-ends
            raise InputError(f"--video: MuJoCo cannot render offscreen ({error}); set MUJOCO_GL=egl or "
                             "MUJOCO_GL=osmesa (with the library installed)") from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = root_body
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 2.2, 135.0, -10.0
        self.camera.lookat[:] = 0.0
        self.frames: list[np.ndarray] = []
        self.next_time = 0.0

    def record(self, t: float, data: mujoco.MjData) -> None:
        """Render a frame when ``t`` [s] (time since the pattern started) reaches the next frame time."""
        if t + 1e-9 < self.next_time:
            return
        self.renderer.update_scene(data, camera=self.camera)
        self.frames.append(self.renderer.render().copy())
        self.next_time += 1.0 / FPS

    def close(self) -> Path:
        """Encode the frames to :attr:`path` (atomically, with the command's other outputs:
        :func:`~gaitfix.io.atomic.atomic_path`; its folder created); returns it.

        Raises:
            InputError: ``PATH: cannot write: <reason>``.
        """
        import imageio_ffmpeg

        self.renderer.close()
        height, width = SIZE
        with atomic_path(self.path, ".mp4") as temp:
            try:
                writer = imageio_ffmpeg.write_frames(str(temp), (width, height), fps=FPS, macro_block_size=16,
                                                     output_params=["-loglevel", "error"])
                writer.send(None)
                for frame in self.frames:
                    writer.send(np.ascontiguousarray(frame))
                writer.close()
            except OSError as error:  # ffmpeg could not write (a full disk: a broken pipe)
                raise cannot_write(self.path, error) from None
        return self.path
