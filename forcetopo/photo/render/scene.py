"""What a synthetic photo shows: disks in pixels and contact forces in newtons, their CSV files.

Conventions (``docs/render.md``):

- Disks: centres as 0-based ``(row, col)`` [pixels] (pixel centres at integers, as
  :func:`forcetopo.photo.read_centers` returns them), radii [pixels]. The disks CSV has columns
  ``x,y,r`` with ``x`` = column and ``y`` = row in a given index base (1 for MATLAB/PeGS files,
  as ``analyze --centers``).
- Contacts: ``i, j`` 0-based disk indices (rows of the disks file), ``j = -1`` a boundary
  contact on disk ``i``; ``fn >= 0`` compressive, ``ft`` [N]. The force on disk ``i`` is
  ``-fn n + ft t``, ``n`` the unit vector from the centre of ``i`` to the contact point, ``t =
  (-n_y, n_x)``, in image coordinates (x = column, y = row, y down); disk ``j`` feels the
  opposite, which is the same ``fn`` and ``ft`` seen from ``j`` (its ``n`` and ``t`` are the
  negatives). ``angle`` [rad] is the direction of ``n`` from the centre of ``i``: for
  ``j >= 0`` it is always the line of centres (a given value is ignored), for ``j = -1`` it
  must be given. Each disk's contact point lies on its own rim.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass

import numpy as np

from ..._atomic import write_text_atomically
from ...errors import InputError

__all__ = [
    "ContactForces",
    "Scene",
    "DiskLoads",
    "disk_loads",
    "read_contacts_csv",
    "write_contacts_csv",
    "write_disks_csv",
]


@dataclass(frozen=True)
class ContactForces:
    """Contact forces in the render's conventions (module docstring).

    Attributes
    ----------
    i, j : (M,) ndarray of int64
        Disk indices; ``j = -1`` a boundary contact.
    fn, ft : (M,) ndarray of float64
        Normal (compressive >= 0) and tangential force [N].
    angle : (M,) ndarray of float64
        Direction [rad] of the contact point seen from the centre of ``i`` (NaN where not
        known; required for ``j = -1``).
    """

    i: np.ndarray
    j: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    angle: np.ndarray

    @classmethod
    def from_arrays(cls, i, j, fn, ft, angle=None) -> "ContactForces":
        """Build from array-likes (``angle`` defaults to NaN everywhere)."""
        i = np.atleast_1d(np.asarray(i)).astype(np.int64)
        m = i.shape[0]
        j = np.atleast_1d(np.asarray(j)).astype(np.int64)
        fn = np.atleast_1d(np.asarray(fn, dtype=float))
        ft = np.atleast_1d(np.asarray(ft, dtype=float))
        angle = (np.full(m, np.nan) if angle is None
                 else np.atleast_1d(np.asarray(angle, dtype=float)))
        for name, arr in (("j", j), ("fn", fn), ("ft", ft), ("angle", angle)):
            if arr.shape != (m,):
                raise InputError(f"contacts: {name} has {arr.shape} values, i has {m}")
        return cls(i, j, fn, ft, angle)

    @classmethod
    def empty(cls) -> "ContactForces":
        return cls.from_arrays([], [], [], [], [])

    def __len__(self) -> int:
        return int(self.i.shape[0])

    def validate(self, n_disks: int, source: str = "contacts") -> None:
        """Raise :class:`InputError` on indices outside ``0..n_disks-1`` (``j`` also ``-1``),
        ``i == j``, negative or non-finite forces, or a boundary contact without an angle."""
        def where(k):
            return f"{source}: contact {k} (i={self.i[k]}, j={self.j[k]})"
        bad = np.flatnonzero((self.i < 0) | (self.i >= n_disks))
        if bad.size:
            raise InputError(f"{where(bad[0])}: i must be a disk index 0..{n_disks - 1}")
        bad = np.flatnonzero((self.j < -1) | (self.j >= n_disks))
        if bad.size:
            raise InputError(f"{where(bad[0])}: j must be a disk index 0..{n_disks - 1} or -1 "
                             "(boundary)")
        bad = np.flatnonzero(self.i == self.j)
        if bad.size:
            raise InputError(f"{where(bad[0])}: a disk cannot touch itself")
        bad = np.flatnonzero(~np.isfinite(self.fn) | ~np.isfinite(self.ft))
        if bad.size:
            raise InputError(f"{where(bad[0])}: fn and ft must be finite numbers [N]")
        bad = np.flatnonzero(self.fn < 0)
        if bad.size:
            raise InputError(f"{where(bad[0])}: fn = {self.fn[bad[0]]} < 0; fn is the "
                             "compressive normal force [N], >= 0")
        bad = np.flatnonzero((self.j == -1) & ~np.isfinite(self.angle))
        if bad.size:
            raise InputError(f"{where(bad[0])}: a boundary contact (j = -1) needs its angle "
                             "[rad] (column 'angle')")


@dataclass(frozen=True)
class Scene:
    """Disks and contact forces to render.

    Attributes
    ----------
    centers : (N, 2) ndarray of float64
        0-based ``(row, col)`` [pixels].
    radii : (N,) ndarray of float64
        [pixels]
    contacts : ContactForces
    shape : (H, W)
        Image size [pixels].
    """

    centers: np.ndarray
    radii: np.ndarray
    contacts: ContactForces
    shape: tuple[int, int]

    @classmethod
    def build(cls, centers, radii, contacts: ContactForces, shape=None, *,
              margin: float = 1.0) -> "Scene":
        """Validate and build; ``shape`` defaults to the disks' extent from pixel 0 plus
        ``margin`` pixels."""
        centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        radii = np.atleast_1d(np.asarray(radii, dtype=float))
        if radii.shape != (centers.shape[0],):
            raise InputError(f"{centers.shape[0]} centres but {radii.size} radii")
        if centers.shape[0] == 0:
            raise InputError("no disks to render")
        if not (np.isfinite(centers).all() and np.isfinite(radii).all() and (radii > 0).all()):
            raise InputError("disk centres must be finite and radii > 0 [pixels]")
        contacts.validate(centers.shape[0])
        if shape is None:
            shape = (int(math.ceil(float(np.max(centers[:, 0] + radii)) + margin)) + 1,
                     int(math.ceil(float(np.max(centers[:, 1] + radii)) + margin)) + 1)
        shape = tuple(int(s) for s in shape)
        if len(shape) != 2 or min(shape) < 1:
            raise InputError(f"image size must be two positive integers, got {shape}")
        return cls(np.ascontiguousarray(centers), np.ascontiguousarray(radii), contacts, shape)


@dataclass(frozen=True)
class DiskLoads:
    """Per-disk contact loads in CSR form: disk ``d``'s contacts are ``start[d]:start[d+1]``.

    Attributes
    ----------
    start : (N + 1,) ndarray of int64
    angle, fn, ft : (2 M_pair + M_boundary,) ndarray of float64
        Contact direction seen from that disk [rad] and the forces [N] in its frame.
    """

    start: np.ndarray
    angle: np.ndarray
    fn: np.ndarray
    ft: np.ndarray

    def of(self, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(angles, fn, ft)`` of disk ``d``."""
        s = slice(self.start[d], self.start[d + 1])
        return self.angle[s], self.fn[s], self.ft[s]


def contact_angles(centers: np.ndarray, contacts: ContactForces) -> np.ndarray:
    """Direction [rad] of each contact seen from the centre of ``i``: the line of centres for
    ``j >= 0``, the given angle for ``j = -1``."""
    angle = contacts.angle.copy()
    pair = contacts.j >= 0
    d = centers[contacts.j[pair]] - centers[contacts.i[pair]]
    angle[pair] = np.arctan2(d[:, 0], d[:, 1])
    return angle


def disk_loads(centers, contacts: ContactForces) -> DiskLoads:
    """Assemble each disk's loads: contact ``(i, j)`` acts on ``i`` at ``angle`` and on ``j``
    at ``angle + pi``, with the same ``fn`` and ``ft`` (module docstring)."""
    centers = np.asarray(centers, dtype=float)
    n = centers.shape[0]
    contacts.validate(n)
    angle = contact_angles(centers, contacts)
    pair = contacts.j >= 0
    disk = np.concatenate([contacts.i, contacts.j[pair]])
    ang = np.concatenate([angle, angle[pair] + math.pi])
    fn = np.concatenate([contacts.fn, contacts.fn[pair]])
    ft = np.concatenate([contacts.ft, contacts.ft[pair]])
    order = np.argsort(disk, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(disk, minlength=n), out=start[1:])
    ang = np.angle(np.exp(1j * ang[order]))  # wrap to (-pi, pi]
    return DiskLoads(start, ang, fn[order], ft[order])


# --- CSV files --------------------------------------------------------------------------------


def write_disks_csv(path, centers, radii, *, index_base: int = 1) -> None:
    """Write ``x,y,r`` [pixels] (``x`` = column, ``y`` = row, in ``index_base``) atomically,
    readable by :func:`forcetopo.photo.read_centers` with the same index base."""
    out = io.StringIO()
    out.write("x,y,r\n")
    for (row, col), r in zip(np.asarray(centers, float), np.asarray(radii, float)):
        out.write(f"{float(col) + index_base!r},{float(row) + index_base!r},{float(r)!r}\n")
    write_text_atomically(path, out.getvalue())


def write_contacts_csv(path, centers, contacts: ContactForces) -> None:
    """Write ``i,j,fn,ft,angle`` (0-based disk rows, newtons, radians; the angle of every
    contact, the line of centres for ``j >= 0``) atomically."""
    angle = contact_angles(np.asarray(centers, float), contacts)
    out = io.StringIO()
    out.write("i,j,fn,ft,angle\n")
    for k in range(len(contacts)):
        out.write(f"{int(contacts.i[k])},{int(contacts.j[k])},{float(contacts.fn[k])!r},"
                  f"{float(contacts.ft[k])!r},{float(angle[k])!r}\n")
    write_text_atomically(path, out.getvalue())


_REQUIRED = ("i", "j", "fn", "ft")


def read_contacts_csv(path: str | os.PathLike) -> ContactForces:
    """Read a contacts CSV with a header naming ``i, j, fn, ft`` and optionally ``angle`` (in any
    order; other columns, e.g. a solver's ``fn_err``, are ignored; an empty ``angle`` is NaN).

    Raises
    ------
    InputError
        Missing file or columns, non-numbers; the message names the file and line. Index and
        force checks are :meth:`ContactForces.validate` (done when rendering).
    """
    path = os.fspath(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError(f"{path}: no such contacts file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read contacts file ({exc})") from None
    lines = [(n, [c.strip() for c in row]) for n, row in enumerate(rows, 1)
             if any(c.strip() for c in row)]
    if not lines:
        raise InputError(f"{path}: empty contacts file; expected a header i,j,fn,ft[,angle]")
    header = [c.lower() for c in lines[0][1]]
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise InputError(f"{path}: line {lines[0][0]}: header lacks column(s) "
                         f"{', '.join(missing)}; expected i,j,fn,ft[,angle] (0-based disk rows, "
                         "j = -1 boundary, forces in N, angle in rad)")
    col = {name: header.index(name) for name in (*_REQUIRED, "angle") if name in header}
    values = {name: [] for name in (*_REQUIRED, "angle")}
    for lineno, row in lines[1:]:
        try:
            for name in _REQUIRED:
                text = row[col[name]]
                values[name].append(int(text) if name in "ij" else float(text))
            text = row[col["angle"]] if "angle" in col and col["angle"] < len(row) else ""
            values["angle"].append(float(text) if text else math.nan)
        except IndexError:
            raise InputError(f"{path}: line {lineno}: expected columns "
                             f"{','.join(lines[0][1])}, got {len(row)} value(s)") from None
        except ValueError:
            raise InputError(f"{path}: line {lineno}: i, j must be integers and fn, ft, angle "
                             f"numbers, got {','.join(row)!r}") from None
    return ContactForces.from_arrays(values["i"], values["j"], values["fn"], values["ft"],
                                     values["angle"])
