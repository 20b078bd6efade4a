"""``uvms-cosim animate DIR``: the run's motion in 3-D as DIR/motion.mp4 (ffmpeg) or DIR/motion.gif.

Links as capsules (thick lines), boxes as edges, thrust arrows (orange) scaled by force, the CG
(red dot) and its reference (red cross), the end-effector (blue dot) and its reference (blue cross)
with their paths so far, and the simulated time on each frame.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uvms.plant import UvmsError  # noqa: E402

from .drawing import BODY_COLOUR, THRUSTER_COLOUR, line_width_points, setup_3d  # noqa: E402
from .files import partial, save, within_memory  # noqa: E402
from .motion import Motion, bounds  # noqa: E402
from .scene import arrow_segments  # noqa: E402

EE_COLOUR, CG_COLOUR, BASE_COLOUR = "tab:blue", "tab:red", "0.2"


class _Frames:
    """The figure and its artists, updated in place frame by frame (no redraw of the axes' content)."""

    def __init__(self, motion: Motion, size=(8.0, 6.0)):
        self.m = motion
        self.fig = plt.figure(figsize=size)
        self.ax = self.fig.add_subplot(projection="3d")
        box = bounds(motion)
        setup_3d(self.ax, box, margin=0.05, flat=0.35, zoom=1.1)
        self.ax.view_init(elev=25, azim=-125)
        span = float(np.ptp(box, axis=0).max())
        self.arrow = 0.15 * span / motion.thrust_scale  # m per N
        self.head = 0.03 * span  # arrowhead length, m
        first = motion.scene(0)
        self.links = [self.ax.plot([], [], [], color=BODY_COLOUR, solid_capstyle="round",
                                   linewidth=line_width_points(self.ax, c.radius, span))[0] for c in first.capsules]
        self.boxes = self.ax.plot([], [], [], color=BODY_COLOUR, linewidth=1.2)[0]
        self.thrust = self.ax.plot([], [], [], color=THRUSTER_COLOUR, linewidth=2.0)[0]
        self.base = self.ax.plot([], [], [], "s", color=BASE_COLOUR, markersize=6, label="base link origin")[0]
        self.cg = self.ax.plot([], [], [], "o", color=CG_COLOUR, markersize=6, label="CG")[0]
        self.cg_path = self.ax.plot([], [], [], color=CG_COLOUR, linewidth=0.8)[0]
        self.cg_ref = self.ax.plot([], [], [], "x", color=CG_COLOUR, markersize=8, mew=2, label="CG reference")[0]
        self.ee = self.ax.plot([], [], [], "o", color=EE_COLOUR, markersize=5, label="end-effector")[0]
        self.ee_path = self.ax.plot([], [], [], color=EE_COLOUR, linewidth=0.8)[0]
        self.ee_ref = self.ax.plot([], [], [], "x", color=EE_COLOUR, markersize=8, mew=2, label="its reference")[0]
        self.ax.plot([], [], [], color=THRUSTER_COLOUR, linewidth=2.0,
                     label=f"thrust ({motion.thrust_scale:.3g} N = {0.15 * span:.2g} m)")
        self.ax.legend(loc="upper left", fontsize=9)
        self.clock = self.ax.text2D(0.98, 0.02, "", transform=self.ax.transAxes, ha="right", fontsize=11,
                                    family="monospace")
        self.ax.set_title(motion.title, fontsize=10)
        self.cg_trace, self.ee_trace = [], []
        self.fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.95)

    def moving(self) -> list:
        """The artists that change from frame to frame, drawn in this order (body first)."""
        return self.links + [self.boxes, self.thrust, self.cg_path, self.ee_path, self.cg_ref, self.ee_ref, self.base,
                             self.cg, self.ee, self.clock]

    def draw(self, k: int) -> list:
        m, scene = self.m, self.m.scene(k)
        for line, c in zip(self.links, scene.capsules):
            line.set_data_3d(*np.column_stack([c.a, c.b]))
        edges = np.array([p for b in scene.boxes for e in b.edges() for p in (*e, np.full(3, np.nan))]).reshape(-1, 3)
        self.boxes.set_data_3d(*edges.T) if len(edges) else self.boxes.set_data_3d([], [], [])
        if m.thrust is not None:
            segs = np.array([p for (pos, d), f in zip(scene.thrusters, m.thrust[k])
                             for seg in arrow_segments(pos, self.arrow * f * d, self.head)
                             for p in (*seg, np.full(3, np.nan))]).reshape(-1, 3)
            self.thrust.set_data_3d(*segs.T) if len(segs) else self.thrust.set_data_3d([], [], [])
        self.base.set_data_3d(*m.xi[k][0:3, None])
        self.cg_trace.append(scene.cg)
        self.cg.set_data_3d(*scene.cg[:, None])
        self.cg_path.set_data_3d(*np.array(self.cg_trace).T)
        if m.cg_ref is not None:
            self.cg_ref.set_data_3d(*m.cg_ref[k][:, None])
        ee = m.ee(k)
        if ee is not None:
            self.ee_trace.append(ee)
            self.ee.set_data_3d(*ee[:, None])
            self.ee_path.set_data_3d(*np.array(self.ee_trace).T)
        if m.ee_ref is not None:
            self.ee_ref.set_data_3d(*m.ee_ref[k][:, None])
        self.clock.set_text(f"t = {m.t[k]:6.2f} s")
        return []


class _Mp4:
    """Frames (RGBA arrays) piped to ffmpeg as raw video, H.264 out."""

    def __init__(self, path: Path, fps: float, width: int, height: int):
        cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}",
               "-r", f"{fps:g}", "-i", "-", "-an", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
               "-preset", "veryfast", "-pix_fmt", "yuv420p", "-f", "mp4", str(path)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def write(self, rgba: np.ndarray) -> None:
        self.proc.stdin.write(rgba.tobytes())

    def close(self) -> None:
        _, err = self.proc.communicate()
        if self.proc.returncode:
            raise UvmsError(f"ffmpeg failed: {' '.join(err.decode(errors='replace').split())[:300]}")


class _Gif:
    """Frames quantised to the first frame's palette (steady colours, small file), written at the end."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps, self.frames, self.palette = path, fps, [], None

    def write(self, rgba: np.ndarray) -> None:
        from PIL import Image
        image = Image.fromarray(np.ascontiguousarray(rgba[:, :, :3]))
        if self.palette is None:
            self.palette = image.quantize(colors=255)
        self.frames.append(image.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        self.frames[0].save(self.path, format="GIF", save_all=True, append_images=self.frames[1:],
                            duration=int(round(1000 / self.fps)), loop=0)


def animate(motion: Motion, out_dir: str | Path, fps: float = 10.0, fmt: str = "auto", dpi: int = 80,
            progress=None) -> Path:
    """Write OUT/motion.mp4 (when ``fmt`` is mp4, or auto and ffmpeg is on the PATH) or OUT/motion.gif.
    The axes are drawn once; each frame redraws only the moving artists on that background (blitting).
    ``progress(done, total)`` is called after each frame."""
    if fmt not in ("auto", "gif", "mp4"):
        raise UvmsError(f"--format: gif, mp4 or auto (got {fmt!r})")
    ffmpeg = shutil.which("ffmpeg") is not None
    if fmt == "mp4" and not ffmpeg:
        raise UvmsError("--format mp4: ffmpeg is not on the PATH (install it, or use --format gif)")
    mp4 = fmt == "mp4" or (fmt == "auto" and ffmpeg)
    path = Path(out_dir) / ("motion.mp4" if mp4 else "motion.gif")
    frames = _Frames(motion)
    frames.fig.set_dpi(dpi)
    canvas = frames.fig.canvas
    moving = frames.moving()
    for artist in moving:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(frames.fig.bbox)
    width, height = canvas.get_width_height()
    try:
        if not mp4:  # a GIF holds every frame until it is written: one byte a pixel each
            within_memory(len(motion.t), width * height, "frames", "--fps (a GIF keeps its frames)")
        with partial(path) as temporary:  # written beside, renamed at the end
            sink = _Mp4(temporary, fps, width, height) if mp4 else _Gif(temporary, fps)
            try:
                for k in range(len(motion.t)):
                    frames.draw(k)
                    canvas.restore_region(background)
                    for artist in moving:
                        frames.ax.draw_artist(artist)
                    sink.write(np.asarray(canvas.buffer_rgba()))
                    if progress is not None:
                        progress(k + 1, len(motion.t))
                sink.close()
            except BaseException:
                if mp4 and sink.proc.poll() is None:  # no ffmpeg left behind writing the partial file
                    sink.proc.kill()
                    sink.proc.wait()
                raise
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    finally:
        plt.close(frames.fig)
    return path


def still(motion: Motion, t: float, path: str | Path, dpi: int = 100) -> Path:
    """One frame (the one nearest simulated time ``t``) as a PNG, its paths traced up to it."""
    if not (math.isfinite(t) and motion.t[0] <= t <= motion.t[-1]):
        raise UvmsError(f"--still: T must be a time of the run, {motion.t[0]:g} to {motion.t[-1]:g} s (got {t:g})")
    frames = _Frames(motion)
    k_end = int(np.argmin(np.abs(motion.t - t)))
    for k in range(k_end + 1):
        frames.draw(k)
    return save(frames.fig, Path(path), dpi=dpi)
