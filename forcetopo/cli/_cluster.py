"""``--scheduler`` and ``--workers`` of the commands that run ensembles (``ensemble``,
``reproduce``)."""

from __future__ import annotations

import argparse


def connect_scheduler(args: argparse.Namespace):
    """The Dask client of ``--scheduler`` (None without it); an InputError if ``--workers`` is
    given too, since the cluster's workers then run the realizations."""
    if not args.scheduler:
        return None
    if args.workers is not None:
        from ..errors import InputError

        raise InputError("--workers applies to the local pool; with --scheduler the "
                         "cluster's workers run the realizations: drop --workers")
    from ..ensemble.distributed import connect

    return connect(args.scheduler)
