"""Preview video (MP4, H.264 through imageio-ffmpeg) and a poster PNG, rendered offscreen with
matplotlib's Agg backend (no display needed): the domain box, obstacles, fibers as dark lines,
tracers as points coloured by speed with a colour bar, and the simulated time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path
from .frame import Frame

MAX_TRACERS_DRAWN = 20000


class Renderer:
    def __init__(self, size: tuple[float, float, float], obstacles: Sequence[dict[str, Any]], speed_max: float,
                 pixels: tuple[int, int] = (960, 540), title: str = "") -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        w, h = (int(pixels[0]) // 2 * 2, int(pixels[1]) // 2 * 2)  # H.264 needs even sizes
        self.dpi = 100
        self.fig = Figure(figsize=(w / self.dpi, h / self.dpi), dpi=self.dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.size = size
        self.obstacles = obstacles
        self.speed_max = speed_max if speed_max > 0 else 1.0
        self.title = title
        self.pixels = (w, h)

    def render(self, f: Frame) -> np.ndarray:
        """The frame as an RGB uint8 image (h, w, 3)."""
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        fig = self.fig
        fig.clear()
        ax: Any = fig.add_axes((0.0, 0.0, 0.85, 0.92), projection="3d")
        lx, ly, lz = self.size
        ax.set_xlim(0, lx)
        ax.set_ylim(0, ly)
        ax.set_zlim(0, lz)
        ax.set_box_aspect((lx, ly, lz))
        ax.view_init(elev=22, azim=-60)
        ax.set_xlabel("x (m)", fontsize=7)
        ax.set_ylabel("y (m)", fontsize=7)
        ax.set_zlabel("z (m)", fontsize=7)
        ax.tick_params(labelsize=6)
        # Domain edges.
        for a in (0, lx):
            for b in (0, ly):
                ax.plot([a, a], [b, b], [0, lz], color="0.6", lw=0.6)
        for a in (0, lx):
            for c in (0, lz):
                ax.plot([a, a], [0, ly], [c, c], color="0.6", lw=0.6)
        for b in (0, ly):
            for c in (0, lz):
                ax.plot([0, lx], [b, b], [c, c], color="0.6", lw=0.6)
        for o in self.obstacles:
            if o["type"] == "sphere":
                c, r = o["center"], o["radius"]
                uu, vv = np.mgrid[0 : 2 * np.pi : 20j, 0 : np.pi : 10j]
                ax.plot_wireframe(c[0] + r * np.cos(uu) * np.sin(vv), c[1] + r * np.sin(uu) * np.sin(vv),
                                  c[2] + r * np.cos(vv), color="0.45", lw=0.4)
            else:
                lo, hi = o["min"], o["max"]
                xs, ys, zs = np.meshgrid([lo[0], hi[0]], [lo[1], hi[1]], [lo[2], hi[2]], indexing="ij")
                ax.scatter(xs.ravel(), ys.ravel(), zs.ravel(), color="0.45", s=4)
                for i in (0, 1):
                    for j in (0, 1):
                        ax.plot([lo[0], hi[0]], [(lo[1], hi[1])[i]] * 2, [(lo[2], hi[2])[j]] * 2, color="0.45", lw=0.8)
                        ax.plot([(lo[0], hi[0])[i]] * 2, [lo[1], hi[1]], [(lo[2], hi[2])[j]] * 2, color="0.45", lw=0.8)
                        ax.plot([(lo[0], hi[0])[i]] * 2, [(lo[1], hi[1])[j]] * 2, [lo[2], hi[2]], color="0.45", lw=0.8)
        norm = Normalize(0.0, self.speed_max)
        cmap = colormaps["viridis"]
        tp = np.asarray(f.tracer_positions).reshape(-1, 3)
        if len(tp):
            sel = slice(None) if len(tp) <= MAX_TRACERS_DRAWN else slice(None, None, len(tp) // MAX_TRACERS_DRAWN + 1)
            ax.scatter(tp[sel, 0], tp[sel, 1], tp[sel, 2], c=np.asarray(f.tracer_speeds)[sel], cmap=cmap, norm=norm,
                       s=0.6, alpha=0.7, linewidths=0, depthshade=False)
        fp = np.asarray(f.fiber_positions).reshape(-1, 3)
        off = np.asarray(f.fiber_offsets)
        for k in range(len(off) - 1):
            seg = fp[off[k] : off[k + 1]]
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="#c2410c", lw=1.6, solid_capstyle="round")
        cax = fig.add_axes((0.87, 0.15, 0.02, 0.65))
        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax)
        cb.set_label("tracer speed (m/s)", fontsize=8)
        cb.ax.tick_params(labelsize=7)
        fig.text(0.02, 0.95, f"{self.title}   t = {f.time:7.3f} s   (step {f.step})", fontsize=10, family="monospace")
        self.canvas.draw()
        buf = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(buf[:, :, :3])


def write_video(mp4: Path, poster: Path, frames: Sequence[Frame], fps: float, renderer: Renderer) -> list[Path]:
    """Render every frame into ``mp4`` and the last one into ``poster`` (both atomically)."""
    import imageio.v2 as imageio

    out = []
    with atomic_path(mp4) as tmp:
        w = imageio.get_writer(str(tmp), format="FFMPEG", fps=max(1.0, min(fps, 60.0)), codec="libx264",
                               quality=7, pixelformat="yuv420p", macro_block_size=1)
        try:
            for f in frames:
                w.append_data(renderer.render(f))
        finally:
            w.close()
    out.append(mp4)
    with atomic_path(poster) as tmp:
        imageio.imwrite(str(tmp), renderer.render(frames[-1]), format="PNG")
    out.append(poster)
    return out
