"""Low-resolution skeleton renders for reports and notebooks (matplotlib Agg, no display).

Orthographic views side by side, front (x-y) and side (z-y) by default, Y up: cheap to
draw, and gestures read clearly in them. Video frames are rasterised with PIL (a matplotlib
redraw per frame costs ~0.1 s); PNG strips use matplotlib.

- :func:`render_skeleton`: positions (T, J, 3) -> MP4 (imageio-ffmpeg, optional audio muxed
  in) or GIF.
- :func:`render_strip`: K evenly spaced frames in one PNG.
- :func:`render_motion`: the same from MotionFormat vectors (T, D).
"""

from __future__ import annotations

import logging
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.audio.wav import write_wav
from proact.core.constants import FPS
from proact.errors import DataError, MotionError

log = logging.getLogger(__name__)

_VIEWS = {"front": (0, 1), "side": (2, 1), "top": (0, 2)}
_LEFT_COLOR, _RIGHT_COLOR, _MID_COLOR = "#1f77b4", "#d62728", "#444444"


def _check_positions(positions: Any, parents: Sequence[int]) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[-1] != 3:
        raise MotionError(None, f"positions must be (T, J, 3), got {p.shape}")
    if p.shape[1] != len(parents):
        raise MotionError(None, f"positions have {p.shape[1]} joints but parents lists {len(parents)}")
    if p.shape[0] == 0:
        raise MotionError(None, "positions have no frames (a BVH with Frames: 0?): nothing to render")
    if not np.all(np.isfinite(p)):
        raise MotionError(None, "positions contain NaN/Inf; refusing to render")
    return p


def joint_side(name: str) -> str:
    """'left', 'right' or 'mid' for a joint name, after any ``prefix:`` (``mixamorig:LeftArm``)
    and for the ``Left``/``left_``/``L_``/``l_`` and ``LHipJoint``-style conventions."""
    n = name.rsplit(":", 1)[-1]
    low = n.lower()
    if (
        low.startswith("left")
        or n.startswith(("L_", "l_", "L.", "l."))
        or (len(n) > 1 and n[0] == "L" and n[1].isupper())
    ):
        return "left"
    if (
        low.startswith("right")
        or n.startswith(("R_", "r_", "R.", "r."))
        or (len(n) > 1 and n[0] == "R" and n[1].isupper())
    ):
        return "right"
    return "mid"


def _bone_colors(parents: Sequence[int], names: Sequence[str] | None) -> list[str]:
    table = {"left": _LEFT_COLOR, "right": _RIGHT_COLOR, "mid": _MID_COLOR}
    return [table[joint_side(names[j]) if names else "mid"] for j in range(len(parents))]


def render_side_by_side(
    out_path: str | Path, human_pos: Any, human_parents: Sequence[int], robot_pos: Any,
    robot_parents: Sequence[int], frames: Sequence[int], *, human_names: Sequence[str] | None = None,
    robot_names: Sequence[str] | None = None, title: str = "", dpi: int = 80,
) -> Path:  # fmt: skip
    """PNG: per chosen frame, the human (left) and the G1 (right), front and side view.

    Positions (T,J,3) / (T,B,3) in robot axes (x forward, y left, z up), metres. Each
    figure is drawn relative to its own root's ground point (a walking clip stays framed)
    and the human is scaled to the G1's standing height for display, so a file in odd
    units is not a dot. Left bones blue, right red (prefixed names too)."""
    require("matplotlib", "skeleton rendering")
    from matplotlib.figure import Figure

    hp = _check_positions(human_pos, human_parents)
    rp = _check_positions(robot_pos, robot_parents)
    idx = list(frames)
    if not idx:
        raise MotionError(None, "no frames to render")
    bad = [i for i in idx if not (0 <= i < min(len(hp), len(rp)))]
    if bad:
        raise MotionError(None, f"render frames {bad} outside the clip of {min(len(hp), len(rp))} frames")
    h_height = float(np.ptp(hp[:, :, 2], axis=1).max())
    r_height = float(np.ptp(rp[:, :, 2], axis=1).max())
    scale = r_height / h_height if h_height > 1e-9 else 1.0
    fig = Figure(figsize=(2.2 * len(idx), 4.4), dpi=dpi)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.02, top=0.88, wspace=0.02, hspace=0.08)
    fig.suptitle(f"{title}  human (left, x{scale:.2g}) | G1 (right); row 1 front, row 2 side", fontsize=8)
    for row, (ax_u, lab) in enumerate(((1, "front"), (0, "side"))):
        for n, t in enumerate(idx):
            ax = fig.add_subplot(2, len(idx), row * len(idx) + n + 1)
            for pos, parents, names, dx in ((hp[t] * scale, human_parents, human_names, -0.45),
                                            (rp[t], robot_parents, robot_names, 0.45)):  # fmt: skip
                c = pos - np.array([pos[0, 0], pos[0, 1], pos[:, 2].min()])
                # front: seen from ahead, the figure's left (+y) on the viewer's right
                u = c[:, 1] if ax_u == 1 else c[:, 0]
                colors = _bone_colors(parents, names)
                for j, p in enumerate(parents):
                    if p >= 0:
                        ax.plot(
                            [u[p] + dx, u[j] + dx],
                            [c[p, 2], c[j, 2]],
                            color=colors[j],
                            lw=1.6,
                            solid_capstyle="round",
                        )
            ax.set_xlim(-1.0, 1.0)
            ax.set_ylim(-0.05, max(r_height, 1.0) * 1.08)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"frame {t}", fontsize=7, pad=2)
            elif n == 0:
                ax.set_ylabel(lab, fontsize=7)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


class _Canvas:
    """Per-frame rasteriser for videos: PIL line drawing, ~100x cheaper per frame than a
    matplotlib redraw, so a 5 s clip renders in well under a second."""

    def __init__(
        self,
        pos: np.ndarray,
        parents: Sequence[int],
        names: Sequence[str] | None,
        views: Sequence[str],
        size: tuple[float, float],
        dpi: int,
        title: str | None,
    ) -> None:
        require("PIL", "skeleton rendering")
        for v in views:
            if v not in _VIEWS:
                raise ValueError(f"unknown view {v!r}; choose from {sorted(_VIEWS)}")
        self.parents, self.views, self.title = list(parents), list(views), title
        w, h = int(size[0] * dpi), int(size[1] * dpi)
        self.w, self.h = w - w % 2, h - h % 2  # even sizes: H.264 with yuv420p needs them
        self.top = 14 if title else 2
        self.panel = min(self.w // len(views), self.h - self.top - 12)
        self.colors = [tuple(int(c[i : i + 2], 16) for i in (1, 3, 5)) for c in _bone_colors(parents, names)]
        lo, hi = pos.reshape(-1, 3).min(0), pos.reshape(-1, 3).max(0)
        self.centre = (lo + hi) / 2
        self.half = max(float((hi - lo).max()) / 2, 0.1) * 1.08
        self.floor = lo[1]
        self.lw = max(2, self.panel // 60)

    def _xy(self, p: np.ndarray, k: int, ix: int, iy: int) -> np.ndarray:
        s = self.panel / (2 * self.half)
        x0 = k * (self.w // len(self.views)) + (self.w // len(self.views) - self.panel) // 2
        u = x0 + (p[..., ix] - self.centre[ix] + self.half) * s
        v = self.top + (self.centre[iy] + self.half - p[..., iy]) * s
        return np.stack([u, v], -1)

    def draw(self, frame: np.ndarray, label: str = "") -> np.ndarray:
        from PIL import Image, ImageDraw

        img = Image.new("RGB", (self.w, self.h), (255, 255, 255))
        d = ImageDraw.Draw(img)
        if self.title:
            d.text((4, 1), self.title, fill=(0, 0, 0))
        for k, v in enumerate(self.views):
            ix, iy = _VIEWS[v]
            d.text((k * (self.w // len(self.views)) + 4, self.top), v, fill=(120, 120, 120))
            if iy == 1:
                fy = self._xy(np.array([0.0, self.floor, 0.0]), k, 0, 1)[1]
                x0 = k * (self.w // len(self.views))
                d.line(
                    [(x0 + 4, fy), (x0 + self.w // len(self.views) - 4, fy)], fill=(190, 190, 190), width=1
                )
            uv = self._xy(frame, k, ix, iy)
            for j, p in enumerate(self.parents):
                if p >= 0:
                    d.line([tuple(uv[p]), tuple(uv[j])], fill=self.colors[j], width=self.lw)
        d.text((4, self.h - 11), label, fill=(0, 0, 0))
        return np.asarray(img)


def _ffmpeg() -> str:
    iio_ffmpeg = require("imageio_ffmpeg", "MP4 rendering")
    return str(iio_ffmpeg.get_ffmpeg_exe())


def _write_silent_mp4(iio: Any, path: Path, frames: list[np.ndarray], rate: float) -> Path:
    """``frames`` as an H.264 MP4 without sound at ``rate`` frames per second."""
    writer = iio.v2.get_writer(
        path,
        format="FFMPEG",
        fps=rate,
        codec="libx264",
        quality=6,
        macro_block_size=1,
        ffmpeg_log_level="error",
        pixelformat="yuv420p",
    )
    try:
        for f in frames:
            writer.append_data(f)
    finally:
        writer.close()
    return path


def render_skeleton(
    positions: Any,
    parents: Sequence[int],
    out_path: str | Path,
    audio: np.ndarray | None = None,
    sr: int | None = None,
    fps: float = FPS,
    names: Sequence[str] | None = None,
    title: str | None = None,
    views: Sequence[str] = ("front", "side"),
    size: tuple[float, float] = (4.0, 2.4),
    dpi: int = 80,
    stride: int = 1,
) -> Path:
    """Render ``positions (T, J, 3)`` (metres, Y up) to ``out_path`` (.mp4 or .gif).

    ``audio`` (N,) or (C, N) at ``sr`` is muxed into an MP4 (AAC); for a GIF it is ignored
    with a warning. ``names`` colours left/right bones; ``stride`` keeps every k-th frame
    (the playback rate drops accordingly, so timing stays true).
    """
    out = Path(out_path)
    ext = out.suffix.lower()
    if ext not in (".mp4", ".gif"):
        raise ValueError(f"render_skeleton writes .mp4 or .gif, not {out.name!r}")
    pos = _check_positions(positions, parents)[:: max(1, int(stride))]
    rate = fps / max(1, int(stride))
    canvas = _Canvas(pos, parents, names, views, size, dpi, title)
    frames = [canvas.draw(f, f"{i * max(1, int(stride)) / fps:5.2f} s") for i, f in enumerate(pos)]
    out.parent.mkdir(parents=True, exist_ok=True)
    iio = require("imageio", "skeleton rendering")
    if ext == ".gif":
        if audio is not None:
            log.warning("%s: a GIF has no sound track; audio ignored", out)
        iio.v2.mimwrite(out, frames, format="GIF", duration=1.0 / rate, loop=0)
        return out
    with tempfile.TemporaryDirectory() as tmp:
        silent = _write_silent_mp4(iio, Path(tmp) / "video.mp4", frames, rate)
        if audio is None:
            silent.replace(out)
            return out
        if sr is None:
            raise ValueError("audio needs its sample rate sr")

        wav = write_wav(Path(tmp) / "audio.wav", np.asarray(audio, dtype=np.float64), int(sr))
        cmd = [
            _ffmpeg(),
            "-y",
            "-loglevel",
            "error",
            "-i",
            str(silent),
            "-i",
            str(wav),
            "-c:v",
            "copy",
            "-c:a",
            "aac",
            "-b:a",
            "96k",
            "-shortest",
            str(out),
        ]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise DataError(out, f"ffmpeg could not mux the audio: {res.stderr.strip()[-300:]}")
    return out


def render_strip(
    positions: Any,
    parents: Sequence[int],
    out_path: str | Path,
    k: int = 6,
    fps: float = FPS,
    names: Sequence[str] | None = None,
    title: str | None = None,
    frames: Sequence[int] | None = None,
    view: str = "front",
    height: float = 2.0,
    dpi: int = 80,
) -> Path:
    """``k`` evenly spaced frames (or the given ``frames``) of one view side by side in a PNG."""
    require("matplotlib", "skeleton rendering")
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    pos = _check_positions(positions, parents)
    idx = (
        list(frames)
        if frames is not None
        else np.linspace(0, len(pos) - 1, max(1, k)).round().astype(int).tolist()
    )
    if any(i < 0 or i >= len(pos) for i in idx):
        raise ValueError(f"frames must lie in [0, {len(pos)})")
    ix, iy = _VIEWS[view]
    colors = _bone_colors(parents, names)
    lo, hi = pos.reshape(-1, 3).min(0), pos.reshape(-1, 3).max(0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 0.1) * 1.08
    fig = Figure(figsize=(height * 0.8 * len(idx), height + (0.25 if title else 0)), dpi=dpi)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.02, top=0.85 if title else 0.92, wspace=0.02)
    if title:
        fig.suptitle(title, fontsize=8)
    for n, i in enumerate(idx):
        ax = fig.add_subplot(1, len(idx), n + 1)
        for j, p in enumerate(parents):
            if p >= 0:
                ax.plot(
                    [pos[i, p, ix], pos[i, j, ix]],
                    [pos[i, p, iy], pos[i, j, iy]],
                    color=colors[j],
                    lw=2.0,
                    solid_capstyle="round",
                )
        ax.set_xlim(centre[ix] - half, centre[ix] + half)
        ax.set_ylim(centre[iy] - half, centre[iy] + half)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{i / fps:.2f} s", fontsize=7, pad=2)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


def render_motion(x: Any, motion_format: Any, out_path: str | Path, strip: bool = False, **kw: Any) -> Path:
    """Render MotionFormat vectors ``(T, D)`` (a MotionFormat or its dict) as video or strip."""
    if isinstance(motion_format, dict):
        from proact.motion.representation import MotionFormat

        motion_format = MotionFormat.from_dict(motion_format)
    pos = motion_format.positions(np.asarray(x, dtype=np.float64))
    sk = motion_format.skeleton
    kw.setdefault("names", sk.names)
    fn = render_strip if strip else render_skeleton
    return fn(pos, sk.parents, out_path, **kw)
