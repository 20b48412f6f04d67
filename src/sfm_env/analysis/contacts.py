"""Contact (granular) network of a crowd snapshot.

Two pedestrians i, j are *in contact* when their disks overlap (paper, Eq. of the
granular cluster; SPEC §3)::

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
_CANDIDATE_BLOCK: Final = 2_000_000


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
    """Minimum-image x separation: dx - L round(dx / L) for period L [m]; dx if L is None."""
    if periodic_x is None:
        return dx
    return dx - periodic_x * np.round(dx / periodic_x)


def pair_separations(
    *, positions: np.ndarray, i: np.ndarray, j: np.ndarray, periodic_x: float | None = None
) -> np.ndarray:
    """Separation vectors x_i - x_j (minimum image in x) for the index arrays i, j [m], (P, 2)."""
    separation = positions[i] - positions[j]
    separation[:, 0] = minimum_image_x(separation[:, 0], periodic_x=periodic_x)
    return separation


def _cell_coordinates(
    coordinate: np.ndarray, *, cell_size: float, period: float | None
) -> tuple[np.ndarray, int, bool]:
    """Cell index along one axis, the number of cells and whether the axis wraps.

    A periodic axis with fewer than three cells is treated as a single cell (every pedestrian
    a candidate of every other in that direction), so the 3-cell stencil never visits the
    same cell twice.
    """
    if period is not None:
        n_cells = int(period // cell_size)
        if n_cells < 3:
            return np.zeros(coordinate.shape, dtype=np.int64), 1, False
        wrapped = np.mod(coordinate, period)
        cells = np.minimum((wrapped / (period / n_cells)).astype(np.int64), n_cells - 1)
        return cells, n_cells, True
    cells = np.floor((coordinate - coordinate.min()) / cell_size).astype(np.int64)
    return cells, int(cells.max()) + 1, False


def contact_pairs(
    *, positions: np.ndarray, radii: float | np.ndarray, periodic_x: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All overlapping pedestrian pairs of one snapshot.

    A pair (i, j), i < j, is returned when r_ij < R_i + R_j, with overlap
    R_i + R_j - r_ij > 0 [m]; r_ij uses the minimum image in x when ``periodic_x`` (the period
    length in m) is given. The search bins centres into cells of side >= 2 max(R) and only
    compares a pedestrian with the 3x3 cells around it, so the cost grows like N for a crowd
    of bounded density (N ~ 6000 takes milliseconds); candidates are processed in blocks so
    memory stays bounded even when everyone sits in one cell.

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
    empty = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
    reach = 2.0 * float(radii.max()) if n_pedestrians else 0.0
    if n_pedestrians < 2 or reach <= 0.0:
        return empty

    cell_x, n_cells_x, wrap_x = _cell_coordinates(
        positions[:, 0], cell_size=reach, period=periodic_x
    )
    cell_y, n_cells_y, _ = _cell_coordinates(positions[:, 1], cell_size=reach, period=None)
    keys = cell_x * n_cells_y + cell_y
    occupied, cell_of_pedestrian, occupancy = np.unique(
        keys, return_inverse=True, return_counts=True
    )
    # members[c, k] = k-th pedestrian in occupied cell c, padded with -1.
    order = np.argsort(cell_of_pedestrian, kind="stable")
    first_in_cell = np.concatenate(([0], np.cumsum(occupancy)[:-1]))
    rank = np.arange(n_pedestrians) - first_in_cell[cell_of_pedestrian[order]]
    members = np.full((occupied.size + 1, int(occupancy.max())), -1, dtype=np.int64)
    members[cell_of_pedestrian[order], rank] = order  # last row stays -1: "no such cell"

    offsets_x = (-1, 0, 1) if n_cells_x > 1 else (0,)
    stencil: list[np.ndarray] = []
    for offset_x in offsets_x:
        neighbour_x = cell_x + offset_x
        if wrap_x:
            neighbour_x = np.mod(neighbour_x, n_cells_x)
        for offset_y in (-1, 0, 1):
            neighbour_y = cell_y + offset_y
            valid = (neighbour_x >= 0) & (neighbour_x < n_cells_x)
            valid &= (neighbour_y >= 0) & (neighbour_y < n_cells_y)
            neighbour_key = neighbour_x * n_cells_y + neighbour_y
            slot = np.minimum(np.searchsorted(occupied, neighbour_key), occupied.size - 1)
            found = valid & (occupied[slot] == neighbour_key)
            stencil.append(np.where(found, slot, occupied.size))
    neighbour_cells = np.stack(stencil, axis=1)  # (N, stencil size)

    width = neighbour_cells.shape[1] * members.shape[1]
    block = max(1, _CANDIDATE_BLOCK // width)
    found_i, found_j, found_overlap = [], [], []
    for start in range(0, n_pedestrians, block):
        stop = min(start + block, n_pedestrians)
        candidates = members[neighbour_cells[start:stop]].reshape(stop - start, width)
        rows = np.arange(start, stop)[:, None]
        keep = candidates > rows
        i = np.broadcast_to(rows, candidates.shape)[keep]
        j = candidates[keep]
        separation = pair_separations(positions=positions, i=i, j=j, periodic_x=periodic_x)
        overlap = radii[i] + radii[j] - np.hypot(separation[:, 0], separation[:, 1])
        touching = overlap > 0.0
        found_i.append(i[touching])
        found_j.append(j[touching])
        found_overlap.append(overlap[touching])
    i, j, overlap = (np.concatenate(parts) for parts in (found_i, found_j, found_overlap))
    order = np.lexsort((j, i))
    return i[order], j[order], overlap[order]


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
