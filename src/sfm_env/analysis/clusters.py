"""Granular clusters and the blocking cluster at a door (paper §"Blocking clusters").

A *granular cluster* C_g (Strachan & Dorso 1997, paper Eq. ec-cluster) is a set of
pedestrians in which every member touches at least one other member::

    P_i in C_g  <=>  exists j in C_g : r_ij < R_i + R_j

i.e. a connected component of the contact graph **with at least one contact**: an isolated
pedestrian is not a granular cluster.

A *blocking cluster* (Dorso et al. 2005) is the granular cluster closest to the door whose
first and last members touch the walls on **both** sides of the door: an arch that spans the
gap. The blocking probability is the fraction of sampled snapshots that hold one.

Which wall contacts count. An arch's feet rest on the jambs *next to the gap*; a cluster that
touches the door wall 5 m from the gap on each side (a crowd pressed along the whole wall)
is not an arch across the door, even though it is one connected cluster touching "the wall
on both sides". So by default only the first :data:`DEFAULT_JAMB_LENGTH` = 0.92 m of wall
beyond each door edge counts: two body diameters (2 x 2 x 0.23 m), i.e. the pedestrian
pressed against the door edge and the one next to it, which is also one door width. Pass
``jamb_length=door.wall_length`` (the scene's Door feature; 9.54 m in the bottleneck) for the literal "any contact with the door
wall" reading (see docs/reproduction.md §4 for how much the choice matters: it decides
whether the paper's "stiffer bodies block less" is visible at v_d >= 6).

Which cluster is tested (``selection``). By default (:data:`ANY_SPANNING`) the door is blocked
when *some* granular cluster spans it. The paper's sentence read literally ("the subset of
clusterized particles (granular cluster) closest to the door whose first and last component
particles are in contact with the walls at both sides of the door") first takes the cluster
*closest to the door* and then asks whether it spans. With :data:`NEAREST_COMPONENT` the
candidate is the connected component of the contact graph nearest the door, a pedestrian who
touches nobody counting as a component of one (as ``networkx.connected_components`` returns
it): while someone crosses the doorway free of contacts, he is nearer the door than the arch
behind him and the door counts as open. In the soft crowds this is what keeps the probability
below 1 (0.87-0.98 at v_d = 3-6 instead of 0.99-1; docs/reproduction.md §4a).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping
from typing import Final

import networkx as nx
import numpy as np

from ..errors import InvalidParameter
from ..geometry import point_segment_distance
from .contacts import NODE_INDEX, as_positions, as_radii, contact_graph
from ..kernels.ieee_math import norm_of

Point = tuple[float, float]
Segment = tuple[Point, Point]

DEFAULT_JAMB_LENGTH: Final = 0.92
"""Length [m] of each jamb from the door edge outward: two body diameters (4 x R with the
paper's R = 0.23 m), the wall next to the gap on which an arch's end members rest."""

ANY_SPANNING: Final = "any"
"""``selection`` of :func:`blocking_cluster` (default): blocked when any granular cluster spans the door."""
NEAREST_COMPONENT: Final = "nearest"
"""``selection`` of :func:`blocking_cluster`: blocked when the contact-graph component nearest the door
(singletons included) is a granular cluster that spans it."""
SELECTIONS: Final = (ANY_SPANNING, NEAREST_COMPONENT)


def granular_clusters(*, graph: nx.Graph) -> list[set[Hashable]]:
    """Granular clusters: connected components of the contact graph with >= 2 members.

    Singletons (pedestrians touching nobody) are excluded, following the paper's definition
    (every member must touch another member). Sorted by decreasing size.
    """
    clusters = [set(component) for component in nx.connected_components(graph)]
    return sorted((c for c in clusters if len(c) >= 2), key=len, reverse=True)


def point_segment_distances(*, points: np.ndarray, segment: Segment) -> np.ndarray:
    """Euclidean distance [m] from each of the (N, 2) points to the closed segment.

    The closest point is clamped to the segment, ends included (physical contact: a
    pedestrian can touch the end of a jamb).
    """
    return point_segment_distance(np.asarray(points, dtype=float).reshape(-1, 2), np.asarray(segment, dtype=float))


def door_jambs(
    *, door: Segment, jamb_length: float = DEFAULT_JAMB_LENGTH
) -> tuple[Segment, Segment]:
    """The two wall pieces beside a door, each running ``jamb_length`` [m] outward.

    Returns ``(jamb_at_first_end, jamb_at_second_end)``: segments that start at ``door[0]``
    (resp. ``door[1]``) and continue along the door line away from the gap. The default door
    gives x = 20 with y in [0, 9.54] and y in [10.46, 20].
    """
    first, along, width = _door_axis(door)
    if not jamb_length > 0.0:
        raise InvalidParameter(f"jamb_length must be > 0 m; got {jamb_length!r}")
    second = first + width * along
    return (
        (tuple(first), tuple(first - jamb_length * along)),
        (tuple(second), tuple(second + jamb_length * along)),
    )


def _door_axis(door: Segment) -> tuple[np.ndarray, np.ndarray, float]:
    """(first end, unit vector from the first to the second end, width [m]) of the door."""
    first, second = (np.asarray(p, dtype=float) for p in door)
    width = float(norm_of(*(second - first)))
    if not width > 0.0:
        raise InvalidParameter(f"door must have two distinct ends; got {door!r}")
    return first, (second - first) / width, width


def _on_room_side(
    *, positions: np.ndarray, radii: np.ndarray, door: Segment, normal: np.ndarray
) -> np.ndarray:
    """Centre on the room side of the door line, or in the doorway at most R_i beyond it."""
    first, axis, width = _door_axis(door)
    relative = positions - first
    depth = relative @ normal  # > 0 inside the room [m]
    along = relative @ axis
    in_doorway = (along >= 0.0) & (along <= width) & (depth >= -radii)
    return (depth >= 0.0) | in_doorway


def blocking_cluster(
    *,
    positions: np.ndarray,
    radii: float | np.ndarray,
    graph: nx.Graph | None = None,
    door: Segment,
    room_normal: Point,
    jambs: tuple[Segment, Segment] | None = None,
    jamb_length: float = DEFAULT_JAMB_LENGTH,
    periodic_x: float | None = None,
    selection: str = ANY_SPANNING,
) -> set[Hashable] | None:
    """The blocking cluster at the door, or None when the door is not blocked.

    Rule: pedestrian i *touches jamb k* when the point-to-segment distance from its centre to
    the jamb is < R_i (a strict overlap, the same rule as r_ij < R_i + R_j between two
    pedestrians) and it is on the room side: its centre is on the room's side of the door
    line, or it stands in the doorway (centre within the gap's extent along the door and at
    most R_i beyond the door line, e.g. x <= 20 + R_i in the bottleneck). So pedestrians
    pressed against the outside face of the wall never count. A granular cluster (>= 2
    members, :func:`granular_clusters`) *spans the door* when it has a member touching each
    jamb. Among spanning clusters the one whose nearest member is closest to the door segment
    is returned (Dorso 2005: "the granular cluster closest to the door").

    Args:
        positions: (N, 2) centres [m], rows matching the graph's ``NODE_INDEX`` attributes.
        radii: scalar or (N,) radii [m].
        graph: contact graph from :func:`~sfm_env.analysis.contacts.contact_graph`; built
            from ``positions`` when None.
        door: the door gap as a segment ((x1, y1), (x2, y2)) [m].
        jambs: explicit wall segments on the two sides; default :func:`door_jambs` of
            ``door`` and ``jamb_length``.
        jamb_length: length [m] of wall beyond each door edge on which a contact counts
            (default 0.92 m, two body diameters; the Door feature's ``wall_length`` for the
            whole bottleneck wall).
        room_normal: unit vector normal to the door pointing into the room.
        periodic_x: period in x [m] used when the graph must be built.
        selection: ``"any"`` (default): the nearest of the spanning granular clusters;
            ``"nearest"``: the component nearest the door, if it is a spanning granular cluster.

    Returns:
        The set of node labels of the blocking cluster, or None.
    """
    positions = as_positions(positions)
    radii = as_radii(radii, n_pedestrians=positions.shape[0])
    if graph is None:
        graph = contact_graph(positions=positions, radii=radii, periodic_x=periodic_x)
    if selection not in SELECTIONS:
        raise InvalidParameter(f"selection must be one of {SELECTIONS}; got {selection!r}")
    if jambs is None:
        jambs = door_jambs(door=door, jamb_length=jamb_length)
    normal = np.asarray(room_normal, dtype=float)
    if normal.shape != (2,) or not norm_of(*normal) > 0.0:
        raise InvalidParameter(f"room_normal must be a non-zero (x, y) vector; got {room_normal!r}")
    normal = normal / norm_of(*normal)

    on_room_side = _on_room_side(positions=positions, radii=radii, door=door, normal=normal)
    touches = [
        on_room_side & (point_segment_distances(points=positions, segment=jamb) < radii)
        for jamb in jambs
    ]
    to_door = point_segment_distances(points=positions, segment=door)

    def rows_of(cluster: set[Hashable]) -> np.ndarray:
        return np.fromiter((graph.nodes[node].get(NODE_INDEX, node) for node in cluster), dtype=np.int64)

    def spans(cluster: set[Hashable], rows: np.ndarray) -> bool:
        return len(cluster) >= 2 and all(touch[rows].any() for touch in touches)

    if selection == NEAREST_COMPONENT:
        components = [(set(c), rows_of(c)) for c in nx.connected_components(graph)]
        if not components:
            return None
        nearest, rows = min(components, key=lambda item: float(to_door[item[1]].min()))
        return nearest if spans(nearest, rows) else None

    best, best_distance = None, np.inf
    for cluster in granular_clusters(graph=graph):
        rows = rows_of(cluster)
        if spans(cluster, rows):
            distance = float(to_door[rows].min())
            if distance < best_distance:
                best, best_distance = cluster, distance
    return best


def blocking_probability(
    *,
    snapshots: Iterable[np.ndarray | Mapping],
    radii: float | np.ndarray | None = None,
    door: Segment,
    room_normal: Point,
    jambs: tuple[Segment, Segment] | None = None,
    jamb_length: float = DEFAULT_JAMB_LENGTH,
    periodic_x: float | None = None,
    selection: str = ANY_SPANNING,
) -> float:
    """Fraction of snapshots holding a blocking cluster (paper Fig. pbc_vs_vd_multi_kn).

    With snapshots sampled at a fixed interval this is the fraction of time the door is
    blocked. Each snapshot is an (N, 2) positions array [m] or a mapping with key
    ``"positions"`` and optionally ``"radii"`` (which overrides ``radii``); the remaining
    arguments are those of :func:`blocking_cluster`.
    """
    n_snapshots = n_blocked = 0
    for snapshot in snapshots:
        if isinstance(snapshot, Mapping):
            positions = snapshot["positions"]
            snapshot_radii = snapshot.get("radii", radii)
        else:
            positions, snapshot_radii = snapshot, radii
        if snapshot_radii is None:
            raise InvalidParameter(
                "radii missing: pass radii= or give each snapshot a 'radii' entry"
            )
        cluster = blocking_cluster(
            positions=positions,
            radii=snapshot_radii,
            door=door,
            jambs=jambs,
            jamb_length=jamb_length,
            room_normal=room_normal,
            periodic_x=periodic_x,
            selection=selection,
        )
        n_snapshots += 1
        n_blocked += cluster is not None
    if n_snapshots == 0:
        raise InvalidParameter("blocking_probability needs at least one snapshot; got none")
    return n_blocked / n_snapshots
