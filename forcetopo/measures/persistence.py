"""Persistence measures of a snapshot: total persistence, persistent points, rate of change.

For each snapshot, four diagrams (``docs/homology.md``): PD0 and PD1 of the *digital*
complex (the force image of ``F̄``, superlevel filtration) and of the *interaction* complex
(the flag complex of the contact network, filtered by the normalised contact force ``f̄``).
From each diagram:

- ``tp_<pd>_<complex>``: total persistence, the sum of lifetimes ``birth - death`` [1];
- ``persistent_<pd>_<complex>``: per threshold ``t`` of the measures' grid, the number of
  points with lifetime ``> t`` (``t = 0``: every point);
- ``change_w1_<pd>_<complex>``: the Wasserstein distance W1 between this snapshot's diagram
  and the previous snapshot's of the same compression: the rate at which the network changes
  per snapshot step in ρ (Kramár et al., PRE 90, 052203 (2014)); NaN for the first snapshot
  of a compression, or without a previous one. W1, not W2 or the bottleneck distance, because
  it is the one GUDHI's hera computes fast enough to follow every snapshot of every
  realization (``docs/benchmarks.md``: 12 s per N = 1000 compression of 57 snapshots, against
  17 s for the bottleneck distance and 40 s for W2); the others are
  :func:`forcetopo.homology.diagram_distance` away.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .. import defaults

if TYPE_CHECKING:
    from ..homology import PersistencePairs
    from ..io import Snapshot

__all__ = ["COMPLEXES", "DIAGRAMS", "CHANGE_METRICS", "PERSISTENCE_KEYS", "SnapshotDiagrams",
           "snapshot_diagrams", "CompressionDiagrams", "persistence_measures"]

#: The two complexes of a snapshot.
COMPLEXES = ("digital", "interaction")

#: The two diagrams of each complex.
DIAGRAMS = ("pd0", "pd1")

#: Distances of the rate of change (:func:`forcetopo.homology.diagram_distance` names).
CHANGE_METRICS = ("w1",)


def _keys() -> dict[str, str]:
    keys: dict[str, str] = {}
    for cx in COMPLEXES:
        for pd in DIAGRAMS:
            keys[f"tp_{pd}_{cx}"] = "scalar"
            keys[f"persistent_{pd}_{cx}"] = "threshold"
            for metric in CHANGE_METRICS:
                keys[f"change_{metric}_{pd}_{cx}"] = "scalar"
    return keys


#: Each key of :func:`persistence_measures` and its axis (as :data:`MEASURE_KEYS`).
PERSISTENCE_KEYS: dict[str, str] = _keys()


class SnapshotDiagrams(NamedTuple):
    """The four diagrams of one snapshot (``(N, 2)`` arrays of ``(birth, death)``, deaths
    finite, essential classes dying at 0).

    Attributes
    ----------
    digital : PersistencePairs
        Of the force image of ``F̄`` [1].
    interaction : PersistencePairs
        Of the interaction complex, in ``f̄`` = contact force / mean contact force [1].
    """

    digital: PersistencePairs
    interaction: PersistencePairs

    def diagram(self, complex_: str, pd: str) -> np.ndarray:
        """``"digital"``/``"interaction"``, ``"pd0"``/``"pd1"`` -> that diagram."""
        pairs = getattr(self, complex_)
        return pairs.components if pd == "pd0" else pairs.holes


def snapshot_diagrams(snapshot: Snapshot, *, resolution: float = defaults.RESOLUTION,
                      image: np.ndarray | None = None) -> SnapshotDiagrams:
    """The digital and interaction diagrams of a snapshot.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    resolution : float, optional
        Of the force image [pixels per d_ave] (ignored when ``image`` is given).
    image : (H, W) ndarray, optional
        The snapshot's force image of ``F̄`` if already painted
        (:func:`forcetopo.raster.snapshot_image`).

    Returns
    -------
    SnapshotDiagrams
    """
    from ..homology import digital_pairs, interaction_pairs, snapshot_interaction_complex

    if image is None:
        from ..raster import snapshot_image

        image = snapshot_image(snapshot, resolution=resolution).image
    digital = digital_pairs(image, lowest=0.0 if np.min(image) >= 0 else None,
                            periodic=bool(getattr(snapshot, "is_periodic", False)))
    interaction = interaction_pairs(snapshot_interaction_complex(snapshot), lowest=0.0)
    return SnapshotDiagrams(digital=digital, interaction=interaction)


class CompressionDiagrams:
    """Follows one compression, snapshot by snapshot: keeps the last snapshot's diagrams so
    that the next one's rate of change can be measured.

    Examples
    --------
    The repository's two-snapshot fixture (from a checkout's root): the first snapshot has no
    rate of change (NaN), the second is measured against it.

    >>> from forcetopo.io import read_run
    >>> from forcetopo.measures import snapshot_measures
    >>> run = read_run("tests/data/run-v1.2.h5")
    >>> follow = CompressionDiagrams()
    >>> rows = [snapshot_measures(s, friction="kinetic", compression=follow)
    ...         for s in run.snapshots]
    >>> [bool(np.isnan(r["change_w1_pd0_interaction"])) for r in rows]
    [True, False]
    """

    def __init__(self) -> None:
        self.previous: SnapshotDiagrams | None = None

    def step(self, diagrams: SnapshotDiagrams) -> SnapshotDiagrams | None:
        """Record ``diagrams`` as the latest; return the ones before (None at the start)."""
        before, self.previous = self.previous, diagrams
        return before


def persistence_measures(diagrams: SnapshotDiagrams, thresholds: np.ndarray, *,
                         previous: SnapshotDiagrams | None = None) -> dict[str, np.ndarray]:
    """The :data:`PERSISTENCE_KEYS` of one snapshot.

    Parameters
    ----------
    diagrams : SnapshotDiagrams
        This snapshot's (:func:`snapshot_diagrams`).
    thresholds : (T,) ndarray of float64
        Lifetime levels of ``persistent_*`` [1].
    previous : SnapshotDiagrams, optional
        The previous snapshot's of the same compression; without it the ``change_*`` keys
        are NaN.

    Returns
    -------
    dict of str to ndarray
        0-d float64 arrays for ``tp_*`` and ``change_*``, (T,) int64 for ``persistent_*``.

    Raises
    ------
    InputError
        With ``previous`` and no GUDHI (hera) to measure distances: the message says what to
        install.
    """
    from ..homology import count_persistent, diagram_distance, total_persistence

    out: dict[str, np.ndarray] = {}
    for cx in COMPLEXES:
        for pd in DIAGRAMS:
            d = diagrams.diagram(cx, pd)
            out[f"tp_{pd}_{cx}"] = np.asarray(total_persistence(d), dtype=np.float64)
            out[f"persistent_{pd}_{cx}"] = count_persistent(d, thresholds)
            for metric in CHANGE_METRICS:
                value = math.nan
                if previous is not None:
                    value = diagram_distance(previous.diagram(cx, pd), d, metric)
                out[f"change_{metric}_{pd}_{cx}"] = np.asarray(value, dtype=np.float64)
    return out
