"""Record a backend's motion from a world camera as an MP4 video (H.264, through imageio-ffmpeg).

:class:`VideoRecorder` hooks into :meth:`ArmBackend.add_step_callback` and renders a frame whenever
the simulated clock passes the next frame time, so the video plays in simulated real time whatever
the backend's speed.
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from robot.world import VIEW_CAMERA


class VideoRecorder:
    """Frames of ``camera`` at ``fps`` [Hz] of simulated time, written to ``path`` (.mp4).

    Use as a context manager, or call :meth:`close` to finish the file. ``width`` and ``height`` [px]
    must be multiples of 16 (the H.264 macro block).
    """

    def __init__(self, backend, path: str | Path, camera: str = VIEW_CAMERA, fps: float = 30.0,
                 width: int = 640, height: int = 480):
        import imageio_ffmpeg  # the video writer; imported here so the backends do not need it

        if width % 16 or height % 16:
            raise ValueError(f"video size must be a multiple of 16 px, got {width}x{height}")
        self.backend = backend
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.camera = camera
        self.fps = float(fps)
        self.frames = 0
        self.render_s = 0.0  # [s] wall time spent rendering and encoding
        self._renderer = mujoco.Renderer(backend.model, height, width)
        self._writer = imageio_ffmpeg.write_frames(str(self.path), (width, height), fps=self.fps, codec="libx264",
                                                   pix_fmt_out="yuv420p", quality=7, macro_block_size=16,
                                                   ffmpeg_log_level="error")
        self._writer.send(None)
        self._t_next = backend.time_s
        self._remove = backend.add_step_callback(self._on_step)
        self._capture()

    def _capture(self) -> None:
        t0 = time.perf_counter()
        self._renderer.update_scene(self.backend.data, camera=self.camera)
        frame = np.ascontiguousarray(self._renderer.render())
        self._writer.send(frame)
        self.frames += 1
        self._t_next += 1.0 / self.fps
        self.render_s += time.perf_counter() - t0

    def _on_step(self, backend) -> None:
        while backend.time_s + 1e-9 >= self._t_next:
            self._capture()

    def close(self) -> Path:
        """Stop recording and finish the file; returns its path."""
        if self._writer is not None:
            self._remove()
            self._writer.close()
            self._renderer.close()
            self._writer = None
        return self.path

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
