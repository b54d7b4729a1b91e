"""One photoelastic photo into contact forces, and its result files (what ``forcetopo solve``
runs; ``docs/solve.md``).

:func:`solve_photo` reads the photo's photoelastic channel and its disks (a centres CSV or
arrays, :func:`forcetopo.photo.pipeline.read_photo_disks`, or found in the photo,
:func:`forcetopo.photo.find_disks`), its walls (found, :func:`forcetopo.photo.find_walls`, or
given, :func:`photo_walls`) and its contacts (a contacts CSV, :func:`read_contact_rows`, or
found, :func:`forcetopo.photo.photo_contacts`), picks the field, and fits every disk, then all
contacts jointly (:func:`forcetopo.photo.solve.packing_fit.solve_packing`). :func:`write_solution` writes
``contacts.csv``, ``disks.csv``, ``residual.tiff`` / ``residual.png``, ``overlay.png``,
``solved.h5`` and ``solve.json`` (parameters, provenance and the fit's quality), each
atomically. A poor fit, flagged disks, too few disks or disks plainly missed by the detection
are warned (:class:`~forcetopo.photo.solve.report.SolveWarning`).

Error and warning messages name the parameters as ``name=`` (the fields of
:class:`SolveOptions`); the command line shows its flags instead
(:func:`forcetopo.errors.flags_in_messages`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ... import defaults
from ...errors import InputError
from .photo_contacts import photo_contacts
from ..pipeline import check_disk_options, read_photo_disks

__all__ = ["SolveOptions", "PhotoSolution", "solve_photo", "write_solution",
           "read_contact_rows", "photo_walls", "check_walls", "camera_photo",
           "resolve_optics"]


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """How to solve a photo for its contact forces (defaults: :mod:`forcetopo.defaults`).

    Give the disks at most one way: ``centers``, ``disks`` or ``radius_range``; with none of
    them they are found in the photo (:func:`forcetopo.photo.find_disks` on
    ``detect_channel``, the radius range estimated).

    Attributes
    ----------
    fsigma : float
        Stress-optic coefficient [N/m] (one fringe per ``fsigma`` of ``sigma_1 - sigma_2``).
    m_per_px : float
        Image scale [m per pixel].
    centers : str, optional
        Centres CSV ``x, y, r`` [pixels].
    centers_index_base : {1, 0}
        Of the centres CSV and of ``x, y`` in ``disks.csv`` (1: MATLAB/PeGS).
    disks : (centers, radii), optional
        Disks as arrays: ``(N, 2)`` ``(row, col)`` 0-based and ``(N,)`` [pixels].
    radius_range : (float, float), optional
        Find the disks in the photo (:func:`forcetopo.photo.find_disks`), radii in this range
        [pixels].
    sensitivity : float
        Detection sensitivity in ``(0, 1)``: higher accepts disks less of whose edge is seen.
    detect_channel : str, optional
        Channel for detection (default ``channel``; PeGS photos: red).
    contacts : str, optional
        Contacts CSV ``i,j[,angle]`` (:func:`read_contact_rows`); default: found
        (``contacts_from``).
    contacts_from : {"photo", "geometry"}
        Without ``contacts``: ``"photo"`` keeps the disk pairs and wall contacts whose fringes
        show a load (:func:`forcetopo.photo.photo_contacts`); ``"geometry"`` keeps every pair
        closer than ``contact_tolerance`` and every disk against a wall.
    contact_tolerance : float, optional
        Without ``contacts``: disks whose edges are closer than this times the mean radius
        may touch (default: 0.15 for ``photo``, 0.1 for ``geometry``).
    walls : str
        The container's walls: ``"auto"`` (found from the photo,
        :func:`forcetopo.photo.find_walls`), ``"none"``, or given in pixels
        (:func:`forcetopo.photo.walls_from_pixels`: ``"top=R,bottom=R,left=C,right=C"`` or
        segments ``"r0,c0,r1,c1;..."``, 0-based). Without ``contacts``, disks against a wall
        get their wall contacts.
    channel : {"luminance", "red", "green", "blue"}
        Channel with the photoelastic signal.
    field : {"auto", "dark", "light"}
        Illumination (:func:`~forcetopo.photo.photo_field` for ``auto``).
    blur : float or "auto"
        Gaussian blur of the optics modelled in the fit [pixels]; ``"auto"``: on a camera
        photo (8-bit, :func:`camera_photo`) measured on the disks' edges
        (:func:`forcetopo.photo.solve.edge_blur.edge_blur`; 0 below
        :data:`MIN_BLUR_FRACTION` of the median radius) and, where modelled and with
        ``contact_width="auto"``, refined on the fringes of its most strongly fringed disks
        (:func:`forcetopo.photo.solve.fringe_optics.fringe_blur_profile`), else 0.
    mask : float
        Fit the pixels within this fraction of each radius, in ``(0, 1]``.
    mu : float, optional
        Coulomb cap ``|ft| <= mu fn``.
    starts : int
        Starting loads refined per disk.
    fit_gain : bool or "auto"
        Fit each disk's intensity gain and offset too (real photos: exposure, black level,
        stray light); ``"auto"``: on a camera photo (:func:`camera_photo`), whose intensity
        scale is not known.
    joint : bool
        Refine all contacts jointly after the per-disk fits.
    balance_weight : float
        Weight of each disk's balance rows against its pixel residuals in the joint fit
        (:func:`forcetopo.photo.solve.packing_fit.solve_packing`), > 0: higher balances more exactly,
        lower fits the pixels more closely (``docs/solve.md``).
    packing_balance : float
        Weight of the balance of the whole packing (the sum of its boundary forces and of
        the disks' weight held at zero) in the joint fit, per ``sqrt(N)`` disks' balance
        rows, ``>= 0`` (0: none; ``docs/solve.md``, *The balance of the whole packing*).
    areal_weight : float
        Weight of the disks per unit face area [N/m^2] (density times thickness times g),
        acting down the photo, ``>= 0``; 0: not modelled (a horizontal packing, or a
        weight below the photo's resolution).
    hidden_friction : float
        Weight of the least-friction prior on the tangential forces of the boundary
        contacts the photo does not show, ``>= 0`` (0: none;
        :mod:`forcetopo.photo.solve.wall_friction`).
    max_disk_pixels : int
        Sample larger disks on a coarser grid to about this many pixels.
    max_pixels : int
        Refuse larger photos [pixels].
    contact_width : float or "auto"
        Half-width of every contact as a fraction of the radius, in ``[0, 1)``: 0 point
        loads, else a Hertz-like pressure over the rim arc (``docs/solve.md``, *The model*);
        ``"auto"``: on a camera photo (:func:`camera_photo`) estimated from the fringes of
        its most strongly fringed disks
        (:func:`forcetopo.photo.solve.fringe_optics.contact_width_profile`), else 0.
    fringe_decay : float
        White-light fading of the fringe contrast with the order, ``>= 0`` (0: monochrome;
        ``forcetopo.photo.render.fringe``).
    fit_background : bool or "auto"
        Also fit a background over each disk: a linear gradient (non-uniform stray light or
        illumination) and a radial term (a dimmer rim;
        ``forcetopo.photo.solve.disk_fit.background_level``); ``"auto"`` (the
        default): on a camera photo (:func:`camera_photo`)
        (:func:`resolve_optics`).
    fringe_signal : bool
        Fit the disks whose photo shows no fringe signal as unloaded (flag ``nofringe``;
        :func:`forcetopo.photo.solve.fringe_signal.fringe_signal`: the chroma of a
        white-light colour photo, else the photoelastic channel, beyond each disk's smooth
        background, split at the largest gap between the disks), their ``R²`` reported
        apart (``docs/solve.md``, *Disks without fringe signal*).
    refine_centers : bool or "auto"
        After the solve, move each loaded disk's centre (up to 0.1 of its radius) to where
        its solved loads best draw its fringes and solve again on the new centres
        (:func:`forcetopo.photo.solve.centre_fit.refine_centres`; ``docs/solve.md``,
        *Centres refined on the fringes*): True, up to :data:`CENTRE_ROUNDS` rounds on
        every loaded disk; ``"auto"`` (the default), on a camera photo
        (:func:`camera_photo`) in light field, one round on the disks whose ``R²`` is below
        ``defaults.SOLVE_REFINE_CENTERS_BELOW``.
    edge_centers : bool or "auto"
        Before anything is fitted, move each given disk's centre and radius to the circle
        fitted to its rim where the rim meets the background
        (:func:`forcetopo.photo.solve.edge_centres.edge_centres`; the contacts' pairs kept,
        their directions from the new centres; ``docs/solve.md``, *Centres from the disks'
        edges*); ``"auto"``: on a camera photo (:func:`camera_photo`) in light field; off by
        default. Not applied to disks found in the photo (their circles are already fitted
        to the edges).
    edge_faces : {"one", "mid", "front", "back"}
        The outline ``edge_centers`` fits: ``"one"`` (the default), a circle per disk;
        otherwise the union of each disk's front and back faces, shifted by one parallax
        field over the photo (:mod:`forcetopo.photo.solve.parallax`, a camera looking
        off-axis), and the centre taken at the mid-plane or at a face.
    """

    fsigma: float
    m_per_px: float
    centers: str | os.PathLike | None = None
    centers_index_base: int = defaults.CENTERS_INDEX_BASE
    disks: tuple | None = None
    radius_range: tuple[float, float] | None = None
    sensitivity: float = defaults.DETECT_SENSITIVITY
    detect_channel: str | None = None
    contacts: str | os.PathLike | None = None
    contacts_from: str = defaults.SOLVE_CONTACTS_FROM
    contact_tolerance: float | None = None
    walls: str = defaults.SOLVE_WALLS
    channel: str = defaults.CHANNEL
    field: str = defaults.FIELD
    blur: float | str = defaults.SOLVE_BLUR
    mask: float = defaults.FIT_MASK
    mu: float | None = None
    starts: int = defaults.FIT_STARTS
    fit_gain: bool | str = defaults.SOLVE_FIT_GAIN
    joint: bool = True
    balance_weight: float = defaults.SOLVE_BALANCE_WEIGHT
    packing_balance: float = defaults.SOLVE_PACKING_BALANCE
    areal_weight: float = defaults.SOLVE_AREAL_WEIGHT
    hidden_friction: float = defaults.SOLVE_HIDDEN_FRICTION
    max_disk_pixels: int = defaults.FIT_MAX_DISK_PIXELS
    max_pixels: int = defaults.MAX_PIXELS
    contact_width: float | str = defaults.SOLVE_CONTACT_WIDTH
    fringe_decay: float = defaults.FIT_FRINGE_DECAY
    fit_background: bool | str = defaults.SOLVE_FIT_BACKGROUND
    fringe_signal: bool = defaults.SOLVE_FRINGE_SIGNAL
    refine_centers: bool | str = defaults.SOLVE_REFINE_CENTERS
    edge_centers: bool | str = defaults.SOLVE_EDGE_CENTERS
    edge_faces: str = defaults.SOLVE_EDGE_FACES

    def __post_init__(self) -> None:
        _check_options(self)


def _check_options(o: SolveOptions) -> None:
    """InputError naming the field (``name=``) of a bad :class:`SolveOptions` value."""
    for name in ("fsigma", "m_per_px"):
        value = getattr(o, name)
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{name}= must be > 0, got {value}")
    if not (o.blur == "auto" or (isinstance(o.blur, (int, float))
                                 and math.isfinite(o.blur) and o.blur >= 0)):
        raise InputError(f"blur= must be >= 0 pixels or 'auto', got {o.blur!r}")
    if not (o.fit_gain == "auto" or isinstance(o.fit_gain, (bool, np.bool_))):
        raise InputError(f"fit_gain= must be True, False or 'auto', got {o.fit_gain!r}")
    if not (o.refine_centers == "auto" or isinstance(o.refine_centers, (bool, np.bool_))):
        raise InputError(f"refine_centers= must be True, False or 'auto', got "
                         f"{o.refine_centers!r}")
    if not (o.edge_centers == "auto" or isinstance(o.edge_centers, (bool, np.bool_))):
        raise InputError(f"edge_centers= must be True, False or 'auto', got {o.edge_centers!r}")
    if o.edge_faces not in defaults.EDGE_FACES:
        raise InputError(f"edge_faces= must be 'one', 'mid', 'front' or 'back', got "
                         f"{o.edge_faces!r}")
    if not (o.fit_background == "auto" or isinstance(o.fit_background, (bool, np.bool_))):
        raise InputError(f"fit_background= must be True, False or 'auto', got "
                         f"{o.fit_background!r}")
    if not (o.contact_width == "auto" or (
            isinstance(o.contact_width, (int, float)) and math.isfinite(o.contact_width)
            and 0 <= o.contact_width < 1)):
        raise InputError(f"contact_width= must be a fraction of the radius in [0, 1) or "
                         f"'auto', got {o.contact_width!r}")
    if not (math.isfinite(o.fringe_decay) and o.fringe_decay >= 0):
        raise InputError(f"fringe_decay= must be a finite number >= 0, got {o.fringe_decay}")
    if not (0 < o.mask <= 1):
        raise InputError(f"mask= must be a fraction of the radius in (0, 1], got {o.mask}")
    if o.mu is not None and not (math.isfinite(o.mu) and o.mu > 0):
        raise InputError(f"mu= must be > 0, got {o.mu}")
    if not (math.isfinite(o.balance_weight) and o.balance_weight > 0):
        raise InputError(f"balance_weight= must be a finite number > 0, got "
                         f"{o.balance_weight}")
    for name in ("packing_balance", "areal_weight", "hidden_friction"):
        value = getattr(o, name)
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name}= must be a finite number >= 0, got {value}")
    if o.contacts_from not in defaults.CONTACTS_FROM:
        raise InputError(f"contacts_from= must be one of {', '.join(defaults.CONTACTS_FROM)}, "
                         f"got {o.contacts_from!r}")
    check_walls(o.walls)
    if o.starts < 1:
        raise InputError(f"starts= must be >= 1, got {o.starts}")
    if o.max_disk_pixels < 50:
        raise InputError(f"max_disk_pixels= must be >= 50, got {o.max_disk_pixels}")
    check_disk_options(o)


@dataclass(frozen=True)
class PhotoSolution:
    """A solved photo: what :func:`solve_photo` found and what :func:`write_solution` writes.

    Attributes
    ----------
    path : str
        The photo, as given.
    options : SolveOptions
    intensity : (H, W) float ndarray
        The photoelastic channel in ``[0, 1]``.
    centers : (N, 2) float ndarray
        ``(row, col)`` 0-based [pixels].
    radii : (N,) float ndarray
        [pixels].
    contacts : ContactList
    field : {"dark", "light"}
        The field fitted (``auto`` resolved).
    solution : ForceSolution
        Forces [N], their errors, the fits and flags.
    seconds : float
        Wall time of the fit [s].
    stopped_by : str
        Why the fit stopped early (e.g. ``"SIGINT"``), or ``""``: disks not fitted are flagged
        ``stopped``.
    walls : tuple of Wall
        The container's walls used (found or given; empty for ``walls="none"``).
    detection : FoundDisks, optional
        How the disks were found in the photo (None when they were given).
    field_reason : str
        Why ``auto`` chose the field (:meth:`forcetopo.photo.FieldEvidence.describe`), or
        ``"given"``.
    blur : float
        The blur fitted [pixels] (``auto`` resolved).
    fit_gain : bool
        Whether the gains and offsets were fitted (``auto`` resolved).
    fit_background : bool
        Whether a background gradient per disk was fitted (``auto`` resolved).
    optics_reason : str
        Where ``blur`` and ``fit_gain`` came from (given, or why ``auto`` chose them).
    contact_width : float
        The contact half-width fitted [fraction of the radius] (``auto`` resolved).
    fringe_signal : FringeSignal, optional
        Each disk's fringe signal and the disks fitted as unloaded for want of it
        (:func:`forcetopo.photo.solve.fringe_signal.fringe_signal`; None when
        ``fringe_signal=False``).
    frames : tuple of Wall
        The inner edges of the box's frame found along the walls
        (:func:`forcetopo.photo.solve.hidden.frame_edges`, source ``"frame"``; empty when
        the photo shows none).
    hidden_pixels : int
        The disks' pixels left out of the fits: beyond a wall line or behind a frame edge
        (:func:`forcetopo.photo.solve.hidden.mark_hidden`).
    """

    path: str
    options: SolveOptions
    intensity: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    contacts: object
    field: str
    solution: object
    seconds: float
    stopped_by: str = ""
    walls: tuple = ()
    detection: object = None
    field_reason: str = "given"
    blur: float = defaults.OPTICS_BLUR
    fit_gain: bool = False
    fit_background: bool = False
    optics_reason: str = "given"
    contact_width: float = defaults.FIT_CONTACT_WIDTH
    fringe_signal: object = None
    frames: tuple = ()
    hidden_pixels: int = 0

    def provenance(self) -> dict:
        """Version, inputs and run facts, as recorded in ``solve.json`` and ``solved.h5``."""
        from ... import __version__

        o = self.options
        rr = o.radius_range
        return {"forcetopo_version": __version__, "photo": os.path.abspath(self.path),
                "centers": os.fspath(o.centers) if o.centers is not None else "",
                "contacts": os.fspath(o.contacts) if o.contacts is not None else "",
                "channel": o.channel,
                "radius_range": f"{rr[0]:g}:{rr[1]:g}" if rr is not None else "",
                "contacts_from": "csv" if o.contacts is not None else o.contacts_from,
                "contact_tolerance": _contact_tolerance(o),
                "walls": [w.as_dict() for w in self.walls],
                "frame_edges": [w.as_dict() for w in self.frames],
                "hidden_pixels": int(self.hidden_pixels),
                "detection": _detection_record(self.detection),
                "field": self.field, "field_reason": self.field_reason,
                "blur": self.blur, "fit_gain": self.fit_gain,
                "fit_background": self.fit_background,
                "optics_reason": self.optics_reason,
                "contact_width": self.contact_width,
                "fringe_signal": (self.fringe_signal.as_dict()
                                  if self.fringe_signal is not None else None),
                "seconds": self.seconds,
                "joint": o.joint, "balance_weight": o.balance_weight,
                "packing_balance": o.packing_balance, "areal_weight": o.areal_weight,
                "hidden_friction": o.hidden_friction,
                "stopped_by": self.stopped_by}

    @property
    def report(self):
        """The fit's ``R²`` distribution, flags and warnings
        (:func:`forcetopo.photo.solve.report.fit_report`)."""
        from .report import fit_report

        return fit_report(self.solution)


def read_contact_rows(path: str | os.PathLike, n_disks: int):
    """The contacts of a contacts CSV with header ``i,j[,angle]`` (other columns, e.g.
    forces, ignored).

    Parameters
    ----------
    path : str or path-like
        ``i, j``: 0-based disk rows, ``j = -1`` a boundary contact, which needs its ``angle``
        [rad] from the centre of ``i`` (image coordinates).
    n_disks : int
        Number of disks (rows ``0 .. n_disks - 1``).

    Returns
    -------
    pairs : (P, 2) int64 ndarray
        Disk-disk contacts ``(i, j)``.
    boundary : (B, 2) float ndarray
        Boundary contacts ``(i, angle)``.

    Raises
    ------
    InputError
        A missing, unreadable or empty file, no ``i`` or ``j`` column, or a bad row (naming
        its line).
    """
    path = os.fspath(path)
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    except FileNotFoundError:
        raise InputError(f"{path}: no such contacts file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read contacts file ({exc})") from None
    if not rows:
        raise InputError(f"{path}: empty contacts file; expected a header i,j[,angle]")
    header = [c.strip().lower() for c in rows[0]]
    if "i" not in header or "j" not in header:
        raise InputError(f"{path}: line 1: header lacks column i or j; expected i,j[,angle] "
                         "(0-based disk rows, j = -1 boundary, angle in rad)")
    ci, cj = header.index("i"), header.index("j")
    ca = header.index("angle") if "angle" in header else None
    pairs, boundary = [], []
    for lineno, row in enumerate(rows[1:], 2):
        try:
            i, j = int(row[ci]), int(row[cj])
            text = row[ca].strip() if ca is not None and ca < len(row) else ""
            angle = float(text) if text else math.nan
        except (IndexError, ValueError):
            raise InputError(f"{path}: line {lineno}: i, j must be integers and angle a "
                             f"number, got {','.join(row)!r}") from None
        if not (0 <= i < n_disks) or not (-1 <= j < n_disks) or i == j:
            raise InputError(f"{path}: line {lineno}: i={i}, j={j}: need disk rows "
                             f"0..{n_disks - 1} (j = -1 boundary), i != j")
        if j == -1:
            if not math.isfinite(angle):
                raise InputError(f"{path}: line {lineno}: a boundary contact (j = -1) needs "
                                 "its angle [rad] (column 'angle')")
            boundary.append((i, angle))
        else:
            pairs.append((i, j))
    return (np.array(pairs, dtype=np.int64).reshape(-1, 2),
            np.array(boundary, dtype=float).reshape(-1, 2))


def solve_photo(path: str | os.PathLike, options: SolveOptions, *,
                progress: Callable[[int, int], None] | None = None,
                stop: Callable[[], object] | None = None) -> PhotoSolution:
    """The contact forces of one photoelastic photo.

    Parameters
    ----------
    path : str or path-like
        PNG, JPEG or TIFF photo.
    options : SolveOptions
    progress : callable, optional
        ``progress(done, total)`` after each disk fitted.
    stop : callable, optional
        Polled between disks; a true value stops the fit (the disks not fitted are flagged
        ``stopped``) and, if a string (e.g. a signal's name), is recorded as ``stopped_by``.

    Returns
    -------
    PhotoSolution

    Raises
    ------
    InputError
        An unreadable photo, centres or contacts file, or no disk detected.

    Warns
    -----
    SolveWarning
        ``PHOTO: ...``, one per problem of :attr:`PhotoSolution.report` (a poor fit, flagged
        disks, too few disks; :mod:`forcetopo.photo.solve.report`); none for a stopped fit.

    Notes
    -----
    Cost: one bounded least-squares fit per disk of ``~max_disk_pixels`` pixels and
    ``starts`` starting loads, then one joint fit over all contacts (``docs/solve.md``).

    Examples
    --------
    >>> o = SolveOptions(fsigma=140, m_per_px=4.375e-5, channel="green",
    ...                  centers="Step09-0001_centers.txt")                # doctest: +SKIP
    >>> ps = solve_photo("Step09-0001.jpg", o)                             # doctest: +SKIP
    >>> write_solution("solved", ps)                                       # doctest: +SKIP
    """
    from ..g2 import field_evidence
    from .packing_fit import contact_list

    o = options
    path = os.fspath(path)
    intensity, centers, radii, detection, raw = _photo_disks(path, o)
    emap = None      # the rim evidence, built once for the walls and the contacts
    if str(o.walls).strip().lower() == "auto" or o.contacts is None:
        from .photo_contacts import EvidenceMap

        emap = EvidenceMap(intensity, centers, radii)
    walls = photo_walls(o.walls, intensity, centers, radii, evidence_map=emap)
    if o.contacts is not None:
        pairs, boundary = read_contact_rows(o.contacts, radii.size)
        contacts = contact_list(centers, radii, pairs=pairs, boundary=boundary)
    else:
        contacts = photo_contacts(intensity, centers, radii, walls=list(walls),
                                  tolerance=_contact_tolerance(o),
                                  evidence=(defaults.CONTACT_EVIDENCE
                                            if o.contacts_from == "photo" else 0.0),
                                  evidence_map=emap)
    del emap
    if o.field == "auto":
        evidence = field_evidence(intensity, centers, radii)
        field, field_reason = evidence.field, evidence.describe()
    else:
        field, field_reason = o.field, "given"
    edges = None
    if _edge_centres_on(path, o, field, detection):
        centers, radii, contacts, edges, raw = _edge_refined(path, o, intensity, centers,
                                                             radii, contacts, walls, field,
                                                             raw)
    blur, fit_gain, fit_background, optics_reason = resolve_optics(path, o, intensity,
                                                                   centers, radii, field=field)
    blur, width, fringe_reason = resolve_fringe_optics(
        path, o, intensity, centers, radii, contacts, field=field, blur=blur,
        fit_gain=fit_gain, fit_background=fit_background)
    if fringe_reason:
        optics_reason = f"{optics_reason}, {fringe_reason}"
    signal = _fringe_signal(path, o, intensity, centers, radii, raw)
    del raw
    t0 = time.perf_counter()
    from .hidden import frame_edges, mark_hidden

    frames = frame_edges(intensity, centers, radii, walls)
    shown, hidden = mark_hidden(intensity, centers, radii,  # NaN beyond walls and frame
                                list(walls) + frames)
    solution = _solve_packing(shown, centers, radii, contacts, o, signal,
                              _fit_options(o, field, blur, fit_gain, fit_background, width),
                              progress=progress, stop=stop)
    seconds = time.perf_counter() - t0
    reason = stop() if stop is not None else ""
    stopped_by = reason if isinstance(reason, str) else ("stop" if reason else "")
    result = PhotoSolution(path=path, options=o, intensity=intensity, centers=centers,
                           radii=radii, contacts=contacts, field=field, solution=solution,
                           seconds=seconds, stopped_by=stopped_by, walls=tuple(walls),
                           detection=detection, field_reason=field_reason, blur=blur,
                           fit_gain=fit_gain, fit_background=fit_background,
                           optics_reason=optics_reason, contact_width=width,
                           fringe_signal=signal, frames=tuple(frames),
                           hidden_pixels=hidden)
    refine = _refinement(path, o, field)
    if refine is not None and not stopped_by:
        result = _solve_refined(result, optics=_fit_options(o, field, blur, fit_gain,
                                                            fit_background, width),
                                progress=progress, stop=stop, rounds_max=refine[0],
                                below=refine[1])
    if edges is not None:
        result.solution.params["edge_centres"] = edges
    if not stopped_by:
        from .report import SolveWarning

        if detection is not None and detection.warning:
            warnings.warn(f"{path}: {detection.warning}", SolveWarning, stacklevel=2)
        for message in result.report.warnings:
            warnings.warn(f"{path}: {message}", SolveWarning, stacklevel=2)
    return result


def _refinement(path: str, o: SolveOptions, field: str):
    """``(rounds, below)`` of the centres' refinement on the fringes that
    ``o.refine_centers`` asks for, or None: True, :data:`CENTRE_ROUNDS` rounds on every
    loaded disk; ``"auto"``, on a camera photo in light field, one round on the disks whose
    ``R²`` is below ``defaults.SOLVE_REFINE_CENTERS_BELOW``."""
    if o.refine_centers == "auto":
        if field == "light" and camera_photo(path):
            return 1, defaults.SOLVE_REFINE_CENTERS_BELOW
        return None
    return (CENTRE_ROUNDS, None) if o.refine_centers else None


def _edge_centres_on(path: str, o: SolveOptions, field: str, detection) -> bool:
    """Whether the given disks are refined on their edges (``o.edge_centers``; never on
    disks found in the photo)."""
    if detection is not None or o.edge_centers is False:
        return False
    if o.edge_centers == "auto":
        return field == "light" and camera_photo(path)
    return bool(o.edge_centers)


def _edge_refined(path: str, o: SolveOptions, intensity, centers, radii, contacts, walls,
                  field: str, raw):
    """The given disks moved to the circles fitted to their edges
    (:func:`forcetopo.photo.solve.edge_centres.edge_centres`, on the photo's channel of most
    disk-to-pore contrast, the walls' and the frame's lines left out), the contacts' pairs
    and wall contacts kept (the pairs' directions from the new centres): ``(centers, radii,
    contacts, summary, raw)``, ``raw`` the photo as read."""
    from ..read import read_image
    from .edge_centres import edge_centres, edge_channel
    from .hidden import frame_edges
    from .packing_fit import contact_list

    if raw is None:
        raw = read_image(path, max_pixels=int(o.max_pixels))
    frames = frame_edges(intensity, centers, radii, walls)
    found = edge_centres(edge_channel(np.asarray(raw, dtype=float), centers, radii),
                         centers, radii, field=field, walls=list(walls) + list(frames),
                         parallax=o.edge_faces != "one",
                         face="mid" if o.edge_faces == "one" else o.edge_faces)
    summary = found.as_dict(centers, radii)
    if not found.moved.any():
        return centers, radii, contacts, summary, raw
    c = contacts
    pairs = [(int(i), int(j)) for i, j in zip(c.i, c.j) if j >= 0]
    boundary = [(int(i), float(a)) for i, j, a in zip(c.i, c.j, c.angle) if j < 0]
    contacts = contact_list(found.centers, found.radii, pairs=pairs, boundary=boundary)
    return found.centers, found.radii, contacts, summary, raw


#: Rounds of centre refinement and re-solve at most (``refine_centers``): the loads of the
#: first solve are those of the given centres, and the second round starts from loads
#: fitted near the true ones.
CENTRE_ROUNDS = 2


def _solve_refined(first: PhotoSolution, *, optics: dict, progress=None, stop=None,
                   rounds_max: int = CENTRE_ROUNDS, below: float | None = None
                   ) -> PhotoSolution:
    """``first`` solved again with its loaded disks' centres refined on their fringes
    (:func:`forcetopo.photo.solve.centre_fit.refine_centres`), up to :data:`CENTRE_ROUNDS`
    times while a centre moves: the same contacts (their directions from the new centres),
    walls, optics and disks without fringe signal. Recorded in
    ``solution.params["centre_refinement"]``."""
    from .centre_fit import refine_centres
    from .hidden import frame_edges, mark_hidden
    from .packing_fit import contact_list

    o, c = first.options, first.contacts
    pairs = [(int(i), int(j)) for i, j in zip(c.i, c.j) if j >= 0]
    boundary = [(int(i), float(a)) for i, j, a in zip(c.i, c.j, c.angle) if j < 0]
    signal = first.fringe_signal
    result, rounds = first, []

    def shown_of(centers):
        return mark_hidden(first.intensity, centers, first.radii, list(first.walls) +
                           frame_edges(first.intensity, centers, first.radii,
                                       first.walls))[0]

    for _ in range(rounds_max):
        if stop is not None and stop():
            break
        new, gain = refine_centres(shown_of(result.centers), result.centers, result.radii,
                                   result.solution, skip=result.solution.no_signal,
                                   below=below)
        moved = np.hypot(*(new - result.centers).T) > 0
        rounds.append({"moved": int(moved.sum()),
                       "r2_gain_median": float(np.median(gain[moved])) if moved.any()
                       else 0.0,
                       "r2_median_before": float(np.nanmedian(result.solution.r2))})
        if not moved.any():
            break
        t0 = time.perf_counter()
        contacts = contact_list(new, first.radii, pairs=pairs, boundary=boundary)
        solution = _solve_packing(shown_of(new), new, first.radii, contacts, o, signal,
                                  optics, progress=progress, stop=stop)
        result = dataclasses.replace(result, centers=new, contacts=contacts,
                                     solution=solution,
                                     seconds=result.seconds + time.perf_counter() - t0)
    result.solution.params["centre_refinement"] = {
        "rounds": rounds,
        "shift_px": [float(v) for v in np.hypot(*(result.centers - first.centers).T)]}
    return result


def _solve_packing(shown: np.ndarray, centers: np.ndarray, radii: np.ndarray, contacts,
                   o: SolveOptions, signal, optics: dict, *, progress=None, stop=None):
    """:func:`forcetopo.photo.solve.packing_fit.solve_packing` on the photo's visible
    intensity ``shown`` (NaN where hidden) with the joint and balance settings of ``o``,
    the disks without fringe signal (``signal``, a :class:`FringeSignal` or None) held
    unloaded and the fit options ``optics`` (:func:`_fit_options`)."""
    from .packing_fit import solve_packing

    return solve_packing(shown, centers, radii, contacts, joint=o.joint,
                         balance_weight=o.balance_weight,
                         packing_balance=o.packing_balance,
                         areal_weight=o.areal_weight,
                         hidden_friction=o.hidden_friction,
                         unloaded=signal.no_signal if signal is not None else None,
                         progress=progress,
                         stop=None if stop is None else (lambda: bool(stop())),
                         **optics)


def _photo_disks(path: str, o: SolveOptions):
    """The photoelastic channel and the disks of ``o``: given (a centres CSV or arrays), or
    found in the photo (:func:`forcetopo.photo.find_disks` on ``detect_channel``, in
    ``radius_range`` or an estimated one), with the detection's record (None if given) and
    the photo as read (None if not read here)."""
    if o.centers is not None or o.disks is not None:
        intensity, centers, radii = read_photo_disks(
            path, channel=o.channel, centers=o.centers,
            centers_index_base=o.centers_index_base, disks=o.disks, max_pixels=o.max_pixels)
        return intensity, centers, radii, None, None
    from ..channels import select_channel
    from ..disk_detection import find_photo_disks
    from ..read import read_image

    raw = read_image(path, max_pixels=int(o.max_pixels))
    intensity = select_channel(raw, o.channel)
    image = select_channel(raw, o.detect_channel) if o.detect_channel else intensity
    found = find_photo_disks(path, image, o.radius_range, o.sensitivity,
                             o.detect_channel or o.channel)
    return intensity, found.centers, found.radii, found, raw


def _fringe_signal(path: str, o: SolveOptions, intensity, centers, radii, raw=None):
    """The disks' fringe signal (:func:`forcetopo.photo.solve.fringe_signal.fringe_signal`
    on the photo as read, ``raw`` or read again: its chroma if it is a white-light colour
    photo, else ``intensity``), or None with ``fringe_signal=False`` or no disk."""
    if not o.fringe_signal or not np.size(radii):
        return None
    from ..read import read_image
    from .fringe_signal import fringe_signal

    if raw is None:
        raw = read_image(path, max_pixels=int(o.max_pixels))
    return fringe_signal(raw, centers, radii, intensity=intensity)


def _detection_record(found) -> dict | None:
    """What ``solve.json`` records of a detection (None when the disks were given)."""
    if found is None:
        return None
    return {"disks": found.n, "radius_range": [float(r) for r in found.radius_range],
            "polarity": found.polarity, "threshold": float(found.threshold),
            "score_median": float(np.median(found.scores)) if found.n else None,
            "missed_regions": int(found.missed_regions), "warning": found.warning}


def _contact_tolerance(o: SolveOptions) -> float:
    """The contact tolerance used: given, or the default of ``contacts_from``."""
    if o.contact_tolerance is not None:
        return float(o.contact_tolerance)
    return (defaults.PHOTO_CONTACT_TOLERANCE if o.contacts_from == "photo"
            else defaults.SOLVE_CONTACT_TOLERANCE)


def check_walls(spec: str) -> None:
    """InputError (naming ``walls=``) unless ``spec`` is ``"auto"``, ``"none"`` or a valid
    spec of :func:`forcetopo.photo.walls_from_pixels`; checked before any work."""
    from .walls import walls_from_pixels

    text = str(spec).strip()
    if not text:
        raise InputError("walls= is empty: give auto, none or walls in pixels, e.g. "
                         "'top=12,bottom=790,left=8,right=890'")
    if text.lower() not in ("auto", "none"):
        try:
            walls_from_pixels(text)
        except InputError as exc:
            raise InputError(f"walls= is invalid: {exc}") from None


def photo_walls(spec: str, intensity: np.ndarray, centers: np.ndarray,
                radii: np.ndarray, *, evidence_map=None) -> list:
    """The walls of ``SolveOptions.walls``: found (``"auto"``), none (``"none"``) or given
    in pixels.

    Parameters
    ----------
    spec : str
        ``"auto"``, ``"none"`` or a spec of :func:`forcetopo.photo.walls_from_pixels`.
    intensity : (H, W) ndarray of float
        The photoelastic channel [intensity in ``[0, 1]``].
    centers : (N, 2) ndarray of float
        ``(row, col)`` 0-based [pixels].
    radii : (N,) ndarray of float
        [pixels]
    evidence_map : EvidenceMap, optional
        The disks' rim evidence on ``intensity``, if built
        (:class:`forcetopo.photo.EvidenceMap`), for ``"auto"``.

    Returns
    -------
    list of Wall
    """
    from .walls import find_walls, walls_from_pixels

    text = str(spec).strip()
    if text.lower() == "none":
        return []
    if text.lower() == "auto":
        return find_walls(intensity, centers, radii, evidence_map=evidence_map)
    inside = np.asarray(centers, dtype=float).reshape(-1, 2).mean(axis=0)
    return walls_from_pixels(text, shape=intensity.shape, inside=inside)


#: ``blur="auto"``: a measured blur below this fraction of the median radius is not modelled
#: (on test.jpg, 2.0 px at r ≈ 130 px, it raised the median R² from 0.840 to 0.845 for 1.6
#: times the CPU of the whole solve, past its minute; on Step09-0001, 2.25 px at r ≈ 60 px, it
#: is worth 0.03 and costs nothing measurable; ``docs/solve.md``, *Camera photos*).
MIN_BLUR_FRACTION = 0.02


def camera_photo(path: str | os.PathLike) -> bool:
    """Whether a photo file is a camera's photo, whose intensity scale and blur are not known:
    8 bits a channel (JPEG, PNG or TIFF) and not a forcetopo render (``forcetopo render``
    writes a PNG ``tEXt`` chunk ``forcetopo``). 16-bit and float images (renders, processed
    data) keep their stored scale.

    Parameters
    ----------
    path : str or path-like
        A PNG, JPEG or TIFF file (only its header is read).

    Returns
    -------
    bool
    """
    from ..read import image_header

    fmt, _ = image_header(path)
    if fmt == "jpeg":
        return True
    with open(os.fspath(path), "rb") as fh:
        head = fh.read(1 << 16)
    if fmt == "png":
        return _png_camera(head)
    return _tiff_bits(head) == 8


def _png_camera(head: bytes) -> bool:
    """An 8-bit PNG without a ``forcetopo`` text chunk before its image data."""
    if len(head) < 33 or head[24] != 8:             # IHDR bit depth
        return False
    pos = 8
    while pos + 8 <= len(head):
        length = int.from_bytes(head[pos:pos + 4], "big")
        kind = head[pos + 4:pos + 8]
        if kind == b"IDAT":
            break
        if kind in (b"tEXt", b"iTXt", b"zTXt") and \
                head[pos + 8:pos + 8 + length].split(b"\0", 1)[0] == b"forcetopo":
            return False
        pos += 12 + length
    return True


def _tiff_bits(head: bytes) -> int:
    """Bits per sample of a TIFF's first image (its tag 258; 32 for float samples, tag 339
    = 3; 0 when the header does not say within ``head``)."""
    order = "little" if head[:2] == b"II" else "big"
    num = lambda a, b: int.from_bytes(head[a:b], order)          # noqa: E731
    ifd = num(4, 8)
    if ifd + 2 > len(head):
        return 0
    bits, sample_format = 0, 1
    for k in range(num(ifd, ifd + 2)):
        e = ifd + 2 + 12 * k
        if e + 12 > len(head):
            break
        tag, kind, count = num(e, e + 2), num(e + 2, e + 4), num(e + 4, e + 8)
        if tag not in (258, 339):
            continue
        size = 2 if kind == 3 else 4
        at = e + 8 if count * size <= 4 else num(e + 8, e + 12)
        value = num(at, at + size) if at + size <= len(head) else 0
        if tag == 258:
            bits = value
        else:
            sample_format = value
    return 32 if sample_format == 3 else bits


def resolve_optics(path: str | os.PathLike, o: SolveOptions, intensity: np.ndarray,
                   centers: np.ndarray, radii: np.ndarray, *,
                   field: str = "dark") -> tuple[float, bool, bool, str]:
    """The blur [pixels] and whether to fit the gains and the backgrounds of ``o``
    (``"auto"`` resolved), and why.

    On a camera photo (:func:`camera_photo`) ``blur="auto"`` is the median width of the
    disks' edges (:func:`forcetopo.photo.solve.edge_blur.edge_blur`; 0 when no disk has a
    free stretch of rim or when it is below :data:`MIN_BLUR_FRACTION` of the median
    radius) and ``fit_gain="auto"`` and ``fit_background="auto"`` are True: in light field
    an unloaded or lightly loaded disk shows the light at full strength, so the
    illumination's gradient over the disk is most of what its pixels hold, and a fit
    without it loads the disk to match the gradient; in both fields the disks' rims are
    dimmer than their middles (the background's radial term), and the background raises
    the median ``R²`` of Step09-0001 from 0.861 to 0.893 and of test.jpg from 0.873 to 0.898
    (``docs/solve.md``). On others they are 0, False and False. Values given (not
    ``"auto"``) are kept.

    Returns
    -------
    blur : float
    fit_gain : bool
    fit_background : bool
    reason : str
        E.g. ``"camera photo, blur 2.8 px from the disks' edges, gain and offset fitted"``.
    """
    auto_blur, auto_gain = o.blur == "auto", o.fit_gain == "auto"
    auto_bg = o.fit_background == "auto"
    if not (auto_blur or auto_gain or auto_bg):
        return float(o.blur), bool(o.fit_gain), bool(o.fit_background), "given"
    camera = camera_photo(path)
    parts = ["camera photo" if camera else "not a camera photo (16-bit, float or a render)"]
    blur = float(o.blur) if not auto_blur else defaults.OPTICS_BLUR
    if auto_blur:
        if camera:
            from .edge_blur import edge_blur

            measured = edge_blur(intensity, centers, radii)
            small = MIN_BLUR_FRACTION * float(np.median(radii)) if radii.size else 0.0
            if not math.isfinite(measured):
                parts.append("blur 0 (no free disk edge to measure)")
            elif measured < small:
                parts.append(f"blur 0 (measured {measured:.2f} px on the disks' edges, below "
                             f"{MIN_BLUR_FRACTION:g} of the median radius)")
            else:
                blur = round(measured, 2)
                parts.append(f"blur {blur:g} px from the disks' edges")
        else:
            parts.append(f"blur {blur:g} px")
    fit_gain = bool(o.fit_gain) if not auto_gain else camera
    if auto_gain:
        parts.append("gain and offset fitted" if fit_gain else "unit gain, zero offset")
    fit_background = bool(o.fit_background) if not auto_bg else camera
    if auto_bg and fit_background:
        parts.append(f"background gradient fitted ({field} field)")
    return blur, fit_gain, fit_background, ", ".join(parts)


def _fit_options(o: SolveOptions, field: str, blur: float, fit_gain: bool,
                 fit_background: bool, contact_width: float) -> dict:
    return dict(fsigma=o.fsigma, m_per_px=o.m_per_px, field=field, blur=blur, mask=o.mask,
                mu=o.mu, starts=o.starts, fit_gain=fit_gain, max_pixels=o.max_disk_pixels,
                contact_width=contact_width, fringe_decay=o.fringe_decay,
                fit_background=fit_background)


def resolve_fringe_optics(path: str | os.PathLike, o: SolveOptions, intensity: np.ndarray,
                          centers: np.ndarray, radii: np.ndarray, contacts, *,
                          field: str, blur: float, fit_gain: bool,
                          fit_background: bool) -> tuple[float, float, str]:
    """The contact width (``contact_width="auto"``) and, with it, the fringes' blur
    (``blur="auto"`` too) measured on the fringes of a camera photo's most strongly fringed
    disks (:mod:`forcetopo.photo.solve.fringe_optics`), and why.

    The width is the minimum of the residual profile over
    :data:`~forcetopo.photo.solve.fringe_optics.WIDTHS` at ``blur``; then, when the blur
    from the disks' edges is modelled (``blur > 0``), the blur is the minimum of the
    profile over :data:`~forcetopo.photo.solve.fringe_optics.BLUR_FACTORS` times it, at that
    width (the fringes, formed through the disk's thickness, are smoother than its edge:
    on Step09-0001 2.25 px at the edges, about 5 px on the fringes; ``docs/solve.md``). On
    other photos, and for given values, nothing is measured.

    Parameters
    ----------
    path : str or path-like
        The photo (:func:`camera_photo`).
    o : SolveOptions
    intensity, centers, radii, contacts
        The photoelastic channel [intensity], the disks [pixels] and their contacts.
    field, blur, fit_gain, fit_background
        As resolved (:func:`resolve_optics`).

    Returns
    -------
    blur : float
        [pixels]
    contact_width : float
        [fraction of the radius]
    reason : str
        E.g. ``"contact width 0.15 and blur 5.1 px from the fringes"``; ``""`` when
        nothing was measured.
    """
    from .fringe_optics import contact_width_profile, fringe_blur_profile

    auto_width = o.contact_width == "auto"
    auto_blur = auto_width and o.blur == "auto" and blur > 0
    width = float(o.contact_width) if not auto_width else defaults.FIT_CONTACT_WIDTH
    if not (auto_width or auto_blur) or not camera_photo(path):
        return blur, width, ""
    options = dict(fsigma=o.fsigma, m_per_px=o.m_per_px, field=field, mask=o.mask,
                   mu=o.mu, fit_gain=fit_gain, max_pixels=o.max_disk_pixels,
                   fringe_decay=o.fringe_decay, fit_background=fit_background)
    parts = []
    if auto_width:
        best = contact_width_profile(intensity, centers, radii, contacts, blur=blur,
                                     **options).best
        if math.isfinite(best):
            width = round(best, 2)
            parts.append(f"contact width {width:g}")
    if auto_blur:
        best = fringe_blur_profile(intensity, centers, radii, contacts, edge_blur=blur,
                                   contact_width=width, **options).best
        if math.isfinite(best):
            blur = round(best, 2)
            parts.append(f"blur {blur:g} px")
    return blur, width, (" and ".join(parts) + " from the fringes") if parts else ""


def write_solution(out_dir: str | os.PathLike, photo_solution: PhotoSolution) -> list[Path]:
    """Write a solved photo into ``out_dir`` (created if needed), each file atomically.

    Files: ``contacts.csv`` and ``disks.csv``
    (:mod:`forcetopo.photo.solve.files`), ``residual.tiff`` / ``residual.png`` (photo minus
    the fitted model), ``overlay.png`` (the photoelastic channel with the disks, contacts,
    walls and frame edges drawn: :func:`forcetopo.photo.overlay.packing_overlay`), ``solved.h5`` (a run file
    of one snapshot, status ``interrupted`` if the fit was stopped) and ``solve.json`` (parameters, provenance, convergence, and under
    ``fit`` the ``R²`` distribution, the flagged disks and the warnings:
    :meth:`forcetopo.photo.solve.report.FitReport.as_dict`).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    OSError
        A file that cannot be written (those already in place are complete).
    """
    import json

    from ..._atomic import write_text_atomically
    from .files import (
        write_residual_images,
        write_solution_contacts,
        write_solution_disks,
        write_solution_run,
    )
    from ..overlay import packing_overlay, write_overlay_png
    from .packing_fit import model_image

    ps = photo_solution
    o, s = ps.options, ps.solution
    out_dir = os.fspath(out_dir)
    provenance = ps.provenance()
    os.makedirs(out_dir, exist_ok=True)
    written = [
        write_solution_contacts(os.path.join(out_dir, "contacts.csv"), s),
        write_solution_disks(os.path.join(out_dir, "disks.csv"), s, ps.centers, ps.radii,
                             index_base=o.centers_index_base),
    ]
    model = model_image(ps.intensity.shape, ps.centers, ps.radii, ps.contacts, s.fn, s.ft,
                        fsigma=o.fsigma, m_per_px=o.m_per_px, field=ps.field, blur=ps.blur,
                        gain=s.gain, offset=s.offset, contact_width=ps.contact_width,
                        fringe_decay=o.fringe_decay, background=s.background)
    written += write_residual_images(out_dir, ps.intensity, model,
                                     metadata={"source": ps.path, "fsigma": o.fsigma})
    overlay = os.path.join(out_dir, "overlay.png")
    write_overlay_png(overlay, packing_overlay(ps.intensity, ps.centers, ps.radii,
                                               contacts=ps.contacts, walls=ps.walls,
                                               frames=ps.frames))
    written.append(overlay)
    written.append(write_solution_run(
        os.path.join(out_dir, "solved.h5"), s, ps.centers, ps.radii, ps.intensity.shape,
        source=ps.path, status="interrupted" if ps.stopped_by else "complete",
        provenance=provenance))
    record = {"params": s.params, "provenance": provenance, "converged": s.converged,
              "n_disks": int(ps.radii.size), "n_contacts": int(ps.contacts.m),
              "fit": ps.report.as_dict()}
    written.append(write_text_atomically(os.path.join(out_dir, "solve.json"),
                                         json.dumps(record, indent=2, default=float) + "\n"))
    return [Path(p) for p in written]
