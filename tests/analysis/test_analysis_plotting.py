import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from analysis_lattices import RADIUS, triangular_lattice  # noqa: E402
from sfm_env.analysis import contact_graph, jamarat_reference  # noqa: E402
from sfm_env.analysis.plotting import (  # noqa: E402
    plot_contact_network,
    plot_fundamental_diagram,
    plot_velocity_profile,
)


def test_contact_network_draws_disks_edges_and_walls():
    positions = triangular_lattice(rows=4, cols=4) + [1.0, 1.0]
    graph = contact_graph(positions=positions, radii=RADIUS)
    walls = [((0.0, 0.0), (4.0, 0.0)), ((0.0, 0.0), (0.0, 4.0))]
    ax = plot_contact_network(positions=positions, radii=RADIUS, graph=graph, walls=walls)
    assert isinstance(ax, Axes)
    disks, edges, wall_lines = ax.collections
    np.testing.assert_array_equal(disks.get_array(), [graph.degree[n] for n in range(16)])
    assert len(edges.get_segments()) == graph.number_of_edges()
    assert len(wall_lines.get_segments()) == 2
    assert ax.get_aspect() == 1.0


def test_contact_network_skips_edges_across_the_period_and_colours_by_attribute():
    positions = np.array([[0.1, 1.0], [27.8, 1.0], [5.0, 5.0]])
    graph = contact_graph(positions=positions, radii=RADIUS, periodic_x=28.0)
    for node in graph:
        graph.nodes[node]["force"] = 10.0 * node
    ax = plot_contact_network(positions=positions, radii=RADIUS, graph=graph, color_by="force")
    assert len(ax.collections) == 1  # disks only: the one edge wraps around
    np.testing.assert_array_equal(ax.collections[0].get_array(), [0.0, 10.0, 20.0])
    assert plot_contact_network(positions=positions, radii=RADIUS, graph=graph, ax=ax) is ax


def test_profile_and_fundamental_diagram_return_axes():
    ax = plot_velocity_profile(bin_centres=np.arange(3) + 0.5, mean_vx=[0.1, 0.3, 0.1], label="k")
    assert isinstance(ax, Axes) and len(ax.lines) == 1
    ax = plot_fundamental_diagram(density=[1.0, 2.0], flow=[0.5, 0.9], label="sim")
    assert isinstance(ax, Axes) and len(ax.lines) == 2
    np.testing.assert_array_equal(ax.lines[1].get_xdata(), jamarat_reference()[0])
    ax = plot_fundamental_diagram(density=[1.0], flow=[0.5], reference=False)
    assert len(ax.lines) == 1
