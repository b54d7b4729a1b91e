"""The options of an ensemble run as two records, their defaults from :mod:`forcetopo.defaults`.

:class:`MeasureOptions` holds what every snapshot is measured with (thresholds, image
resolution, hole size, bins) and gives the parameters stored in the manifest;
:class:`EnsembleOptions` adds how the realizations are run (seeds, pool or cluster, retries,
flushing, progress, hang detection). :func:`~forcetopo.ensemble.run.run_ensemble`,
:func:`~forcetopo.ensemble.run.run_sweep` and :func:`~forcetopo.ensemble.run.run_ensembles`
take the fields of :class:`EnsembleOptions` as keywords.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import defaults
from .._validation import as_count, as_increasing
from ..errors import InputError

__all__ = ["MeasureOptions", "EnsembleOptions", "measure_parameters"]


@dataclass(frozen=True)
class MeasureOptions:
    """What every snapshot of an ensemble is measured with.

    Attributes
    ----------
    thresholds : 1-D array, optional
        F̄ thresholds [mean particle force]; None: ``forcetopo.measures.DEFAULT_THRESHOLDS``
        (``defaults.THRESHOLDS``).
    resolution : float
        Image resolution [pixels per d_ave] (``defaults.RESOLUTION``).
    min_hole_area : int or None
        Smallest hole counted in B1 [pixels]; None: the homology default for ``resolution``.
    force_bins, r_bins : 1-D arrays, optional
        Bin edges of P(F̄) [mean particle force] and g(r) [d_ave]; None: ``defaults.FORCE_BINS``
        and ``defaults.R_BINS``.
    """

    thresholds: Sequence[float] | np.ndarray | None = None
    resolution: float = defaults.RESOLUTION
    min_hole_area: int | None = None
    force_bins: Sequence[float] | np.ndarray | None = None
    r_bins: Sequence[float] | np.ndarray | None = None

    def parameters(self) -> dict[str, Any]:
        """The checked parameters as stored in the manifest (plain floats and lists).

        Raises
        ------
        InputError
            A value that is not finite, not increasing or out of range (the message names it).
        """
        from ..measures import DEFAULT_FORCE_BINS, DEFAULT_R_BINS, DEFAULT_THRESHOLDS

        resolution, min_hole_area = self.resolution, self.min_hole_area
        if isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.number)) \
                or not (math.isfinite(resolution) and resolution > 0):
            raise InputError(f"resolution={resolution!r} is invalid: give pixels per d_ave > 0 "
                             f"(default {defaults.RESOLUTION:g})")
        if min_hole_area is not None and (isinstance(min_hole_area, bool) or not isinstance(
                min_hole_area, (int, np.integer)) or min_hole_area < 0):
            raise InputError(f"min_hole_area={min_hole_area!r} is invalid: give pixels >= 0 "
                             "or None")
        return {
            "thresholds": as_increasing("thresholds", DEFAULT_THRESHOLDS if self.thresholds
                                      is None else self.thresholds, min_len=1),
            "resolution": float(resolution),
            "min_hole_area": None if min_hole_area is None else int(min_hole_area),
            "force_bins": as_increasing("force_bins", DEFAULT_FORCE_BINS if self.force_bins
                                      is None else self.force_bins, min_len=2),
            "r_bins": as_increasing("r_bins", DEFAULT_R_BINS if self.r_bins is None
                                  else self.r_bins, min_len=2),
        }


@dataclass(frozen=True)
class EnsembleOptions(MeasureOptions):
    """How the realizations of ensembles are run and measured (the keywords of
    :func:`~forcetopo.ensemble.run.run_ensembles`).

    Attributes
    ----------
    thresholds, resolution, min_hole_area, force_bins, r_bins
        The measures' options, see :class:`MeasureOptions`.
    seed : int
        Root seed (:func:`~forcetopo.ensemble.seeds.realization_seeds`; ``defaults.SEED``).
    workers : int, optional
        Local processes (default: the usable cores, at most one per unfinished realization).
    client : distributed.Client, optional
        Run on this Dask cluster instead (its workers must see the directories at the same
        path).
    retries : int
        Further attempts after a failed one (``defaults.RETRIES``; a numerical blow-up is not
        retried: it would fail the same way).
    flush_seconds : float
        Least time between rewrites of each run file [s] (``defaults.FLUSH_SECONDS``); a killed
        worker loses at most this much of its realization.
    progress : bool or None
        One progress bar on stderr when it is a terminal (False: never).
    hang_seconds : float, optional
        Time without progress after which a realization is declared hung: its worker is
        ended and the realization resumes from its checkpoint, charged an attempt [s].
        Default: from each realization's expected cost
        (:func:`~forcetopo.ensemble.heartbeat.hang_timeout`, at least five minutes).
    """

    seed: int = defaults.SEED
    workers: int | None = None
    client: Any = None
    retries: int = defaults.RETRIES
    flush_seconds: float = defaults.FLUSH_SECONDS
    progress: bool | None = True
    hang_seconds: float | None = None

    @property
    def measures(self) -> MeasureOptions:
        """The measures' options alone."""
        return MeasureOptions(**{f.name: getattr(self, f.name)
                                 for f in dataclasses.fields(MeasureOptions)})

    def check(self, realizations: int) -> None:
        """Refuse bad run options for ensembles of ``realizations`` (InputError naming one)."""
        as_count("realizations", realizations, minimum=1,
                     fix="give the number of realizations, at least 1 (paper: 20)")
        as_count("seed", self.seed, minimum=0, fix="give a non-negative root seed")
        as_count("retries", self.retries, minimum=0, fix="give the further attempts per "
                     f"realization, >= 0 (default {defaults.RETRIES})")
        if self.workers is not None:
            as_count("workers", self.workers, minimum=1,
                         fix="give a positive number of processes")
            if self.client is not None:
                raise InputError("workers applies to the local pool; with a Dask client the "
                                 "cluster's workers are used: drop workers (--workers)")
        flush, hang = self.flush_seconds, self.hang_seconds
        if not (isinstance(flush, (int, float)) and flush >= 0):
            raise InputError(f"flush_seconds={flush!r} is invalid: give seconds >= 0")
        if hang is not None and not (isinstance(hang, (int, float)) and hang > 0):
            raise InputError(f"hang_seconds={hang!r} is invalid: give seconds > 0 "
                             "(--hang-seconds), or leave it out for the default from each "
                             "realization's expected cost")


def measure_parameters(**options: Any) -> dict[str, Any]:
    """The measures' parameters as stored in the manifest.

    Parameters
    ----------
    **options
        The fields of :class:`MeasureOptions` (``thresholds``, ``resolution``,
        ``min_hole_area``, ``force_bins``, ``r_bins``); the rest take their defaults.

    Returns
    -------
    dict
        :meth:`MeasureOptions.parameters`.
    """
    return MeasureOptions(**options).parameters()
