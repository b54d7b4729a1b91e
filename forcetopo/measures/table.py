"""Every per-snapshot measure in one flat table: what an ensemble worker stores per snapshot."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import defaults
from ..errors import InputError
from ..grids import parse_grid
from .._validation import as_bins, as_friction, as_thresholds, check_snapshot_arrays
from .contacts import snapshot_coordination
from .forces import force_pdf
from .network import cluster_ratios, snapshot_network
from .persistence import PERSISTENCE_KEYS
from .rdf import snapshot_rdf

if TYPE_CHECKING:
    from ..io import Snapshot
    from .persistence import CompressionDiagrams

__all__ = [
    "DEFAULT_THRESHOLDS",
    "DEFAULT_FORCE_BINS",
    "DEFAULT_R_BINS",
    "MEASURE_KEYS",
    "snapshot_measures",
]

#: Common force-threshold grid F̄ = 0, 0.02, ..., 4 (201 values) [1].
DEFAULT_THRESHOLDS = np.asarray(parse_grid(defaults.THRESHOLDS))

#: Bin edges of P(F̄): 0, 0.05, ..., 6 (120 bins) [1].
DEFAULT_FORCE_BINS = np.asarray(parse_grid(defaults.FORCE_BINS))

#: Bin edges of g(r): 0, 0.02, ..., 5 (250 bins) [d_ave].
DEFAULT_R_BINS = np.asarray(parse_grid(defaults.R_BINS))

#: Each key of :func:`snapshot_measures` and the axis its array runs over: ``"scalar"``
#: (0-d), ``"threshold"`` (T,), ``"force_bin"`` (len(force_bins) - 1,) or ``"r_bin"``
#: (len(r_bins) - 1,). The persistence measures (:data:`PERSISTENCE_KEYS`) come last.
MEASURE_KEYS: dict[str, str] = {
    "rho": "scalar",
    "n": "scalar",
    "z": "scalar",
    "z_no_rattlers": "scalar",
    "n_rattlers": "scalar",
    "mean_force": "scalar",
    "b0": "threshold",
    "b1": "threshold",
    "b0_network": "threshold",
    "np": "threshold",
    "spans_x": "threshold",
    "spans_y": "threshold",
    "mean_cluster_size": "threshold",
    "pdf": "force_bin",
    "gr": "r_bin",
    **PERSISTENCE_KEYS,
}


def snapshot_measures(snapshot: Snapshot, *, friction: str,
                      thresholds: np.ndarray = DEFAULT_THRESHOLDS,
                      resolution: float = defaults.RESOLUTION,
                      min_hole_area: int | None = None,
                      force_bins: np.ndarray = DEFAULT_FORCE_BINS,
                      r_bins: np.ndarray = DEFAULT_R_BINS,
                      compression: CompressionDiagrams | None = None) -> dict[str, np.ndarray]:
    """All measures of one snapshot, as a flat dict of numpy arrays (keys :data:`MEASURE_KEYS`).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    friction : {"static", "kinetic"}
        The run's friction model (:func:`~forcetopo.measures.friction_of`), for rattlers.
    thresholds : (T,) array_like of float, optional
        Force thresholds F̄ (default :data:`DEFAULT_THRESHOLDS`) [1].
    resolution : float, optional
        Force-image resolution for ``b0``/``b1`` [pixels per d_ave].
    min_hole_area : int, optional
        Holes smaller than this are left out of ``b1`` [pixels]; default
        :func:`forcetopo.homology.min_hole_area_for` of ``resolution``.
    force_bins : array_like of float, optional
        Bin edges of ``pdf`` [1].
    r_bins : array_like of float, optional
        Bin edges of ``gr`` [d_ave].
    compression : CompressionDiagrams, optional
        Follows the compression this snapshot belongs to (snapshots given in order): the
        ``change_*`` keys are the distances to the diagrams of the snapshot measured with the
        same ``compression`` before; without it (or for the first) they are NaN.

    Returns
    -------
    dict of str to ndarray
        float64, int64 or bool arrays, 0-d for scalars:

        - ``rho`` packing fraction, ``n`` number of bulk disks, ``mean_force`` ``<F>``
          [average-disk mass * d_ave / tau_c**2];
        - ``z``, ``z_no_rattlers``, ``n_rattlers``: :func:`~forcetopo.measures.coordination`;
        - per threshold: ``b0``, ``b1`` of the force image ``image > t`` (of a periodic box:
          on the torus, ``b1`` the network loops, the torus's own loops left out)
          (:func:`forcetopo.raster.snapshot_image`, :func:`forcetopo.homology.betti_curve`),
          ``b0_network`` (:func:`~forcetopo.measures.network_curve`), ``np`` (disks with
          ``F̄ > t``), ``spans_x``, ``spans_y``, ``mean_cluster_size`` = ``np / b0_network``
          (NaN where ``b0_network`` is 0);
        - ``pdf``: P(F̄) (:func:`~forcetopo.measures.force_pdf`); ``gr``: g(r)
          (:func:`~forcetopo.measures.snapshot_rdf`);
        - the persistence measures of the force image and of the interaction complex
          (:data:`~forcetopo.measures.persistence.PERSISTENCE_KEYS`): total persistence
          ``tp_*``, points with lifetime above each threshold ``persistent_*``, distance to
          the previous snapshot's diagrams ``change_*``.

    Notes
    -----
    Every threshold comparison is ``F̄ > t`` (strict), as in the images.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Figs. 2-6.
    """
    from ..homology import betti_curve, min_hole_area_for
    from ..raster import snapshot_image
    from .persistence import persistence_measures, snapshot_diagrams

    friction = as_friction(friction)
    t = as_thresholds(thresholds)
    if np.any(t < 0):
        raise InputError(f"thresholds must be >= 0 (F̄ >= 0; below 0 the image background "
                         f"would count as foreground), got minimum {t.min()}")
    fbins = as_bins(force_bins, "force_bins")
    rbins = as_bins(r_bins, "r_bins")
    if min_hole_area is None:
        min_hole_area = min_hole_area_for(resolution)
    n = snapshot.n
    if n == 0:
        raise InputError("snapshot has no disks; measures need at least one")
    check_snapshot_arrays(snapshot)
    force = np.asarray(snapshot.force, dtype=np.float64)
    fbar = snapshot.normalized_force
    coord = snapshot_coordination(snapshot, friction=friction)
    net = snapshot_network(snapshot, t)
    image = snapshot_image(snapshot, resolution=resolution)
    curve = betti_curve(image.image, t, min_hole_area=min_hole_area,
                        periodic=all(image.periodic))
    size = cluster_ratios(net.b0, net.n_above, n).mean_cluster_size
    diagrams = snapshot_diagrams(snapshot, image=image.image)
    previous = compression.step(diagrams) if compression is not None else None
    persistence = persistence_measures(diagrams, t, previous=previous)
    return {
        "rho": np.asarray(snapshot.rho, dtype=np.float64),
        "n": np.asarray(n, dtype=np.int64),
        "z": np.asarray(coord.z, dtype=np.float64),
        "z_no_rattlers": np.asarray(coord.z_no_rattlers, dtype=np.float64),
        "n_rattlers": np.asarray(coord.n_rattlers, dtype=np.int64),
        "mean_force": np.asarray(np.mean(force), dtype=np.float64),
        "b0": curve.b0.astype(np.int64),
        "b1": curve.b1.astype(np.int64),
        "b0_network": net.b0,
        "np": net.n_above,
        "spans_x": net.spans_x,
        "spans_y": net.spans_y,
        "mean_cluster_size": size,
        "pdf": force_pdf(fbar, fbins),
        "gr": snapshot_rdf(snapshot, rbins),
        **persistence,
    }
