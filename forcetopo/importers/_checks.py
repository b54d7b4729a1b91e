"""Numba kernels of the import's contact checks: one pass over a frame's contact rows, no
temporary arrays (the import holds at most about two frames in memory)."""

from __future__ import annotations

import numpy as np

from .._numba import jit

__all__ = ["first_bad_contact", "coulomb_count"]


@jit
def _first_bad(pos, rad, pa, pb, code, rows, given, has_given, gap, dist_tol, span):
    far = -1
    off = -1
    for k in range(rows.size):
        r = rows[k]
        if code[r]:
            continue
        i, j = pa[r], pb[r]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        if span[0] > 0:
            dx -= span[0] * np.round(dx / span[0])
        if span[1] > 0:
            dy -= span[1] * np.round(dy / span[1])
        d = np.sqrt(dx * dx + dy * dy)
        reach = rad[i] + rad[j]
        if off < 0 and has_given and abs(given[r] - d) > dist_tol * reach:
            off = k
        if far < 0 and not (d - reach <= gap * reach):
            far = k
        if far >= 0 and (off >= 0 or not has_given):
            break
    return far, off


def first_bad_contact(pos: np.ndarray, rad: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                      code: np.ndarray, rows: np.ndarray, given: np.ndarray | None, *,
                      gap: float, dist_tol: float = 1e-3,
                      span: tuple[float, float] = (0.0, 0.0)) -> tuple[int, int]:
    """The first of ``rows`` (indices into the row arrays) whose two particles are farther
    apart than touching allows, and the first whose source distance ``given`` differs from
    the positions'; -1 where none.

    Parameters
    ----------
    pos : (P, 2) ndarray
        Particle centres [source length], indexed by ``pa``, ``pb``.
    rad : (P,) ndarray
    pa, pb : (M,) ndarray of int64
        The rows' two particle indices; rows with ``code`` set (walls) are skipped.
    given : (M,) ndarray or None
        The source's centre distance of each row (LAMMPS ``pair/local dist``).
    gap : float
        Largest gap allowed, as a fraction of ``r_i + r_j``.
    dist_tol : float
        Largest difference of ``given`` from the positions' distance, as a fraction of
        ``r_i + r_j``.
    span : (2,) floats
        Periodic lengths in x and y for the minimum image (0: not periodic).
    """
    has = given is not None
    g = np.asarray(given, dtype=np.float64) if has else np.empty(0)
    far, off = _first_bad(np.ascontiguousarray(pos, dtype=np.float64),
                          np.ascontiguousarray(rad, dtype=np.float64),
                          np.ascontiguousarray(pa, dtype=np.int64),
                          np.ascontiguousarray(pb, dtype=np.int64),
                          np.ascontiguousarray(code, dtype=np.bool_),
                          np.ascontiguousarray(rows, dtype=np.int64), g, has, float(gap),
                          float(dist_tol), np.asarray(span, dtype=np.float64))
    return int(far), int(off)


@jit
def _coulomb(fn, ft, mu):
    over = 0
    checked = 0
    for k in range(fn.size):
        if fn[k] != 0:
            checked += 1
            if abs(ft[k]) > mu * abs(fn[k]) * (1 + 1e-9):
                over += 1
    return over, checked


def coulomb_count(fn: np.ndarray, ft: np.ndarray, mu: float) -> tuple[int, int]:
    """Rows with ``|ft| > mu |fn|`` (beyond rounding) among those with ``fn != 0``, and how
    many rows those are."""
    over, checked = _coulomb(np.ascontiguousarray(fn, dtype=np.float64),
                             np.ascontiguousarray(ft, dtype=np.float64), float(mu))
    return int(over), int(checked)
