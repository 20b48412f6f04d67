"""Contact (granular) network of a crowd snapshot.

Two pedestrians i, j are *in contact* when their disks overlap (paper, Eq. of the
granular cluster; docs/model.md, "Measurements")::

    r_ij < R_i + R_j,        overlap_ij = R_i + R_j - r_ij > 0      [m]

with r_ij the centre distance (minimum image in x when the corridor is periodic).
The contact graph has one node per pedestrian (isolated ones included) and one edge per
contact, carrying the overlap. The paper's network read-outs (mean degree, triangles per
node, giant-component fraction, mean overlap) are in :func:`contact_statistics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import networkx as nx
import numpy as np

from ..errors import InvalidParameter
from ..geometry import minimum_image_x as geometry_minimum_image_x
from ..kernels.neighbors import overlapping_pairs

EDGE_OVERLAP: Final = "overlap"
"""Edge attribute of :func:`contact_graph`: R_i + R_j - r_ij [m]."""
NODE_INDEX: Final = "index"
"""Node attribute of :func:`contact_graph`: row of the pedestrian in ``positions``."""

MEAN_DEGREE: Final = "mean_degree"
TRIANGLES_PER_NODE: Final = "triangles_per_node"
GIANT_COMPONENT_FRACTION: Final = "giant_component_fraction"
MEAN_OVERLAP: Final = "mean_overlap"
N_CONTACTS: Final = "n_contacts"
N_PEDESTRIANS: Final = "n_pedestrians"

# Upper bound on the number of candidate pairs held in memory at once by contact_pairs.


def as_positions(positions: np.ndarray, *, name: str = "positions") -> np.ndarray:
    """Return ``positions`` as a float (N, 2) array, or raise InvalidParameter saying why not."""
    array = np.asarray(positions, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2:
        raise InvalidParameter(
            f"{name} must be an (N, 2) array of x, y in m; got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise InvalidParameter(f"{name} contains NaN or infinite values")
    return array


def as_radii(radii: float | np.ndarray, *, n_pedestrians: int) -> np.ndarray:
    """Broadcast a scalar radius or an (N,) array to a float (N,) array of radii [m]."""
    array = np.asarray(radii, dtype=float)
    if array.ndim == 0:
        array = np.full(n_pedestrians, float(array))
    if array.shape != (n_pedestrians,):
        raise InvalidParameter(
            f"radii must be a scalar or an ({n_pedestrians},) array; got shape {array.shape}"
        )
    if np.any(array < 0.0) or not np.all(np.isfinite(array)):
        raise InvalidParameter("radii must be finite and non-negative (m)")
    return array


def check_period(periodic_x: float | None) -> None:
    """Raise InvalidParameter unless ``periodic_x`` is None or a positive period length [m]."""
    if periodic_x is not None and not periodic_x > 0.0:
        raise InvalidParameter(
            f"periodic_x must be None or a positive length in m; got {periodic_x!r}"
        )


def minimum_image_x(dx: np.ndarray, *, periodic_x: float | None) -> np.ndarray:
    """Minimum-image x separation: dx - L rint(dx / L) for period L [m]; dx if L is None
    (:func:`sfm_env.geometry.minimum_image_x`)."""
    return geometry_minimum_image_x(dx, period=periodic_x)


def pair_separations(
    *, positions: np.ndarray, i: np.ndarray, j: np.ndarray, periodic_x: float | None = None
) -> np.ndarray:
    """Separation vectors x_i - x_j (minimum image in x) for the index arrays i, j [m], (P, 2)."""
    separation = positions[i] - positions[j]
    separation[:, 0] = minimum_image_x(separation[:, 0], periodic_x=periodic_x)
    return separation


def contact_pairs(
    *, positions: np.ndarray, radii: float | np.ndarray, periodic_x: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All overlapping pedestrian pairs of one snapshot.

    A pair (i, j), i < j, is returned when r_ij < R_i + R_j, with overlap
    R_i + R_j - r_ij > 0 [m]; r_ij uses the minimum image in x when ``periodic_x`` (the period
    length in m) is given. The search is the engine's cell grid
    (:func:`sfm_env.kernels.neighbors.overlapping_pairs`, cells >= 2 max(R), 3x3 stencil), so the
    cost grows like N for a crowd of bounded density (N ~ 6000 takes milliseconds).

    Args:
        positions: (N, 2) centres [m].
        radii: scalar or (N,) body radii R_i [m].
        periodic_x: period length in x [m], or None for no wrap.

    Returns:
        ``(i, j, overlap)``: int64 arrays with i < j, sorted by (i, j), and float overlaps [m].
    """
    positions = as_positions(positions)
    n_pedestrians = positions.shape[0]
    radii = as_radii(radii, n_pedestrians=n_pedestrians)
    check_period(periodic_x)
    if n_pedestrians < 2 or float(radii.max()) <= 0.0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    i, j, overlap = overlapping_pairs(positions, radii, period=periodic_x or 0.0, tolerance=0.0)
    order = np.lexsort((j, i))
    return i[order].astype(np.int64), j[order].astype(np.int64), overlap[order]


def contact_graph(
    *,
    positions: np.ndarray,
    radii: float | np.ndarray,
    periodic_x: float | None = None,
    ids: Sequence | np.ndarray | None = None,
) -> nx.Graph:
    """Contact network: one node per pedestrian, an edge for every r_ij < R_i + R_j.

    Every pedestrian is a node, isolated ones included. Nodes are the row numbers 0..N-1, or
    ``ids[k]`` for row k when ``ids`` is given; each node carries ``NODE_INDEX`` (its row in
    ``positions``) and each edge ``EDGE_OVERLAP`` = R_i + R_j - r_ij [m].

    Args:
        positions: (N, 2) centres [m].
        radii: scalar or (N,) radii [m].
        periodic_x: period length in x [m] (minimum image), or None.
        ids: optional N hashable node labels (e.g. pedestrian ids of active agents).
    """
    positions = as_positions(positions)
    labels = list(range(positions.shape[0])) if ids is None else list(ids)
    if len(labels) != positions.shape[0] or len(set(labels)) != len(labels):
        raise InvalidParameter(
            f"ids must hold {positions.shape[0]} distinct labels, one per row of positions; "
            f"got {len(labels)} ({len(set(labels))} distinct)"
        )
    i, j, overlap = contact_pairs(positions=positions, radii=radii, periodic_x=periodic_x)
    graph = nx.Graph()
    graph.add_nodes_from((label, {NODE_INDEX: row}) for row, label in enumerate(labels))
    graph.add_edges_from(
        (labels[a], labels[b], {EDGE_OVERLAP: float(x)})
        for a, b, x in zip(i.tolist(), j.tolist(), overlap.tolist())
    )
    return graph


def contact_statistics(*, graph: nx.Graph) -> dict[str, float | int]:
    """The paper's contact-network read-outs for one snapshot.

    Returns a dict with
        ``MEAN_DEGREE``: 2 E / N, mean number of contacts per pedestrian;
        ``TRIANGLES_PER_NODE``: mean over nodes of ``nx.triangles`` (closed triples a node
            belongs to; 6 in the interior of a compressed hexagonal packing, 0 on a square one);
        ``GIANT_COMPONENT_FRACTION``: size of the largest connected component / N (an
            isolated pedestrian is a component of size 1, so the value is 1/N with no contacts);
        ``MEAN_OVERLAP``: mean of R_i + R_j - r_ij over contacts [m]; **0.0 when there are no
            contacts** (nothing overlaps), never NaN;
        ``N_CONTACTS``: number of edges E (int); ``N_PEDESTRIANS``: number of nodes N (int).
    A graph without nodes gives 0.0 for every ratio.
    """
    n_nodes = graph.number_of_nodes()
    n_edges = graph.number_of_edges()
    overlaps = [data.get(EDGE_OVERLAP, np.nan) for _, _, data in graph.edges(data=True)]
    if n_nodes == 0:
        mean_degree = triangles = giant = 0.0
    else:
        mean_degree = 2.0 * n_edges / n_nodes
        triangles = float(np.mean(list(nx.triangles(graph).values())))
        giant = max(len(component) for component in nx.connected_components(graph)) / n_nodes
    return {
        MEAN_DEGREE: mean_degree,
        TRIANGLES_PER_NODE: triangles,
        GIANT_COMPONENT_FRACTION: giant,
        MEAN_OVERLAP: float(np.mean(overlaps)) if overlaps else 0.0,
        N_CONTACTS: n_edges,
        N_PEDESTRIANS: n_nodes,
    }
