"""The DEM engine: 2D frictional disks between four moving rough walls (``docs/model.md``).

:class:`Engine` holds the state of one run and advances it with the Numba kernels of
:mod:`forcetopo.simulate._kernels`; Python is entered only once per :meth:`Engine.run` call.

Model choices ``docs/model.md`` leaves open, fixed here:

- The tangential spring is projected onto the current tangent line every step *without*
  rescaling it to its old length.
- A spring is created (zero) when two disks start to overlap and is dropped as soon as they
  stop overlapping; with ``kt = 0`` no spring is kept at all.
- Wall ``w`` (0 left, 1 right, 2 bottom, 3 top) is a row of disks of diameter 1 at centre
  spacing 1, centred on the midpoint of the initial box side and reaching one disk beyond it
  at both ends: disk ``k`` of the left wall sits at ``(x_left(t), y_mid - M + k)``,
  ``M = ceil((y_top - y_bottom) / 2) + 1``, ``k = 0 .. 2M``; likewise for the other walls.
  With ``wall_rows="affine"`` (the default of runs, ``docs/model.md``) the row
  contracts about its centre with the perpendicular side: disk ``k`` at
  ``y_mid + (k - M) L(t) / L(0)``, ``L`` the distance between the bottom and top centre
  lines, moving along the wall at ``-(k - M) 2 vc / L(0)``; this velocity enters the contact
  forces like any other, and the Verlet rebuild bound uses the fastest wall disk's speed.
- Wall centre lines at step ``s`` are computed as ``initial +- vc * (s * dt)`` (not summed),
  so they are exact for any resume point.
- Contacts and the instantaneous per-particle force refer to the last force evaluation (at
  the predicted positions of the last step taken).

Accuracy: a head-on collision of two average disks lasts the analytic time to 1e-4 at
``dt = 0.02``; its restitution is exact to 1e-4 at ``dt = 0.002`` but at ``dt = 0.02``
it is off by -2% ... +0.6% (``e_n = 0.5``) depending on where in a step the contact starts:
the dashpot force switches on and off discontinuously, which a Gear scheme resolves only to
O(dt).
"""

from __future__ import annotations

import math
import time
import warnings
from typing import NamedTuple

import numpy as np

from ..errors import SimulationError
from . import _kernels as K
from ._contact import pack_law
from .config import WALL_ROWS
from .model import MAX_OVERLAP_FRACTION, damping_from_restitution, mass, moment_of_inertia

__all__ = ["Engine", "OverlapFractions", "WALL_ROWS", "MAX_OVERLAP_FRACTION"]

#: Version of :meth:`Engine.get_state`. 2 added the wall-row parameters to ``par`` (version 1
#: states, all rigid rows, are read and upgraded).
_STATE_VERSION = 2


_ARRAY_KEYS = (
    "g", "frc", "rad", "inv_m", "inv_i", "order", "accum", "fn_sum", "nstart", "nj", "xi", "mb",
    "rec", "ref", "tref", "sstart", "par", "wall0", "wlo", "woff",
)


class Engine:
    """State and time integration of one DEM run.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Disk centres [d_ave].
    radii : (N,) array_like of float
        Disk radii [d_ave].
    velocities : (N, 2) array_like of float, optional
        Initial velocities [d_ave / tau_c]; zero by default.
    angular_velocities : (N,) array_like of float, optional
        Initial angular velocities [1 / tau_c]; zero by default.
    kn, kt : float
        Normal and tangential spring constants [average-disk mass / tau_c**2]; ``kt = 0`` is
        the kinetic-only friction model.
    e_n : float
        Normal restitution of a binary collision of two average disks; fixes ``gamma_n``
        (``gamma_t = gamma_n / 2``).
    mu : float
        Coulomb friction coefficient.
    dt : float
        Time step [tau_c].
    walls : (4,) array_like of float or None
        Wall-disk centre lines ``x_left, x_right, y_bottom, y_top`` [d_ave]; None: open box.
    wall_speed : float
        Inward speed ``vc`` of every wall [d_ave / tau_c].
    skin : float
        Verlet skin of the neighbour list [d_ave]; affects speed only (and the bits of the
        result, through the summation order, never the physics).
    threads : int
        Threads for the per-step kernels; 1 runs serially. The threaded sweep gives the same
        bits as one thread for any count. It is used from :data:`MIN_THREADED_N` (8000) disks
        on (below, ``threads > 1`` warns and runs on one thread), in dense packings
        (:data:`MIN_THREADED_CONTACT_FRACTION`; a looser one runs on one thread, which skips
        the list entries that are not contacts). It pays off only when every
        thread has a core of its own, so a threaded run times stretches of its steps on the
        threads and on one thread and keeps to the faster (:data:`THREAD_STRETCH_STEPS`,
        ``docs/benchmarks.md``).
    wall_rows : {"rigid", "affine"}
        ``"rigid"``: rows of touching disks (spacing 1) that move only inward and slide
        through each other at the corners. ``"affine"``: each row contracts about its centre
        with the perpendicular side of the box (spacing ``L(t) / L(0)``), so the corners keep
        their shape and no corner pocket closes on a disk (``docs/model.md``, "Walls").
        Runs (:class:`~forcetopo.simulate.SimulationConfig`) use affine rows by default; the
        engine's own default stays ``"rigid"``, the rows the LAMMPS benchmarks give both codes
        (``benchmarks/lammps_input.py``).

    Notes
    -----
    Internally the disks are re-sorted by cell at every neighbour-list rebuild; every public
    array is returned in the original order. Results are bit-reproducible: the same inputs
    give the same bits, and :meth:`get_state` / :meth:`from_state` continue a run bit for bit.
    """

    def __init__(self, positions, radii, *, velocities=None, angular_velocities=None,
                 kn: float, kt: float, e_n: float, mu: float, dt: float,
                 walls=None, wall_speed: float = 0.0, skin: float = 0.2, threads: int = 1,
                 wall_rows: str = "rigid"):
        pos = np.ascontiguousarray(positions, dtype=np.float64)
        rad = np.ascontiguousarray(radii, dtype=np.float64)
        n = rad.shape[0]
        if pos.shape != (n, 2):
            raise ValueError(f"positions must have shape ({n}, 2), got {pos.shape}")
        vel = (np.zeros((n, 2)) if velocities is None
               else np.ascontiguousarray(velocities, dtype=np.float64))
        om = (np.zeros(n) if angular_velocities is None
              else np.ascontiguousarray(angular_velocities, dtype=np.float64))
        if vel.shape != (n, 2) or om.shape != (n,):
            raise ValueError("velocities must be (N, 2) and angular_velocities (N,)")
        if not skin > 0.0:
            raise ValueError(f"skin must be positive, got {skin!r}")
        if int(threads) < 1:
            raise ValueError(f"threads must be at least 1, got {threads!r}")
        if wall_rows not in WALL_ROWS:
            raise ValueError(f"wall_rows must be one of {', '.join(WALL_ROWS)}, got {wall_rows!r}")
        gamma_n = damping_from_restitution(e_n, kn)

        # walls
        wall0 = np.full(4, np.nan)
        wlo = np.zeros(4)
        woff = np.zeros(5, dtype=np.int64)
        if walls is not None:
            wall0 = np.asarray(walls, dtype=np.float64).reshape(4).copy()
            for w in range(4):
                lo, hi = (wall0[2], wall0[3]) if w < 2 else (wall0[0], wall0[1])
                m = math.ceil((hi - lo) / 2.0) + 1
                wlo[w] = 0.5 * (lo + hi) - m
                woff[w + 1] = woff[w] + 2 * m + 1
        nw = int(woff[4])
        nt = n + nw

        st: dict = {}
        g = np.zeros((3, 5, nt))
        g[0, 0, :n] = pos[:, 0]
        g[1, 0, :n] = pos[:, 1]
        g[0, 1, :n] = vel[:, 0] * dt
        g[1, 1, :n] = vel[:, 1] * dt
        g[2, 1, :n] = om * dt
        st["g"] = g
        st["frc"] = np.zeros((3, nt))
        r_all = np.full(nt, 0.5)
        r_all[:n] = rad
        st["rad"] = r_all
        inv_m = np.zeros(nt)
        inv_m[:n] = 1.0 / mass(rad)
        st["inv_m"] = inv_m
        st["inv_i"] = 1.0 / moment_of_inertia(rad)
        st["order"] = np.arange(n, dtype=np.int64)
        st["accum"] = np.zeros(n)
        st["fn_sum"] = np.zeros(nt)
        st["nstart"] = np.zeros(n + 1, dtype=np.int64)
        cap = 8 * n + 16
        st["nj"] = np.zeros(cap, dtype=np.int64)
        st["xi"] = np.zeros((2, cap))
        st["mb"] = np.zeros(cap)
        st["rec"] = np.zeros((3, cap))
        st["ref"] = np.zeros((2, n))
        st["tref"] = np.zeros(1)
        st["sstart"] = np.zeros(2, dtype=np.int64)
        par = np.zeros(K.NPAR)
        pack_law(par, kn=kn, kt=kt, gamma_n=gamma_n, mu=mu, dt=dt)
        par[K.P_DT] = dt
        par[K.P_VC] = wall_speed
        par[K.P_SKIN] = skin
        par[K.P_ROWS] = K.ROWS_AFFINE if wall_rows == "affine" else K.ROWS_RIGID
        par[K.P_WALL_VFAC] = 1.0
        if walls is not None:
            par[K.P_LREF_Y] = wall0[3] - wall0[2]
            par[K.P_LREF_X] = wall0[1] - wall0[0]
            if wall_rows == "affine":
                par[K.P_WALL_VFAC] = _affine_speed_factor(woff, par)
        st["par"] = par
        st["wall0"] = wall0
        st["wlo"] = wlo
        st["woff"] = woff
        self._set_state(st, n=n, step=0, accumulated_steps=0, e_n=float(e_n),
                        gamma_n=gamma_n)
        self._set_threads(threads)
        # place walls, build the list, evaluate the initial forces (springs not advanced)
        if nw:
            K.set_walls(n, g, wall0, wlo, woff, wall_speed, dt, 0.0, par)
        lines = K.wall_lines(wall0, wall_speed, 0.0)
        self.nj, self.xi, self.mb, self.rec, self.sstart = K.rebuild(
            n, g, self.rad_all, self.inv_m, self.inv_i, self.order, self.accum, self.nstart,
            self.nj, self.xi, self.mb, self.rec, self.ref, par, lines, wlo, woff, self._rmax,
            kt > 0.0)
        K.forces(n, nt, g, self.frc, self.rad_all, self.inv_m, self.nstart, self.nj, self.xi,
                 self.mb, self.rec, self.fn_sum, par, self.sstart, 0.0, True, True)
        half = 0.5 * dt * dt
        g[0, 2, :n] = half * self.frc[0, :n] * self.inv_m[:n]
        g[1, 2, :n] = half * self.frc[1, :n] * self.inv_m[:n]
        g[2, 2, :n] = half * self.frc[2, :n] * self.inv_i
        self.n_rebuilds = 1

    # ------------------------------------------------------------------ state plumbing
    def _set_state(self, st, *, n, step, accumulated_steps, e_n, gamma_n):
        self.g = st["g"]
        self.frc = st["frc"]
        self.rad_all = st["rad"]
        self.inv_m = st["inv_m"]
        self.inv_i = st["inv_i"]
        self.order = st["order"]
        self.accum = st["accum"]
        self.fn_sum = st["fn_sum"]
        self.nstart = st["nstart"]
        self.nj = st["nj"]
        self.xi = st["xi"]
        self.mb = st["mb"]
        self.rec = st["rec"]
        self.ref = st["ref"]
        self.tref = st["tref"]
        self.sstart = st["sstart"]
        self.par = st["par"]
        self.wall0 = st["wall0"]
        self.wlo = st["wlo"]
        self.woff = st["woff"]
        self.n = int(n)
        self.step = int(step)
        self.accumulated_steps = int(accumulated_steps)
        self.e_n = float(e_n)
        self.gamma_n = float(gamma_n)
        self._rmax = float(self.rad_all[: self.n].max()) if self.n else 0.5

    def get_state(self) -> dict:
        """Everything needed to continue the run bit for bit, as numeric numpy arrays."""
        st = {k: np.array(getattr(self, _attr(k)), copy=True) for k in _ARRAY_KEYS}
        st["n"] = np.array(self.n, dtype=np.int64)
        st["step"] = np.array(self.step, dtype=np.int64)
        st["accumulated_steps"] = np.array(self.accumulated_steps, dtype=np.int64)
        st["e_n"] = np.array(self.e_n)
        st["gamma_n"] = np.array(self.gamma_n)
        st["n_rebuilds"] = np.array(self.n_rebuilds, dtype=np.int64)
        st["state_version"] = np.array(_STATE_VERSION, dtype=np.int64)
        return st

    @classmethod
    def from_state(cls, state: dict, *, threads: int = 1) -> "Engine":
        """Rebuild an engine from :meth:`get_state` output (arrays are copied).

        ``threads`` as in the constructor; it does not change the bits of the result.
        """
        version = int(np.asarray(state["state_version"]))
        if version not in (1, _STATE_VERSION):
            raise ValueError(f"engine state version {version} is not supported "
                             f"(this forcetopo reads versions 1 to {_STATE_VERSION})")
        self = cls.__new__(cls)
        st = {}
        for k in _ARRAY_KEYS:
            if k == "mb" and k not in state:
                continue  # derived from the list; recomputed below (states written before it)
            a = np.asarray(state[k])
            dtype = np.int64 if k in ("order", "nstart", "nj", "woff", "sstart") else np.float64
            st[k] = np.array(a, dtype=dtype, order="C", copy=True)
        if version == 1:  # before the wall-row parameters: rigid rows, the same bits
            st["par"] = _upgrade_par_v1(st["par"], st["wall0"])
        if "mb" not in st:
            n = int(np.asarray(state["n"]))
            owner = np.repeat(np.arange(n), np.diff(st["nstart"]))
            m = int(st["nstart"][n])
            st["mb"] = np.zeros(st["nj"].shape[0])
            st["mb"][:m] = 1.0 / (st["inv_m"][owner] + st["inv_m"][st["nj"][:m]])
        self._set_state(st, n=int(np.asarray(state["n"])), step=int(np.asarray(state["step"])),
                        accumulated_steps=int(np.asarray(state["accumulated_steps"])),
                        e_n=float(np.asarray(state["e_n"])),
                        gamma_n=float(np.asarray(state["gamma_n"])))
        self.n_rebuilds = int(np.asarray(state["n_rebuilds"]))
        self._set_threads(threads)
        return self

    # ------------------------------------------------------------------ parameters
    @property
    def kn(self) -> float:
        return float(self.par[K.P_KN])

    @property
    def kt(self) -> float:
        return float(self.par[K.P_KT])

    @property
    def mu(self) -> float:
        return float(self.par[K.P_MU])

    @property
    def dt(self) -> float:
        return float(self.par[K.P_DT])

    @property
    def wall_speed(self) -> float:
        return float(self.par[K.P_VC])

    @property
    def skin(self) -> float:
        return float(self.par[K.P_SKIN])

    @property
    def wall_rows(self) -> str:
        """Wall-row model: ``"rigid"`` (model.md) or ``"affine"``."""
        return "affine" if self.par[K.P_ROWS] == K.ROWS_AFFINE else "rigid"

    @property
    def has_walls(self) -> bool:
        return bool(self.woff[4] > 0)

    # ------------------------------------------------------------------ time stepping
    @property
    def time(self) -> float:
        """Simulated time ``step * dt`` [tau_c]."""
        return self.step * self.dt

    def run(self, nsteps: int, *, accumulate: bool = False) -> None:
        """Advance ``nsteps`` Gear steps.

        With ``accumulate=True``, every particle's sum of ``|F_n|`` over its contacts (wall
        contacts included) is added to the accumulator after each step.
        """
        nsteps = int(nsteps)
        if nsteps <= 0:
            return
        done = 0
        if self._threads_used() > 1 and nsteps > 1 and self._dense():
            done = self._run_timed(nsteps - 1, bool(accumulate))
        self._run_serial(nsteps - done, bool(accumulate))
        if accumulate:
            self.accumulated_steps += nsteps

    def _run_serial(self, nsteps, accumulate, predicted=False, dmax2=0.0, record=True):
        self.nj, self.xi, self.mb, self.rec, self.sstart, nreb = K.run_steps(
            nsteps, self.step, accumulate, self.n, self.g, self.frc, self.rad_all,
            self.inv_m, self.inv_i, self.order, self.accum, self.fn_sum, self.nstart, self.nj,
            self.xi, self.mb, self.rec, self.ref, self.tref, self.sstart, self.par, self.wall0,
            self.wlo, self.woff, self._rmax, predicted, dmax2, record)
        self.step += nsteps
        self.n_rebuilds += int(nreb)

    def _threads_used(self) -> int:
        """Threads that :meth:`run` uses: 1 below :data:`MIN_THREADED_N` disks."""
        return self.threads if self.n >= MIN_THREADED_N else 1

    def _dense(self) -> bool:
        """More than :data:`MIN_THREADED_CONTACT_FRACTION` of the list entries were contacts
        at the last step (the threaded sweep computes every entry, like the serial dense
        kernel; in looser packings one thread that skips the non-contacts is faster)."""
        m = int(self.nstart[self.n])
        on = int(np.count_nonzero(self.rec[0, :m] > 0.0))
        return m > 0 and on > MIN_THREADED_CONTACT_FRACTION * m

    def _set_threads(self, threads: int) -> None:
        self.threads = int(threads)
        self._threaded_steps = 0  # steps taken by the threaded sweep (for tests)
        # wall-clock seconds per step of the last timed stretch on threads and on one thread
        # (_run_timed), and the stretches run since the start
        self._pace = {"threads": None, "serial": None}
        self._since = 0  # stretches since the slower one was last timed
        self._retry = THREAD_RETRY
        self._cost = None  # relative cost per work unit of the stripes (_stripe_cost)
        if self.threads > 1 and self._threads_used() == 1:
            warnings.warn(f"threads={self.threads} is not used for {self.n} disks (fewer "
                          f"than {MIN_THREADED_N}, where more threads do not pay off, "
                          "docs/benchmarks.md): running on one thread (the results are the "
                          "same)", RuntimeWarning, stacklevel=3)

    def _run_timed(self, nsteps, accumulate) -> int:
        """Advance ``nsteps`` steps in stretches of :data:`THREAD_STRETCH_STEPS`, each on
        the threaded sweep or on one thread, whichever was faster when last timed (wall
        clock); the slower one is timed again after :data:`THREAD_RETRY` stretches (twice as
        many after each retry that finds it still slower, up to :data:`THREAD_RETRY_MAX`), so
        that a core taken by another process sends the run back to one thread and a core set
        free brings the threads back. Both give the same bits. Returns the steps taken (fewer
        than ``nsteps`` if the list has too few stripes to share)."""
        done = 0
        pace = self._pace
        while done < nsteps:
            retry = False
            if not TIMED_STRETCHES:
                mode = "threads"
            elif pace["serial"] is None:  # one thread first: the safe choice on a busy machine
                mode = "serial"
            elif pace["threads"] is None:
                mode = "threads"
            else:
                self._since += 1
                faster = "threads" if pace["threads"] < pace["serial"] else "serial"
                mode = faster
                if self._since >= self._retry:  # time the slower one again
                    mode = "serial" if faster == "threads" else "threads"
                    self._since = 0
                    retry = True
            probe = retry or (TIMED_STRETCHES and pace[mode] is None)
            todo = min(THREAD_PROBE_STEPS if probe else THREAD_STRETCH_STEPS, nsteps - done)
            t0 = time.perf_counter()
            if mode == "threads":
                took = self._run_threaded(todo, accumulate)
            else:
                self._run_serial(todo, accumulate, record=False)
                took = todo
            if took:
                pace[mode] = (time.perf_counter() - t0) / took
                if retry:  # a retry that confirms the order waits twice as long for the next
                    other = "serial" if mode == "threads" else "threads"
                    self._retry = (min(2 * self._retry, THREAD_RETRY_MAX)
                                   if pace[mode] >= pace[other] else THREAD_RETRY)
            done += took
            if took < todo:
                break
        return done

    def _run_threaded(self, nsteps, accumulate) -> int:
        """Advance ``nsteps`` steps with the dense sweep on ``self.threads`` threads (steps
        with a list rebuild on one); returns the steps taken (``nsteps``, or fewer if the
        list has too few stripes to share). The stripes are shared by the cost per unit of
        work each thread measured in the calls before (:func:`_stripe_cost`)."""
        k = self.threads
        pool = _thread_pool(k - 1) if k > 1 else None
        done = 0
        while done < nsteps:
            bounds = _share_stripes(self.nstart, self.sstart, k, self._cost)
            if bounds is None:
                return done
            n = self.n
            T, W, tj, xk, own, rsum = self._sweep_scratch(self.nj.shape[0], k)
            xstart = np.empty(self.sstart.shape[0], dtype=np.int64)
            K.stripe_links(n, self.nstart, self.nj, self.sstart, bounds, tj, xk, xstart)
            K.entry_owners(n, self.nstart, self.nj, self.rad_all, own, rsum)
            sync = np.zeros(8 * (k + 1), dtype=np.int64)
            d2 = np.zeros(16 * k)
            busy = np.zeros(8 * k, dtype=np.int64)

            def work(t, todo=nsteps - done):
                return K.thread_steps(
                    t, k, todo, self.step, accumulate, n, self.g, self.frc, self.rad_all,
                    self.inv_m, self.inv_i, self.accum, self.fn_sum, self.nstart, self.nj,
                    self.xi, self.mb, self.ref, self.tref, self.sstart, self.par, self.wall0,
                    self.wlo, self.woff, T, W, own, tj, xk, xstart, bounds, sync, d2, busy)

            others = [pool.submit(work, t) for t in range(1, k)]
            taken = work(0)
            for f in others:
                f.result()
            if taken >= SHARE_MIN_STEPS:  # the next shares from the work each thread took
                self._cost = _stripe_cost(self._cost, self.nstart, self.sstart, bounds,
                                          busy[::8])
            self.step += taken
            self._threaded_steps += taken
            done += taken
            if done < nsteps:  # a list rebuild is due: that step on one thread (never the
                # run's last step, which run() takes serially and records)
                moved = float(d2[8 * (taken % 2)::16].max())  # (thread_steps' slots)
                self._run_serial(1, accumulate, True, moved, record=False)
                done += 1
        return done

    def _sweep_scratch(self, cap: int, k: int) -> tuple:
        """Scratch arrays of the threaded sweep for a list of ``cap`` entries and ``k``
        threads, kept between calls (fresh pages cost a fault each: about 2 ms a list at
        N = 40,000)."""
        key = (cap, k)
        if getattr(self, "_sweep_key", None) != key:
            self._sweep_key = key
            self._sweep_arrays = (
                np.empty((K.NSCRATCH, cap)), np.empty((self.n + 8 * k, 4)),
                np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
                np.empty(cap, dtype=np.int64), np.empty(cap))
        return self._sweep_arrays

    def reset_accumulator(self) -> None:
        """Zero the exposure accumulator."""
        self.accum[:] = 0.0
        self.accumulated_steps = 0

    def averaged_force(self) -> np.ndarray:
        """(N,) per-particle sum of contact ``|F_n|``, averaged over the accumulated steps."""
        if self.accumulated_steps == 0:
            raise RuntimeError("no steps accumulated: call run(..., accumulate=True) first")
        return self._to_original(self.accum / self.accumulated_steps)

    def instant_force(self) -> np.ndarray:
        """(N,) per-particle sum of contact ``|F_n|`` at the last force evaluation."""
        return self._to_original(self.fn_sum[: self.n])

    # ------------------------------------------------------------------ observables
    def _to_original(self, a):
        out = np.empty_like(a)
        out[self.order] = a
        return out

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) disk centres in the original order [d_ave]."""
        return self._to_original(self.g[0:2, 0, : self.n].T.copy())

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) velocities [d_ave / tau_c]."""
        return self._to_original(self.g[0:2, 1, : self.n].T / self.dt)

    @property
    def angular_velocities(self) -> np.ndarray:
        """(N,) angular velocities [1 / tau_c]."""
        return self._to_original(self.g[2, 1, : self.n] / self.dt)

    @property
    def angles(self) -> np.ndarray:
        """(N,) rotation angles since the start [rad]."""
        return self._to_original(self.g[2, 0, : self.n].copy())

    @property
    def radii(self) -> np.ndarray:
        """(N,) radii [d_ave]."""
        return self._to_original(self.rad_all[: self.n].copy())

    @property
    def wall_positions(self) -> np.ndarray:
        """(4,) current wall centre lines x_left, x_right, y_bottom, y_top (NaN: no walls)."""
        if not self.has_walls:
            return np.full(4, np.nan)
        return K.wall_lines(self.wall0, self.wall_speed, self.time)

    def set_wall_speed(self, wall_speed: float) -> None:
        """Change the inward wall speed from now on, keeping the walls where they are.

        Parameters
        ----------
        wall_speed : float
            New inward speed of every wall [d_ave / tau_c].
        """
        if not self.has_walls:
            self.par[K.P_VC] = wall_speed
            return
        t = self.time
        lines = self.wall_positions
        sign = np.array([1.0, -1.0, 1.0, -1.0])
        self.wall0[:] = lines - sign * wall_speed * t
        self.par[K.P_VC] = wall_speed
        K.set_walls(self.n, self.g, self.wall0, self.wlo, self.woff, wall_speed, self.dt, t,
                    self.par)
        # force a neighbour-list rebuild at the next step (walls moved since the last one)
        if self.n:
            self.ref[0, 0] = np.inf

    def wall_disks(self) -> np.ndarray:
        """(Nw, 2) current centres of all wall disks [d_ave] (empty without walls).

        Rows in the order left, right, bottom, top, each from low to high coordinate.
        """
        return self.g[0:2, 0, self.n:].T.copy()

    def wall_disk_velocities(self) -> np.ndarray:
        """(Nw, 2) current velocities of the wall disks [d_ave / tau_c], as :meth:`wall_disks`."""
        return self.g[0:2, 1, self.n:].T / self.dt

    def forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Force (N, 2) and torque (N,) on each disk at the last evaluation."""
        f = self._to_original(self.frc[0:2, : self.n].T.copy())
        return f, self._to_original(self.frc[2, : self.n].copy())

    def _entry_pairs(self):
        n = self.n
        m = int(self.nstart[n])
        owner = np.repeat(np.arange(n), np.diff(self.nstart))
        j = self.nj[:m]
        return owner, j, m

    def contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contacts of the last force evaluation.

        Returns
        -------
        pairs : (M, 2) ndarray of int64
            Original particle indices; wall disks are -1 left, -2 right, -3 bottom, -4 top.
            Bulk pairs have ``pairs[:, 0] < pairs[:, 1]``, wall contacts the wall id second;
            rows sorted.
        normal_force : (M,) ndarray of float64
            Signed normal force, positive repulsive [average-disk mass d_ave / tau_c**2].
        tangential_force : (M,) ndarray of float64
            ``|F_t|`` [same unit].
        """
        n = self.n
        owner, j, m = self._entry_pairs()
        on = self.rec[0, :m] > 0.0
        owner = owner[on]
        j = j[on]
        a = self.order[owner]
        wall = j >= n
        b = np.empty_like(j)
        b[~wall] = self.order[j[~wall]]
        wid = np.searchsorted(self.woff, j[wall] - n, side="right") - 1
        b[wall] = -(wid + 1)
        lo = np.where(wall, a, np.minimum(a, b))
        hi = np.where(wall, b, np.maximum(a, b))
        pairs = np.stack([lo, hi], axis=1).astype(np.int64)
        key = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return pairs[key], self.rec[1, :m][on][key].copy(), self.rec[2, :m][on][key].copy()

    def packing_fraction(self) -> float:
        """``sum(pi r**2) / ((x_right - x_left - 1) (y_top - y_bottom - 1))``; NaN without walls."""
        if not self.has_walls:
            return float("nan")
        xl, xr, yb, yt = self.wall_positions
        r = self.rad_all[: self.n]
        return float(np.pi * np.sum(r * r) / ((xr - xl - 1.0) * (yt - yb - 1.0)))

    def coordination(self) -> float:
        """Contacts per bulk disk: bulk-bulk contacts counted twice, wall contacts once, / N."""
        pairs, _, _ = self.contacts()
        wall = pairs[:, 1] < 0
        return float((2 * np.count_nonzero(~wall) + np.count_nonzero(wall)) / self.n)

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy [average-disk mass d_ave**2 / tau_c**2]."""
        n = self.n
        dt = self.dt
        m = 1.0 / self.inv_m[:n]
        v2 = (self.g[0, 1, :n] ** 2 + self.g[1, 1, :n] ** 2) / dt**2
        w2 = self.g[2, 1, :n] ** 2 / dt**2
        return float(0.5 * np.sum(m * v2) + 0.5 * np.sum(w2 / self.inv_i))

    def max_overlap_fraction(self) -> float:
        """Largest contact overlap divided by the smaller diameter (0 without contacts)."""
        return max(self.overlap_fractions())

    def overlap_fractions(self) -> "OverlapFractions":
        """Largest contact overlaps of the last step by kind, as fractions of the smaller diameter.

        Returns
        -------
        OverlapFractions
            ``bulk``: between bulk disks; ``wall``: between a bulk disk and a wall disk, for
            bulk disks touching one wall; ``corner``: the wall contacts of bulk disks that touch
            the disks of two walls at once (wedged in a corner pocket). 0 where there is none.

        Notes
        -----
        With rigid rows (model.md) and static friction a disk in a corner pocket cannot slip
        while the two rows slide past each other, so its overlap grows with the compression
        (``docs/model.md``, "Walls"); ``corner`` is that overlap.
        """
        n = self.n
        owner, j, m = self._entry_pairs()
        ov = self.rec[0, :m]
        on = ov > 0.0
        owner = owner[on]
        j = j[on]
        frac = ov[on] / (2.0 * np.minimum(self.rad_all[owner], self.rad_all[j]))
        wall = j >= n
        touches = np.zeros((n, 4), dtype=bool)
        wid = np.searchsorted(self.woff, j[wall] - n, side="right") - 1
        touches[owner[wall], wid] = True
        in_pocket = np.count_nonzero(touches, axis=1) >= 2
        corner = wall & in_pocket[owner]

        def top(mask):
            return float(frac[mask].max()) if np.any(mask) else 0.0

        return OverlapFractions(top(~wall), top(wall & ~corner), top(corner))

    def escaped(self) -> np.ndarray:
        """Original indices of bulk disks whose centre lies beyond a wall's centre line."""
        if not self.has_walls:
            return np.empty(0, dtype=np.int64)
        xl, xr, yb, yt = self.wall_positions
        x = self.g[0, 0, : self.n]
        y = self.g[1, 0, : self.n]
        out = (x <= xl) | (x >= xr) | (y <= yb) | (y >= yt)
        return np.sort(self.order[out])

    def check_health(self) -> "OverlapFractions":
        """Raise :class:`~forcetopo.errors.SimulationError` if the run has become unstable.

        Returns the :meth:`overlap_fractions` of the last step otherwise.

        Checked: non-finite positions, velocities or forces; bulk disks that escaped through a
        wall; overlaps beyond :data:`MAX_OVERLAP_FRACTION` (40 %) of the smaller diameter,
        except at the wall contacts of a disk wedged in a corner pocket (touching two walls),
        whose overlap grows with the compression by the rigid rows' geometry
        (:meth:`overlap_fractions`), not by a numerical fault.
        """
        n = self.n
        where = f"at step {self.step} (dt={self.dt:g}, kn={self.kn:g}, vc={self.wall_speed:g})"
        hint = "use a smaller dt or vc, or a larger kn"
        if not (np.all(np.isfinite(self.g[:, :, :n])) and np.all(np.isfinite(self.frc[:, :n]))):
            raise SimulationError(f"non-finite positions, velocities or forces {where}; {hint}")
        out = self.escaped()
        if out.size:
            raise SimulationError(f"{out.size} disk(s) (first: {out[0]}) escaped through a wall "
                                  f"{where}; use a smaller vc or dt, or a larger kn")
        ov = self.overlap_fractions()
        kind, worst = max((("between bulk disks", ov.bulk), ("with a wall disk", ov.wall)),
                          key=lambda kv: kv[1])
        if worst > MAX_OVERLAP_FRACTION:
            if self.mu > 1.0:
                # sliding is what relaxes a compressed packing; dt and vc do not help here
                hint = (f"with mu={self.mu:g} contacts barely slide, so the compression goes "
                        "into overlaps: use a smaller mu (paper: 0.5) or a lower rho_max")
            raise SimulationError(
                f"overlap of {100 * worst:.0f}% of a diameter {kind} {where} (limit "
                f"{100 * MAX_OVERLAP_FRACTION:.0f}%); {hint}")
        return ov


class OverlapFractions(NamedTuple):
    """Largest overlaps by kind, as fractions of the smaller diameter (see
    :meth:`Engine.overlap_fractions`)."""

    bulk: float
    wall: float
    corner: float


#: Fewest bulk disks for which :meth:`Engine.run` uses more than one thread (below, ``threads
#: > 1`` runs on one thread, with a warning). The threaded sweep
#: (:func:`._kernels.thread_steps`) gives the serial bits for any thread count. On two free
#: cores two threads ran 1.69x (N = 8000) and 1.80x (N = 40,000) faster than one (dense,
#: kinetic; ``docs/benchmarks.md``, "DEM: capped contacts redone apart, flat loops over the
#: list entries"); on busy cores they are slower than one. With one barrier a step the work
#: of two threads at N = 8000 allows about 1.65x (kinetic) and 1.42x (static, whose
#: rebuilds run on one thread; about 1.5-1.6x with the stripes shared by measured time) and
#: at N = 40,000 about 2x and 1.8x ("DEM: threads with one
#: barrier a step, measured by their work"). ``benchmarks/dem_threads.py`` ignores this
#: bound.
MIN_THREADED_N = 8000

#: Fewest contacts per list entry at the last step for which :meth:`Engine.run` uses more
#: than one thread (the threaded sweep computes every entry, as the serial dense variant
#: does; below this the serial compacting variant on one thread is the safer choice): in a
#: loose packing (rho = 0.60, N = 8000, no contacts) two threads took 2.9x the CPU time of
#: one.
MIN_THREADED_CONTACT_FRACTION = 0.6

#: Steps of one timed stretch of a threaded run (:meth:`Engine.run`): the threaded sweep or
#: one thread, whichever was faster in its last stretch.
THREAD_STRETCH_STEPS = 500

#: Steps of a stretch that times the slower of the two again (or either for the first time):
#: short, since it is usually the slower.
THREAD_PROBE_STEPS = 100

#: False: threaded runs keep to the threaded sweep, untimed (``benchmarks/dem_threads.py``
#: measures the sweep itself so).
TIMED_STRETCHES = True

#: After this many stretches the slower of the two is timed again; each retry that finds it
#: still slower doubles the wait, up to :data:`THREAD_RETRY_MAX` stretches (so a threaded
#: sweep 4x slower than one thread on a shared core costs at most a few percent).
THREAD_RETRY = 8
THREAD_RETRY_MAX = 64

#: Fewest steps of a threaded call whose threads' work (cycles, waits not counted) moves the
#: shares of the next calls (:func:`_stripe_cost`): the list entries alone balanced the two
#: threads to 1.5 % in entries but not in time with static friction (one share 10-13 %
#: slower at N = 8000, ``docs/benchmarks.md``, "DEM: threads with one barrier a step").
SHARE_MIN_STEPS = 20

_POOL: dict = {}


def _thread_pool(size: int):
    """A process-wide pool of ``size`` worker threads (created on first use)."""
    from concurrent.futures import ThreadPoolExecutor

    if size not in _POOL:
        _POOL[size] = ThreadPoolExecutor(max_workers=size, thread_name_prefix="forcetopo-dem")
    return _POOL[size]


def _share_stripes(nstart, sstart, k, cost=None):
    """Stripe bounds of ``k`` threads with about equal work, or None if there are fewer than
    two stripes a thread. A stripe's work is its list entries plus its disks, times
    ``cost[a]`` if given (the relative cost of a unit in stripe ``a``: :func:`_stripe_cost`).
    """
    ns = sstart.shape[0] - 1
    if ns < 2 * k:
        return None
    work = nstart[sstart].astype(np.float64) + sstart  # entries + disks before each stripe
    if cost is not None:
        work = np.concatenate(([0.0], np.cumsum(np.diff(work) * _resampled(cost, ns))))
    target = work[-1] * np.arange(k + 1) / k
    first = np.searchsorted(work, target).astype(np.int64)
    below = np.maximum(first - 1, 0)  # the nearer of the two stripe bounds around a target
    closer = np.abs(work[below] - target) < np.abs(work[np.minimum(first, ns)] - target)
    for bounds in (np.where(closer, below, first).astype(np.int64), first):
        bounds[0] = 0
        bounds[k] = ns
        if not np.any(np.diff(bounds) < 2):
            return bounds
    if cost is not None:  # (costs so uneven that a thread would get under two stripes)
        return _share_stripes(nstart, sstart, k)
    return None


def _stripe_cost(cost, nstart, sstart, bounds, busy):
    """The relative cost per work unit of every stripe (:func:`_share_stripes`) after a
    threaded stretch in which thread ``t`` had the stripes ``bounds[t] .. bounds[t+1]-1`` and
    spent ``busy[t]`` cycles on them (its waits not counted): each thread's stripes move
    halfway (geometrically) to the cost per unit it measured, relative to the mean, within
    1/4 .. 4. Shares of the work never change a result, only which thread computes what."""
    ns = sstart.shape[0] - 1
    cost = _resampled(cost, ns)
    units = np.diff(nstart[sstart].astype(np.float64) + sstart) * cost
    k = bounds.shape[0] - 1
    per = np.array([busy[t] / max(units[bounds[t]:bounds[t + 1]].sum(), 1.0)
                    for t in range(k)])
    if np.all(per > 0):
        per /= per.mean()
        for t in range(k):
            cost[bounds[t]:bounds[t + 1]] *= np.sqrt(per[t])
        cost = np.clip(cost / cost.mean(), 0.25, 4.0)
    return cost


def _resampled(cost, ns):
    """``cost`` (per stripe, :func:`_stripe_cost`) for a list of ``ns`` stripes: ones if
    None, else interpolated along the stripes (a new list may have another number)."""
    if cost is None:
        return np.ones(ns)
    if cost.shape[0] == ns:
        return cost.copy()
    return np.interp(np.linspace(0.0, 1.0, ns), np.linspace(0.0, 1.0, cost.shape[0]), cost)


def _affine_speed_factor(woff, par) -> float:
    """Largest wall-disk speed of affine rows over ``vc``: ``sqrt(1 + (2 m / L_ref)**2)`` for
    the end disk of a row of ``2 m + 1`` disks (inward ``vc``, along ``m 2 vc / L_ref``)."""
    fac = 1.0
    for w in range(4):
        m = 0.5 * (int(woff[w + 1] - woff[w]) - 1)
        lref = par[K.P_LREF_Y] if w < 2 else par[K.P_LREF_X]
        fac = max(fac, math.sqrt(1.0 + (2.0 * m / lref) ** 2))
    return fac


def _upgrade_par_v1(par, wall0):
    """Parameter vector of a version-1 state (8 entries, rigid rows) in the current layout."""
    new = np.zeros(K.NPAR)
    new[: par.shape[0]] = par
    new[K.P_ROWS] = K.ROWS_RIGID
    new[K.P_WALL_VFAC] = 1.0
    if np.all(np.isfinite(wall0)):
        new[K.P_LREF_Y] = wall0[3] - wall0[2]
        new[K.P_LREF_X] = wall0[1] - wall0[0]
    return new


def _attr(key: str) -> str:
    return "rad_all" if key == "rad" else key
