"""The paper's measurements as pure functions on arrays (no simulator state needed).

- :mod:`.contacts`: contact pairs, the contact graph and its statistics (degree, triangles,
  giant component, overlap).
- :mod:`.clusters`: granular clusters, the blocking cluster at a door, blocking probability.
- :mod:`.flow`: mean velocity, velocity profile, strain rate, local density and flow, the
  approximate Jamarat reference diagram.
- :mod:`.comfort`: body-force magnitudes and counts above the subway comfort levels.
- :mod:`.evacuation`: evacuation time.
- :mod:`.plotting`: figures (matplotlib imported lazily; import the module explicitly).

Inputs: positions (N, 2) [m], velocities (N, 2) [m/s], radii scalar or (N,) [m], and
``periodic_x`` the period length in x [m] (minimum image) or None.
"""

from .clusters import blocking_cluster, blocking_probability, door_jambs, granular_clusters
from .comfort import DEFAULT_THRESHOLDS, body_force_magnitudes, count_above_force
from .contacts import (
    EDGE_OVERLAP,
    GIANT_COMPONENT_FRACTION,
    MEAN_DEGREE,
    MEAN_OVERLAP,
    N_CONTACTS,
    N_PEDESTRIANS,
    NODE_INDEX,
    TRIANGLES_PER_NODE,
    contact_graph,
    contact_pairs,
    contact_statistics,
)
from .evacuation import evacuation_time
from .flow import (
    FLOW,
    LOCAL_DENSITY,
    MEAN_VX,
    N_INSIDE,
    N_SNAPSHOTS,
    jamarat_reference,
    local_density_and_flow,
    mean_velocity_x,
    strain_rate,
    velocity_profile,
    within_radius,
)

__all__ = [
    "DEFAULT_THRESHOLDS",
    "EDGE_OVERLAP",
    "FLOW",
    "GIANT_COMPONENT_FRACTION",
    "LOCAL_DENSITY",
    "MEAN_DEGREE",
    "MEAN_OVERLAP",
    "MEAN_VX",
    "NODE_INDEX",
    "N_CONTACTS",
    "N_INSIDE",
    "N_PEDESTRIANS",
    "N_SNAPSHOTS",
    "TRIANGLES_PER_NODE",
    "blocking_cluster",
    "blocking_probability",
    "body_force_magnitudes",
    "contact_graph",
    "contact_pairs",
    "contact_statistics",
    "count_above_force",
    "door_jambs",
    "evacuation_time",
    "granular_clusters",
    "jamarat_reference",
    "local_density_and_flow",
    "mean_velocity_x",
    "strain_rate",
    "velocity_profile",
    "within_radius",
]
