import networkx as nx
import numpy as np
import pytest

from analysis_lattices import RADIUS, SPACING, brute_force_pairs, square_lattice, triangular_lattice
from sfm_env.analysis import contacts
from sfm_env.analysis.contacts import (
    EDGE_OVERLAP,
    GIANT_COMPONENT_FRACTION,
    MEAN_DEGREE,
    MEAN_OVERLAP,
    N_CONTACTS,
    N_PEDESTRIANS,
    TRIANGLES_PER_NODE,
    contact_graph,
    contact_pairs,
    contact_statistics,
)
from sfm_env.errors import InvalidParameter


def interior_rows(*, rows, cols):
    return [r * cols + c for r in range(1, rows - 1) for c in range(1, cols - 1)]


def test_hexagonal_patch_interior_has_six_contacts_and_six_triangles():
    rows, cols = 7, 7
    graph = contact_graph(positions=triangular_lattice(rows=rows, cols=cols), radii=RADIUS)
    triangles = nx.triangles(graph)
    for node in interior_rows(rows=rows, cols=cols):
        assert graph.degree[node] == 6
        assert triangles[node] == 6
    overlaps = [d[EDGE_OVERLAP] for _, _, d in graph.edges(data=True)]
    np.testing.assert_allclose(overlaps, 2 * RADIUS - SPACING, atol=1e-12)
    # edges of a 7x7 triangular patch: 6*7 horizontal + 2*6*7 - 6 (row ends) diagonal = 120
    assert graph.number_of_edges() == 7 * 6 + 2 * 6 * 7 - 6


def test_square_patch_interior_degree_four_and_no_triangles():
    rows, cols = 6, 5
    graph = contact_graph(positions=square_lattice(rows=rows, cols=cols), radii=RADIUS)
    assert all(graph.degree[node] == 4 for node in interior_rows(rows=rows, cols=cols))
    stats = contact_statistics(graph=graph)
    assert stats[TRIANGLES_PER_NODE] == 0.0
    assert stats[N_CONTACTS] == rows * (cols - 1) + cols * (rows - 1)
    assert stats[MEAN_DEGREE] == pytest.approx(2 * stats[N_CONTACTS] / (rows * cols))
    assert stats[MEAN_OVERLAP] == pytest.approx(2 * RADIUS - SPACING, abs=1e-12)
    assert stats[GIANT_COMPONENT_FRACTION] == 1.0


def assert_same_pairs(found, expected):
    i, j, overlap = found
    ei, ej, eoverlap = expected
    order = np.lexsort((ej, ei))
    np.testing.assert_array_equal(i, ei[order])
    np.testing.assert_array_equal(j, ej[order])
    np.testing.assert_allclose(overlap, eoverlap[order], atol=1e-12)
    assert np.all(i < j) and np.all(overlap > 0)


@pytest.mark.parametrize("periodic_x", [None, 6.0, 1.0])
def test_contact_pairs_match_brute_force_on_random_dense_crowd(periodic_x):
    rng = np.random.default_rng(1)
    positions = rng.uniform([0.0, 0.0], [6.0, 5.0], size=(400, 2))
    radii = rng.uniform(0.18, 0.3, size=400)
    found = contact_pairs(positions=positions, radii=radii, periodic_x=periodic_x)
    expected = brute_force_pairs(positions, radii, periodic_x)
    assert len(expected[0]) > 400  # dense enough to be a real test
    assert_same_pairs(found, expected)


def test_periodic_pairs_across_the_boundary_and_unwrapped_coordinates():
    positions = np.array([[0.1, 1.0], [5.9, 1.0], [-0.15, 1.2], [3.0, 1.0]])
    i, j, overlap = contact_pairs(positions=positions, radii=RADIUS, periodic_x=6.0)
    assert list(zip(i, j)) == [(0, 1), (0, 2), (1, 2)]
    np.testing.assert_allclose(overlap[0], 2 * RADIUS - 0.2)
    assert_same_pairs(
        (i, j, overlap), brute_force_pairs(positions, RADIUS, 6.0)
    )
    # without the period, the first two are 5.8 m apart
    i, j, _ = contact_pairs(positions=positions, radii=RADIUS)
    assert list(zip(i, j)) == [(0, 2)]


def test_everyone_in_one_cell():
    rng = np.random.default_rng(2)
    positions = rng.uniform(0.0, 0.3, size=(120, 2))
    assert_same_pairs(
        contact_pairs(positions=positions, radii=0.2), brute_force_pairs(positions, 0.2)
    )


def test_no_pairs_for_zero_radius_or_single_pedestrian():
    assert contact_pairs(positions=np.zeros((3, 2)), radii=0.0)[0].size == 0
    assert contact_pairs(positions=np.zeros((1, 2)), radii=RADIUS)[0].size == 0


def test_bad_input_raises_invalid_parameter():
    with pytest.raises(InvalidParameter, match="shape"):
        contact_pairs(positions=np.zeros((3, 3)), radii=RADIUS)
    with pytest.raises(ValueError, match="radii"):
        contact_pairs(positions=np.zeros((3, 2)), radii=np.ones(2))
    with pytest.raises(InvalidParameter, match="periodic_x"):
        contact_pairs(positions=np.zeros((3, 2)), radii=RADIUS, periodic_x=0.0)


def known_components():
    """A pair (r = 0.40), an equilateral triangle (side 0.42) and 5 isolated pedestrians."""
    pair = [[0.0, 0.0], [0.40, 0.0]]
    triangle = [[5.0, 0.0], [5.42, 0.0], [5.21, 0.42 * np.sqrt(3) / 2]]
    isolated = [[10.0 + 2 * k, 10.0] for k in range(5)]
    return np.array(pair + triangle + isolated)


def test_statistics_on_known_components():
    graph = contact_graph(positions=known_components(), radii=RADIUS)
    stats = contact_statistics(graph=graph)
    assert stats[N_PEDESTRIANS] == 10
    assert stats[N_CONTACTS] == 4
    assert stats[MEAN_DEGREE] == pytest.approx(0.8)
    assert stats[TRIANGLES_PER_NODE] == pytest.approx(0.3)
    assert stats[GIANT_COMPONENT_FRACTION] == pytest.approx(0.3)
    assert stats[MEAN_OVERLAP] == pytest.approx((0.06 + 3 * 0.04) / 4)


def test_statistics_without_contacts_are_nan_free():
    stats = contact_statistics(
        graph=contact_graph(positions=known_components()[5:], radii=RADIUS)
    )
    assert stats[MEAN_OVERLAP] == 0.0
    assert stats[GIANT_COMPONENT_FRACTION] == pytest.approx(1 / 5)
    assert stats[MEAN_DEGREE] == 0.0 and stats[N_CONTACTS] == 0
    assert contact_statistics(graph=nx.Graph())[GIANT_COMPONENT_FRACTION] == 0.0


def test_graph_uses_ids_and_keeps_isolated_pedestrians():
    positions = np.array([[0.0, 0.0], [0.4, 0.0], [3.0, 3.0]])
    graph = contact_graph(positions=positions, radii=RADIUS, ids=[7, 3, 11])
    assert sorted(graph.nodes) == [3, 7, 11]
    assert list(graph.edges) == [(7, 3)]
    assert graph.edges[7, 3][EDGE_OVERLAP] == pytest.approx(0.06)
    assert graph.nodes[11][contacts.NODE_INDEX] == 2
    with pytest.raises(ValueError, match="distinct"):
        contact_graph(positions=positions, radii=RADIUS, ids=[1, 1, 2])
