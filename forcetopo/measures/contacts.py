"""Contacts of a snapshot and the coordination number Z, with and without rattlers.

A *contact* is a row of ``Snapshot.contacts`` whose ``contact_normal_force`` is positive
(repulsive): the two disks overlap and push each other apart. The simulator records every
overlapping pair at the snapshot step; a pair that still overlaps while its dashpot pulls
(``F_n <= 0``, the end of a collision) is not counted.

Wall contacts: the paper does not say how Z treats them. Here a wall disk is not a particle
(it is not in ``N``), but a bulk disk's contact with a wall counts as one contact *of that
disk*: ``Z = (2 M_bulk + M_wall) / N``, the same rule as ``Engine.coordination``. Walls are
never rattlers, so a wall contact also counts towards keeping a disk in the rigid backbone.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import InputError
from .._validation import as_friction, as_pairs, snapshot_contact_rows

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = [
    "RATTLER_MIN_CONTACTS",
    "WALL_BITS",
    "Coordination",
    "bulk_contacts",
    "wall_contacts",
    "contact_counts",
    "find_rattlers",
    "coordination",
    "snapshot_coordination",
    "friction_of",
]

#: A disk with fewer contacts than this is a rattler: 3 with kinetic friction only (no
#: tangential force at rest, so a disk needs d + 1 = 3 normal forces to be held), 2 with
#: static friction.
RATTLER_MIN_CONTACTS = {"kinetic": 3, "static": 2}

#: Bit of each wall in the wall masks of :func:`wall_contacts`: left, right, bottom, top
#: (wall ids -1, -2, -3, -4 of ``Snapshot.contacts``).
WALL_BITS = {-1: 1, -2: 2, -3: 4, -4: 8}


class Coordination(NamedTuple):
    """Coordination numbers of one packing.

    Attributes
    ----------
    z : float
        Contacts per bulk disk, ``(2 M_bulk + M_wall) / N`` (NaN if ``N = 0``) [1].
    z_no_rattlers : float
        The same over the disks left after iterative rattler removal, counting only their
        contacts with each other and with walls (NaN if none is left) [1].
    n_rattlers : int
        Number of disks removed as rattlers.
    rattlers : (N,) ndarray of bool
        Which disks are rattlers.
    """

    z: float
    z_no_rattlers: float
    n_rattlers: int
    rattlers: np.ndarray


def _positive(snapshot: Snapshot, repulsive_only: bool = True) -> np.ndarray:
    """Rows of ``snapshot.contacts`` with a positive normal force (all recorded rows, i.e.
    every overlapping pair, with ``repulsive_only=False``), as (M, 2) int64."""
    pairs, fn = snapshot_contact_rows(snapshot)
    return pairs[fn > 0] if repulsive_only else pairs


def bulk_contacts(snapshot: Snapshot, *, repulsive_only: bool = True) -> np.ndarray:
    """Disk-disk contacts (positive normal force) of a snapshot.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    repulsive_only : bool, optional
        False: every recorded (overlapping) pair, also those whose dashpot pulls.

    Returns
    -------
    pairs : (M, 2) ndarray of int64
        Indices of the two bulk disks of each contact.
    """
    pairs = _positive(snapshot, repulsive_only)
    return np.ascontiguousarray(pairs[(pairs >= 0).all(axis=1)])


def wall_contacts(snapshot: Snapshot, *, repulsive_only: bool = True) -> np.ndarray:
    """Which walls each disk touches (positive normal force), as a bit mask.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    repulsive_only : bool, optional
        False: every recorded (overlapping) wall contact, also those whose dashpot pulls.

    Returns
    -------
    walls : (N,) ndarray of uint8
        Sum of :data:`WALL_BITS` of the walls the disk is in contact with: 1 left, 2 right,
        4 bottom, 8 top.
    """
    pairs = _positive(snapshot, repulsive_only)
    wall_rows = pairs[(pairs < 0).sum(axis=1) == 1]  # one disk, one wall
    disk = wall_rows.max(axis=1)
    wall = wall_rows.min(axis=1)
    bits = np.zeros(snapshot.n, dtype=np.uint8)
    for wid, bit in WALL_BITS.items():
        bits[disk[wall == wid]] |= np.uint8(bit)
    return bits


def contact_counts(n: int, pairs: np.ndarray, *, active: np.ndarray | None = None) -> np.ndarray:
    """Number of contacts of each disk (a wall contact counts once for its disk).

    Parameters
    ----------
    n : int
        Number of bulk disks.
    pairs : (M, 2) array_like of int
        Contacts; entries -1..-4 are walls (always present).
    active : (N,) ndarray of bool, optional
        Count only contacts between active disks (or an active disk and a wall); inactive
        disks get 0.

    Returns
    -------
    counts : (N,) ndarray of int64
    """
    pairs = as_pairs(pairs, n, walls=True)
    if active is None:
        active = np.ones(n, dtype=bool)
    on = np.concatenate([active, np.ones(4, dtype=bool)])  # index -1..-4 wraps to the walls
    keep = on[pairs[:, 0]] & on[pairs[:, 1]]
    ends = pairs[keep].reshape(-1)
    counts = np.bincount(ends[ends >= 0], minlength=n).astype(np.int64)
    counts[~active] = 0
    return counts


def find_rattlers(n: int, pairs: np.ndarray, *, min_contacts: int) -> np.ndarray:
    """Rattlers by iterative removal: drop every disk with fewer than ``min_contacts``
    contacts, recount the rest without the dropped disks, repeat until none is dropped.

    Parameters
    ----------
    n : int
        Number of bulk disks.
    pairs : (M, 2) array_like of int
        Contacts; entries -1..-4 are walls (never removed).
    min_contacts : int
        3 with kinetic friction only, 2 with static friction (:data:`RATTLER_MIN_CONTACTS`).

    Returns
    -------
    rattlers : (N,) ndarray of bool

    Examples
    --------
    A triangle of three disks, plus a fourth disk touching one of them:

    >>> find_rattlers(4, [[0, 1], [1, 2], [0, 2], [2, 3]], min_contacts=2).tolist()
    [False, False, False, True]
    """
    if isinstance(min_contacts, bool) or not isinstance(min_contacts, (int, np.integer)) \
            or min_contacts < 0:
        raise InputError(f"min_contacts must be an integer >= 0, got {min_contacts!r}")
    pairs = as_pairs(pairs, n, walls=True)
    active = np.ones(n, dtype=bool)
    while True:
        counts = contact_counts(n, pairs, active=active)
        drop = active & (counts < min_contacts)
        if not drop.any():
            return ~active
        active &= ~drop


def coordination(n: int, pairs: np.ndarray, *, friction: str) -> Coordination:
    """Coordination number Z with and without rattlers.

    Parameters
    ----------
    n : int
        Number of bulk disks.
    pairs : (M, 2) array_like of int
        Contacts (positive normal force); entries -1..-4 are walls.
    friction : {"static", "kinetic"}
        Chooses the rattler rule (:data:`RATTLER_MIN_CONTACTS`).

    Returns
    -------
    Coordination

    Notes
    -----
    A bulk-bulk contact counts for both disks, a wall contact once for its disk (walls are
    not particles); see the module docstring.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Figs. 2c and 6c.

    Examples
    --------
    Four disks in a ring (each touches two): all rattlers with kinetic friction only.

    >>> c = coordination(4, [[0, 1], [1, 2], [2, 3], [0, 3]], friction="kinetic")
    >>> c.z, c.n_rattlers
    (2.0, 4)
    """
    friction = as_friction(friction)
    pairs = as_pairs(pairs, n, walls=True)
    counts = contact_counts(n, pairs)
    z = float(counts.sum() / n) if n else float("nan")
    rattlers = find_rattlers(n, pairs, min_contacts=RATTLER_MIN_CONTACTS[friction])
    kept = ~rattlers
    n_kept = int(kept.sum())
    kept_counts = contact_counts(n, pairs, active=kept)
    z_nr = float(kept_counts.sum() / n_kept) if n_kept else float("nan")
    return Coordination(z=z, z_no_rattlers=z_nr, n_rattlers=int(rattlers.sum()),
                        rattlers=rattlers)


def snapshot_coordination(snapshot: Snapshot, *, friction: str) -> Coordination:
    """:func:`coordination` of a snapshot's contacts with a positive normal force.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    friction : {"static", "kinetic"}

    Returns
    -------
    Coordination
    """
    return coordination(snapshot.n, _positive(snapshot), friction=friction)


def friction_of(config: Mapping[str, Any] | Any) -> str:
    """The friction model of a run, for the rattler rule: ``"static"`` if ``kt > 0`` and
    ``mu > 0``, else ``"kinetic"``.

    ``"kinetic"`` stands for "no tangential force at rest": with ``kt = 0`` the tangential
    force is viscous only, and with ``mu = 0`` (the paper's mu sweep starts there) the
    Coulomb cap ``mu |F_n|`` is zero whatever ``kt``, so the disks are frictionless and
    need ``d + 1 = 3`` contacts either way.

    Parameters
    ----------
    config : Mapping or SimulationConfig
        A run's parameters (``RunData.config``, a ``SimulationConfig``, or a dict), read for
        ``kt`` [average-disk mass / tau_c**2] and ``mu`` [1] (taken as positive when
        absent).

    Returns
    -------
    str

    Examples
    --------
    >>> friction_of({"kt": 3.95}), friction_of({"kt": 0.0}), friction_of({"kt": 3.95, "mu": 0})
    ('static', 'kinetic', 'kinetic')
    """
    def get(name):
        return config[name] if isinstance(config, Mapping) else getattr(config, name)

    try:
        kt = float(get("kt"))
    except (KeyError, AttributeError, TypeError, ValueError):
        raise InputError("config has no numeric 'kt' (tangential spring constant); pass the "
                         "run's parameters, e.g. read_run(path).config") from None
    if not np.isfinite(kt) or kt < 0:
        raise InputError(f"config 'kt' must be finite and >= 0, got {kt}")
    try:
        mu = float(get("mu"))
    except (KeyError, AttributeError):
        mu = 1.0
    except (TypeError, ValueError):
        raise InputError("config 'mu' (friction coefficient) must be a number") from None
    if not np.isfinite(mu) or mu < 0:
        raise InputError(f"config 'mu' must be finite and >= 0, got {mu}")
    return "static" if kt > 0 and mu > 0 else "kinetic"
