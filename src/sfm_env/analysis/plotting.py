"""Figures of the paper's measurements. matplotlib is imported lazily, inside each function.

Every function draws on ``ax`` (a new figure is made with ``matplotlib.figure.Figure``, which
needs no display or pyplot state, when ``ax`` is None) and returns the Axes.
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np

from .contacts import NODE_INDEX, as_positions, as_radii
from .flow import jamarat_reference
from ..kernels.ieee_math import norm_of

Segment = tuple[tuple[float, float], tuple[float, float]]


def _axes(ax):
    """Return ``ax``, or the Axes of a new standalone (pyplot-free, Agg-safe) figure."""
    if ax is not None:
        return ax
    try:
        from matplotlib.figure import Figure
    except ImportError as error:  # pragma: no cover - matplotlib is a core dependency
        raise ImportError("plotting needs matplotlib: pip install matplotlib") from error
    return Figure(figsize=(6.0, 5.0)).add_subplot()


def plot_contact_network(
    *,
    positions: np.ndarray,
    radii: float | np.ndarray,
    graph: nx.Graph,
    walls: Sequence[Segment] = (),
    ax=None,
    color_by: str = "degree",
):
    """Contact-network snapshot as in the paper's network figures.

    Disks of radius R_i coloured by ``color_by`` (``"degree"``: number of contacts, or the
    name of a numeric node attribute of ``graph``), with a colorbar; contact edges as black
    lines between centres (an edge across the periodic boundary is drawn only if its length
    is below 4 max(R), i.e. not across the whole box); walls as thick grey segments; equal
    aspect. Node rows come from the graph's ``NODE_INDEX`` attribute (default: the node).
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    positions = as_positions(positions)
    radii = as_radii(radii, n_pedestrians=positions.shape[0])
    ax = _axes(ax)
    row_of = {node: data.get(NODE_INDEX, node) for node, data in graph.nodes(data=True)}
    values = np.zeros(positions.shape[0])
    for node, row in row_of.items():
        if color_by == "degree":
            values[row] = graph.degree[node]
        else:
            values[row] = graph.nodes[node][color_by]
    disks = PatchCollection(
        [Circle((x, y), r) for (x, y), r in zip(positions, radii)],
        cmap="viridis",
        edgecolor="k",
        linewidth=0.3,
    )
    disks.set_array(values)
    ax.add_collection(disks)
    ax.figure.colorbar(disks, ax=ax, label=color_by)

    segments = [(positions[row_of[a]], positions[row_of[b]]) for a, b in graph.edges()]
    reach = 4.0 * float(radii.max()) if radii.size else 0.0
    segments = [s for s in segments if norm_of(*(s[1] - s[0])) < reach]
    if segments:
        ax.add_collection(LineCollection(segments, colors="k", linewidths=0.8))
    if walls:
        ax.add_collection(LineCollection(list(walls), colors="0.3", linewidths=2.5))

    points = [positions] + [np.asarray(w, dtype=float) for w in walls]
    everything = np.concatenate(points) if positions.size or walls else np.zeros((1, 2))
    margin = float(radii.max()) if radii.size else 0.5
    ax.set_xlim(everything[:, 0].min() - margin, everything[:, 0].max() + margin)
    ax.set_ylim(everything[:, 1].min() - margin, everything[:, 1].max() + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def plot_velocity_profile(
    *, bin_centres: np.ndarray, mean_vx: np.ndarray, ax=None, label: str | None = None
):
    """Velocity profile <v_x>(y) (paper Fig. vx_profile): y [m] on x, <v_x> [m/s] on y."""
    ax = _axes(ax)
    ax.plot(bin_centres, mean_vx, marker="o", label=label)
    ax.set_xlabel("y (m)")
    ax.set_ylabel(r"$\langle v_x \rangle$ (m/s)")
    if label is not None:
        ax.legend()
    return ax


def plot_fundamental_diagram(
    *,
    density: np.ndarray,
    flow: np.ndarray,
    ax=None,
    label: str | None = None,
    reference: bool = True,
):
    """Flow J [p/(m s)] against density [p/m^2], with the approximate Jamarat curve if asked."""
    ax = _axes(ax)
    ax.plot(density, flow, marker="o", label=label)
    if reference:
        reference_density, reference_flow = jamarat_reference()
        ax.plot(
            reference_density,
            reference_flow,
            color="k",
            linestyle="--",
            label="Jamarat bridge (Helbing et al. 2007, approx.)",
        )
    ax.set_xlabel(r"density (p/m$^2$)")
    ax.set_ylabel("flow J (p/(m s))")
    if label is not None or reference:
        ax.legend()
    return ax
