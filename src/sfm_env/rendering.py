"""Frames of a running simulation (matplotlib Agg): walls, exits, pedestrians coloured by speed
or by contact degree; and ``render_frames_to_video`` (imageio, the ``[video]`` extra)."""
from __future__ import annotations

import numpy as np

from .analysis.contacts import contact_pairs
from .errors import InvalidParameter
from .kernels.ieee_math import norm_of

COLOR_BY = ("speed", "contacts")


def pedestrian_values(*, positions: np.ndarray, velocities: np.ndarray, radii: np.ndarray, color_by: str,
                      periodic_x: float | None = None) -> np.ndarray:
    """Per-pedestrian colour value: speed |v| [m/s] or contact degree (number of overlapping neighbours)."""
    if color_by == "speed":
        return norm_of(velocities[:, 0], velocities[:, 1])
    if color_by == "contacts":
        i, j, _ = contact_pairs(positions=positions, radii=radii, periodic_x=periodic_x)
        return np.bincount(np.r_[i, j], minlength=len(positions)).astype(float)
    raise InvalidParameter(f"color_by must be one of {COLOR_BY}, got {color_by!r}")


def render_frame(*, simulator, color_by: str = "speed", dpi: int = 80, size_inches: float = 6.0) -> np.ndarray:
    """(H, W, 3) uint8 image of the simulator's current state (active pedestrians only)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.figure import Figure

    scene = simulator.scene
    active = simulator.active
    x, v, r = simulator.positions[active], simulator.velocities[active], simulator.radii[active]
    values = pedestrian_values(positions=x, velocities=v, radii=r, color_by=color_by, periodic_x=scene.periodic_x)
    fig = Figure(figsize=(size_inches, size_inches), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if len(scene.walls):
        ax.add_collection(LineCollection(scene.walls, colors="k", linewidths=2))
    if len(scene.obstacles):
        d = 2.0 * scene.obstacles[:, 2]
        ax.add_collection(EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=scene.obstacles[:, :2],
                                            offset_transform=ax.transData, facecolors="0.3", edgecolors="k"))
    if len(scene.exits):
        ax.add_collection(LineCollection(scene.exits, colors="tab:green", linewidths=1, linestyles="dashed"))
    vmax = 2.0 * float(scene.desired_speeds.max(initial=1.0)) if color_by == "speed" else 6.0
    discs = EllipseCollection(2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x, offset_transform=ax.transData,
                              cmap="viridis" if color_by == "speed" else "plasma")
    discs.set_array(values)
    discs.set_clim(0.0, vmax)
    ax.add_collection(discs)
    fig.colorbar(discs, ax=ax, label="speed [m/s]" if color_by == "speed" else "contacts")
    pts = scene.walls.reshape(-1, 2) if len(scene.walls) else x
    lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(f"{scene.name}  t = {simulator.time:.1f} s  out = {simulator.n_evacuated}")
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def show_frame(*, frame: np.ndarray, figure=None):
    """Show a frame in an interactive matplotlib window (``render_mode="human"``); returns the figure."""
    import matplotlib.pyplot as plt

    if figure is None:
        figure = plt.figure()
        figure.add_subplot(1, 1, 1).axis("off")
    ax = figure.axes[0]
    ax.clear()
    ax.imshow(frame)
    ax.axis("off")
    plt.pause(0.001)
    return figure


def render_frames_to_video(frames, path, *, fps: int = 10) -> None:
    """Write (H, W, 3) uint8 frames to ``path`` (.mp4 needs imageio-ffmpeg, .gif works with imageio alone)."""
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise InvalidParameter("writing a video needs imageio: pip install 'sfm_env[video]'") from None
    frames = list(frames)
    if not frames:
        raise InvalidParameter(f"no frames to write to {path}")
    path = str(path)
    if path.endswith(".gif"):
        imageio.mimsave(path, frames, duration=1.0 / fps)
    else:
        try:
            imageio.mimsave(path, frames, fps=fps)
        except (ImportError, ValueError, RuntimeError) as error:
            raise InvalidParameter(f"cannot write {path}: {error} (an .mp4 needs imageio-ffmpeg: "
                                   f"pip install 'sfm_env[video]' imageio-ffmpeg, or use .gif)") from None
