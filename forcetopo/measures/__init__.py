"""The paper's measures of one snapshot, and their ensemble-level reductions.

Per snapshot (arrays in, numbers or arrays out):

- :mod:`.contacts` — contacts (positive normal force), Z with and without rattlers.
- :mod:`.forces` — P(F̄), Np(F̄).
- :mod:`.network` — contact-network B0 (the image B0's twin) and wall-to-wall spanning
  (wrapping around a periodic box);
  B0/N, B0/Np, Np/B0.
- :mod:`.rdf` — g(r) with the rectangle's edge correction.
- :mod:`.persistence` — persistence diagrams of the force image and of the contact network:
  total persistence, persistent points, distance to the previous snapshot (rate of change).
- :mod:`.table` — :func:`snapshot_measures`, every measure in one flat dict.

Reductions over an ensemble's curves:

- :mod:`.percolation` — spanning fraction, percolation threshold.
- :mod:`.transitions` — F̄m (argmax of B0), inflection points ρ_c with explicit smoothing.

Every threshold comparison is ``F̄ > t`` (strictly greater), as in the force images.
See ``docs/measures.md``.
"""

from __future__ import annotations

from .contacts import (
    RATTLER_MIN_CONTACTS,
    WALL_BITS,
    Coordination,
    bulk_contacts,
    contact_counts,
    coordination,
    find_rattlers,
    friction_of,
    snapshot_coordination,
    wall_contacts,
)
from .forces import count_above, force_pdf
from .network import (
    ClusterRatios,
    NetworkCurve,
    cluster_ratios,
    contact_shifts,
    network_components,
    network_curve,
    snapshot_network,
)
from .percolation import percolation_threshold, spanning_fraction, spans
from .persistence import (
    PERSISTENCE_KEYS,
    CompressionDiagrams,
    SnapshotDiagrams,
    persistence_measures,
    snapshot_diagrams,
)
from .rdf import radial_distribution, snapshot_box, snapshot_rdf
from .table import (
    DEFAULT_FORCE_BINS,
    DEFAULT_R_BINS,
    DEFAULT_THRESHOLDS,
    MEASURE_KEYS,
    snapshot_measures,
)
from .transitions import (
    DEFAULT_BANDWIDTH_FRACTION,
    INFLECTION_METHODS,
    INFLECTION_SIGNIFICANCE,
    inflection_point,
    local_quadratic,
    maximizing_threshold,
)
from .._validation import FRICTIONS

__all__ = [
    "DEFAULT_BANDWIDTH_FRACTION",
    "DEFAULT_FORCE_BINS",
    "DEFAULT_R_BINS",
    "DEFAULT_THRESHOLDS",
    "FRICTIONS",
    "INFLECTION_METHODS",
    "INFLECTION_SIGNIFICANCE",
    "MEASURE_KEYS",
    "PERSISTENCE_KEYS",
    "RATTLER_MIN_CONTACTS",
    "SnapshotDiagrams",
    "WALL_BITS",
    "ClusterRatios",
    "CompressionDiagrams",
    "Coordination",
    "NetworkCurve",
    "bulk_contacts",
    "cluster_ratios",
    "contact_counts",
    "coordination",
    "count_above",
    "find_rattlers",
    "force_pdf",
    "friction_of",
    "inflection_point",
    "local_quadratic",
    "maximizing_threshold",
    "contact_shifts",
    "network_components",
    "network_curve",
    "percolation_threshold",
    "persistence_measures",
    "radial_distribution",
    "snapshot_box",
    "snapshot_coordination",
    "snapshot_diagrams",
    "snapshot_measures",
    "snapshot_network",
    "snapshot_rdf",
    "spanning_fraction",
    "spans",
    "wall_contacts",
]
