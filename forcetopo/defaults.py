"""Default values of forcetopo's commands and of the library functions behind them.

Every default is declared once, here: the library modules take their constants from this
module and the command line shows the same values in ``--help``. The module imports nothing
but :mod:`math`, so ``forcetopo --help`` stays light (no NumPy).

Threshold grids and ranges given as text (``"0:4:0.02"``, ``"0,0.5,1"``, ``"45:80"``) are
parsed by :mod:`forcetopo.grids` (:func:`~forcetopo.grids.parse_grid`,
:func:`~forcetopo.grids.parse_range`), which imports no NumPy either; the text defaults below
(``*_THRESHOLDS``, ``*_BINS``) are in its syntax.

Units: forces in the mean particle force ``<F>`` (``F/<F>``), lengths of simulations in
``d_ave``, times in ``tau_c`` (``docs/model.md``), lengths in images in pixels.
"""

from __future__ import annotations

import math

# ----------------------------------------------------------------------------- simulate

#: Normal spring constant ``pi**2 / 2`` [average-disk mass / tau_c**2]: the undamped
#: collision of two average disks lasts ``tau_c``.
KN = math.pi**2 / 2

#: Coulomb friction coefficient of the paper.
MU = 0.5

#: Defaults of :class:`forcetopo.simulate.SimulationConfig` (the paper's poly-kinetic system
#: at N = 2000; ``docs/simulate.md``), field name -> value.
SIMULATION: dict[str, object] = {
    "n": 2000,
    "rp": 0.2,
    "kn": KN,
    "kt": 0.0,
    "mu": MU,
    "e_n": 0.5,
    "dt": 0.02,                 # [tau_c]
    "vc": 2.5e-5,               # [d_ave / tau_c]
    "rho0": 0.60,
    "rho_min": 0.62,
    "rho_max": 0.90,
    "rho_step": 0.005,
    "exposure": 450,            # [steps] = 9 tau_c, the paper's 1e-2 s camera exposure
    "seed": 0,
    "v_init": 1e-3,             # [d_ave / tau_c]
    "every_steps": 0,
    "steps": 0,
    "checkpoint_every": 500_000,
    "check_every": 1000,
    "wall_rows": "affine",      # rows contract with the box: no corner pockets (docs/model.md)
    "preset": "",
}

#: Least time between rewrites of a run file [s] (``--flush-seconds``).
FLUSH_SECONDS = 30.0

#: Numba threads of the DEM engine (``--threads``; 1 measured fastest on 2 cores).
THREADS = 1

# ----------------------------------------------------------------------------- ensemble

#: Realizations per ensemble, as in the paper (``--realizations``).
REALIZATIONS = 20

#: Root seed of ensembles, reproductions, the demo and rendered noise (``--seed``).
SEED = 0

#: Further attempts after a realization fails (``--retries``).
RETRIES = 2

#: Force thresholds ``F/<F>`` of the measures and ensembles: 0, 0.02, ..., 4 (201 values).
THRESHOLDS = "0:4:0.02"

#: Bin edges of ``P(F/<F>)``: 0, 0.05, ..., 6 (120 bins).
FORCE_BINS = "0:6:0.05"

#: Bin edges of ``g(r)`` [d_ave]: 0, 0.02, ..., 5 (250 bins).
R_BINS = "0:5:0.02"

# ----------------------------------------------------------------------------- images, homology

#: Resolution of force images painted from simulations [pixels per d_ave].
RESOLUTION = 10.0

#: Holes smaller than this fraction of ``d_ave**2`` are not counted in ``B1`` of painted
#: images (:func:`forcetopo.homology.min_hole_area_for`).
PORE_AREA_FRACTION = 0.05

#: ``min_hole_area`` of :func:`forcetopo.homology.betti_curve` [pixels]: the pore rule at the
#: default 10 pixels per d_ave, ``ceil(0.05 * 10**2)``.
MIN_HOLE_AREA = 5

#: Largest image built or read without being asked [pixels] (``--max-pixels``).
MAX_PIXELS = 50_000_000

#: Value of one grey level of a 16-bit PNG force image (``value = grey * scale``).
PNG_SCALE = 1e-3

# ----------------------------------------------------------------------------- photos

#: Photo channels; ``luminance`` is Rec. 601 luma ``0.299 R + 0.587 G + 0.114 B``.
CHANNELS = ("luminance", "red", "green", "blue")
CHANNEL = "luminance"

#: Force proxies of photos: raw intensity, squared gradient ``G^2``, ``G^2`` per disk.
PHOTO_MODES = ("intensity", "g2", "g2-disks")

#: Proxy of ``forcetopo analyze`` (``--mode``).
ANALYZE_MODE = "g2"

#: Proxy of ``forcetopo compare`` (``--mode``).
COMPARE_MODE = "g2-disks"

#: Normalization of force images: divide by the mean over particle pixels / disks, or not.
NORMALIZATIONS = ("mean", "none")
NORMALIZE = "mean"

#: Illumination: ``dark`` field (background dark, fringes bright), ``light`` field
#: (background bright, fringes dark), or ``auto`` (decided from the photo).
FIELDS = ("auto", "dark", "light")
FIELD = "auto"

#: Per-disk statistic of ``G^2``: mean (per unit area) or sum.
STATISTICS = ("mean", "sum")
STATISTIC = "mean"

#: Standard deviation of the Gaussian blur of the intensity before the ``G^2`` gradient
#: [pixels] (``--g2-blur``).
G2_BLUR = 2.0

#: Quantile of the disk-interior intensity taken as the unloaded level, ``1`` for no
#: clipping (``--g2-clip``).
G2_CLIP = 0.5

#: Fraction of the radius over which ``G^2`` is averaged for a disk (the rim is left out).
INTERIOR = 0.9

#: Standard deviation of the Gaussian that smooths the ``g2`` proxy image [pixels].
SMOOTH = 1.0

#: Index of the first pixel's centre in centres files: 1 (MATLAB, PeGS) or 0 (OpenCV, NumPy).
CENTERS_INDEX_BASE = 1

#: Hough sensitivity in ``(0, 1)``: higher finds more (and weaker) circles.
SENSITIVITY = 0.8

#: Upper Canny threshold of the Hough edge detector [grey levels of an 8-bit image].
EDGE_THRESHOLD = 60.0

#: Standard deviation of the Gaussian blur before disk detection [pixels].
DETECT_BLUR = 2.0

#: ``forcetopo detect`` / :func:`forcetopo.photo.find_disks`: sensitivity in ``(0, 1)``; higher
#: accepts disks less of whose edge is seen (``--sensitivity``).
DETECT_SENSITIVITY = 0.8

#: Side of the detection image the disks are on: bright (dark background), dark (bright
#: background, light field) or auto (both tried, the better-scoring kept).
DETECT_POLARITIES = ("auto", "bright", "dark")
DETECT_POLARITY = "auto"

#: Standard deviation of the Gaussian blur of the image the disk edges are measured on [pixels].
DETECT_EDGE_BLUR = 1.0

#: Found disks whose centres are closer than this times the sum of their radii overlap more
#: than touching disks do; the lower-scoring one is dropped.
DETECT_OVERLAP = 0.8

#: An estimated radius range is ``(s / spread, s * spread)`` around the typical radius ``s``.
DETECT_RANGE_SPREAD = 1.6

#: Channel ``forcetopo detect`` reads by default (PeGS photos: the red channel is the
#: detection image).
DETECT_CHANNEL = "luminance"

#: Disks whose edges are closer than this fraction of the mean radius touch.
CONTACT_TOLERANCE = 0.15

#: Contacts from the photo (:func:`forcetopo.photo.photo_contacts`): disks whose edges are
#: closer than this fraction of the mean radius may touch; the photo's evidence decides.
PHOTO_CONTACT_TOLERANCE = 0.15

#: Least evidence of a load at a contact point: mean ``G^2`` within ``CONTACT_PATCHES`` radii
#: of the point over the disk's mean ``G^2`` (on both disks of a pair).
CONTACT_EVIDENCE = 0.5

#: A disk shows a load when its intensity changes by this fraction of the photo's range
#: across its radius (mean ``G^2`` above ``(LOAD_CONTRAST * range / R)^2``).
LOAD_CONTRAST = 0.05

#: Neighbourhoods of a contact point whose ``G^2`` is its evidence [fractions of the radius]:
#: the largest evidence over them counts (resolved contact spots; blurred ones).
CONTACT_PATCHES = (0.2, 0.4)

#: Disks whose edges lie within this fraction of the mean radius of a wall's line may touch
#: it; and disks resting on one line within it make a wall (:func:`forcetopo.photo.find_walls`).
WALL_TOLERANCE = 0.35

#: A wall found without a straight edge in the photo needs at least half of its disks to
#: push on it: rim evidence facing it of at least this (a free surface's rims are quiet).
WALL_EVIDENCE = 1.0

#: Fewest disks resting on a found wall.
WALL_MIN_DISKS = 3

#: Wall contacts are sought along the rim within this angle of the wall's normal [degrees].
WALL_SCAN_DEG = 35.0

#: A found wall contact matches a true one of the same disk within this angle [degrees], and
#: true wall contacts of one disk closer than twice it count as one (scoring,
#: :func:`forcetopo.photo.match_contacts`: simulated walls are rows of disks, whose contacts
#: sit up to about 34 degrees off the wall's normal).
WALL_MATCH_DEG = 35.0

# ----------------------------------------------------------------------------- polariscope

#: Polariscope fields of a model photo: ``dark`` (crossed circular polarisers, intensity
#: ``sin^2``) and ``light`` (``cos^2``); the field of ``forcetopo render`` and the one the
#: solver's library functions assume (``solve --field`` adds ``auto``, :data:`FIELDS`).
POLARISCOPE_FIELDS = ("dark", "light")
POLARISCOPE_FIELD = "dark"

#: Standard deviation of the Gaussian blur of the optics [pixels], rendered
#: (``render --blur``) or modelled in the fit (``solve --blur``); 0 = none.
OPTICS_BLUR = 0.0

# ----------------------------------------------------------------------------- render

#: Stress-optic coefficient [N/m] as text, ``F`` or ``F,F2,F3`` for RGB (``render --fsigma``;
#: 140 N/m is that of PeGS2's Step09 test photos).
RENDER_FSIGMA = "140"

#: Resolution of photos rendered from run files [pixels per mean diameter].
RENDER_PX_PER_DIAMETER = 80.0

#: Physical mean diameter of rendered run files [m] (1 cm, the size of common
#: photoelastic disks).
RENDER_DIAMETER_M = 0.01

#: Fringe order ``8 F / (pi D fsigma)`` at the centre of a mean disk under the mean contact
#: force, diametrally: sets the automatic force unit of rendered run files.
RENDER_MEAN_ORDER = 1.0

#: How the unsigned tangential forces ``|F_t|`` of a run file get their signs: chosen to
#: balance each disk, dropped (normal forces only), or all positive.
TANGENTIAL_MODES = ("balanced", "none", "positive")
TANGENTIAL = "balanced"

#: Camera: a disk pixel is ``offset + gain * I`` [intensity units] before blur and noise.
RENDER_GAIN = 1.0
RENDER_OFFSET = 0.0

#: Standard deviation of the additive Gaussian noise after the blur [intensity units].
RENDER_NOISE = 0.0

#: Encoding exponent: the stored value is ``v ** (1 / gamma)`` (1 = linear).
RENDER_GAMMA = 1.0

#: Samples per pixel side (1 = the pixel centre only).
RENDER_SUPERSAMPLE = 1

#: Bit depths of rendered PNG photos, and the default.
PNG_BITS = (8, 16)
RENDER_BITS = 8

# ----------------------------------------------------------------------------- solve

#: Without a contacts file, disks whose edges are closer than this fraction of the mean
#: radius touch (``solve --contact-tolerance``, :func:`forcetopo.photo.contact_list`).
SOLVE_CONTACT_TOLERANCE = 0.1

#: Where ``solve`` takes its contacts without a contacts file (``solve --contacts-from``):
#: ``photo``, the pairs and wall contacts whose fringes show a load
#: (:func:`forcetopo.photo.photo_contacts`), or ``geometry``, every pair closer than the
#: contact tolerance and every disk against a wall.
CONTACTS_FROM = ("photo", "geometry")
SOLVE_CONTACTS_FROM = "photo"

#: The container's walls for ``solve`` (``solve --walls``): ``auto`` finds them in the photo
#: (:func:`forcetopo.photo.find_walls`), ``none``, or walls given in pixels.
SOLVE_WALLS = "auto"

#: The optics' blur and the intensity scale for ``solve`` (``solve --blur``, ``--fit-gain``):
#: ``auto`` measures the blur on the disks' edges and fits each disk's gain and offset on a
#: camera photo (8 bits a channel, not a forcetopo render), and keeps :data:`OPTICS_BLUR`
#: and the unit scale otherwise (``docs/solve.md``, *Camera photos*).
SOLVE_BLUR = "auto"
SOLVE_FIT_GAIN = "auto"
#: A background over each disk, a linear gradient and a radial term (``solve
#: --fit-background``; ``auto`` fits it on a camera photo: in light field an unloaded disk
#: shows the illumination at full strength, and in either field the rims are dimmer than
#: the middles. Median R²: Gsq fixed_condition 0.364 -> 0.493, multi-points-compress 0.681
#: -> 0.756 (gradient -> with the radial term), Step09-0001 0.861 -> 0.893, test.jpg 0.873
#: -> 0.898 (none -> both), test.jpg's whole solve 54 s of CPU; ``docs/solve.md``).
SOLVE_FIT_BACKGROUND = "auto"

#: ``solve --fringe-signal``: disks whose photo shows no fringe signal (their chroma, or on a
#: monochrome photo their photoelastic channel, at the texture level of the photo's other
#: fringe-less disks; ``forcetopo.photo.solve.fringe_signal``) are fitted as unloaded, flagged
#: ``nofringe`` and their ``R²`` reported apart (``docs/solve.md``).
SOLVE_FRINGE_SIGNAL = True

#: After the solve, each loaded disk's centre is moved (up to a tenth of its radius) to
#: where its solved loads best draw its fringes and the packing solved again on the new
#: centres (``solve --refine-centers``; ``forcetopo.photo.solve.centre_fit``): ``True`` up to
#: two rounds on every loaded disk; ``"auto"`` (the default) one round on the disks fitting
#: worst, on camera photos in light field only.
SOLVE_REFINE_CENTERS = "auto"

#: ``refine_centers="auto"``: on camera photos in light field, one round of the refinement
#: on the disks whose solved ``R²`` is below this (the Gsq photos: fixed_condition's median
#: ``R²`` 0.486 → 0.591 for 1.9 times the CPU; ``docs/solve.md``).
SOLVE_REFINE_CENTERS_BELOW = 0.6

#: Given centres refined on the disks' own edges before the fit (``solve --edge-centers``;
#: ``forcetopo.photo.solve.edge_centres``): off by default (on the Gsq phone photos the
#: disks' outlines include their side walls seen in perspective, and the edges' centres did
#: not raise the fit; ``docs/solve.md``, *Centres from the disks' edges*); ``"auto"``: on
#: camera photos in light field.
SOLVE_EDGE_CENTERS = False
#: The outlines ``--edge-centers`` fits (``solve --edge-faces``): one circle per disk, or the
#: union of its front and back faces shifted by one parallax field over the photo, the centre
#: at the mid-plane or a face (``forcetopo.photo.solve.parallax``); one circle by default
#: (``docs/solve.md``, *The disks' outlines seen off-axis*).
EDGE_FACES = ("one", "mid", "front", "back")
SOLVE_EDGE_FACES = "one"

#: Contact half-width as a fraction of the radius (``solve --contact-width``; 0: point loads)
#: and the white-light fading of the fringes with their order (``solve --fringe-decay``; 0:
#: monochrome) (``docs/solve.md``, *Options of the model for real photos*).
FIT_CONTACT_WIDTH = 0.0
FIT_FRINGE_DECAY = 0.0
#: ``solve --contact-width``: ``auto`` measures the contact width on the fringes of a camera
#: photo's most strongly fringed disks (and refines the blur there), 0 otherwise
#: (``docs/solve.md``, *The contact width and the blur from the fringes*).
SOLVE_CONTACT_WIDTH = "auto"

#: Pixels within this fraction of the radius are fitted (the rim and the contact points,
#: where fringes are denser than the pixels, are left out) (``solve --mask``).
FIT_MASK = 0.9

#: Best-scoring candidate loads refined by least squares per disk (``solve --starts``).
#: Above one fringe the residual's minimum around the true load is narrow, and more
#: candidates and starts find it more often (``docs/benchmarks.md``, *Above one fringe*:
#: 3 and 400 recovered 3 of 8 packings at a mean load of one ``fsigma R``, 8 and 2000 7 of
#: 8, at 0.04-0.06 s of CPU per disk instead of 0.02-0.03).
FIT_STARTS = 8

#: Balanced candidate loads scored per disk before fitting.
FIT_CANDIDATES = 2000

#: Above this many interior pixels a disk is sampled on a coarser grid [pixels]
#: (``solve --max-disk-pixels``).
FIT_MAX_DISK_PIXELS = 4000

#: Weight of each disk's balance rows ``(sum Fx, sum Fy, sum ft) / (fsigma R)`` in the
#: joint fit, against its pixel residuals [intensity] (``solve --balance-weight``,
#: :func:`forcetopo.photo.solve.packing_fit.solve_packing`; measurements in ``docs/solve.md``).
SOLVE_BALANCE_WEIGHT = 30.0

#: Weight of the whole packing's balance rows ``(sum Fx, sum Fy)`` over its boundary
#: contacts in the joint fit, per ``sqrt(N)`` disks' balance rows (``solve
#: --packing-balance``; 0: none; :func:`forcetopo.photo.solve.packing_fit.solve_packing`,
#: measurements in ``docs/solve.md``).
SOLVE_PACKING_BALANCE = 1.0

#: Weight of the disks per unit face area [N/m^2] (density x thickness x g), acting down the
#: photo, in each disk's and the packing's balance (``solve --areal-weight``); 0: not
#: modelled (a photo gives neither the thickness nor the density; ``docs/solve.md``).
SOLVE_AREAL_WEIGHT = 0.0

#: Weight of the least-friction prior on the tangential force of each boundary contact the
#: photo does not show (behind a frame, beyond the photo), times the hidden fraction of its
#: neighbourhood, against one of a disk's balance rows (``solve --hidden-friction``; 0:
#: none; :mod:`forcetopo.photo.solve.wall_friction`, measurements in ``docs/solve.md``).
SOLVE_HIDDEN_FRICTION = 0.0

#: Output directory of ``forcetopo solve``.
SOLVE_OUT = "solved"

# ----------------------------------------------------------------------------- import

#: How the box of an imported run is found: ``auto`` (walls if there are wall particles,
#: else the file's box, else the particles'), from the file (LAMMPS box bounds, MercuryDPM
#: domain), from the wall particles' inner edges, or from the bulk disks' outer edges.
BOX_RULES = ("auto", "file", "walls", "particles")
BOX_RULE = "auto"

#: ``--length-scale`` / ``--force-scale`` keywords: the mean bulk diameter of the first
#: frame, the mean ``|F_n|`` over the contacts of the first frame that has any.
LENGTH_SCALE = "mean-diameter"
FORCE_SCALE = "mean-normal-force"

#: Source time of one forcetopo time unit (1: times stay in source units).
TIME_SCALE = 1.0

#: Frames averaged into one snapshot's forces (the exposure); 1 = instantaneous.
AVERAGE = 1

#: Friction models of a run, for the rattler rule of ``Z``: ``static`` friction, or
#: ``kinetic`` (no tangential force at rest); that of imported runs.
FRICTIONS = ("static", "kinetic")
FRICTION = "static"

#: Largest spread of z in imported 2D data [mean diameters]; more is 3D data, refused.
Z_TOLERANCE = 1e-6

#: Largest gap between two imported disks listed as a contact, as a fraction of
#: ``r_i + r_j``: a larger one means the contact rows do not belong to these atoms (wrong id
#: columns, another frame) and is refused.
CONTACT_GAP = 0.25

#: Friction coefficient of the import's Coulomb check (``--mu``): ``|ft| <= mu |fn|`` is
#: expected on nearly every contact row; more than :data:`COULOMB_FRACTION` of the rows
#: above it is reported (``fn`` and ``ft`` swapped?).
COULOMB_MU = 1.0
COULOMB_FRACTION = 0.05

#: A bulk disk reaching past a box side by more than this [mean diameters] with no wall
#: contact on that side is reported (walls the import did not see, e.g. ``fix wall/gran``).
EDGE_OVERLAP = 1e-3

# ----------------------------------------------------------------------------- commands

#: ``forcetopo analyze``: thresholds ``F/<F>`` and output directory.
ANALYZE_THRESHOLDS = "0:3:0.05"
ANALYZE_OUT = "results"

#: ``forcetopo compare``: output directory, compared curves, largest threshold ``F/<F>``.
COMPARE_OUT = "compare"
COMPARE_QUANTITY = "b0,b1"
COMPARE_FBAR_MAX = 3.0
#: ``forcetopo compare`` modes: the photo's per-disk ``G^2`` against the ensemble's ``F/<F>``
#: (``g2-disks``, the default) or the photo's solved forces ``F/<F>`` (``solved``).
COMPARE_MODES = ("g2-disks", "solved")
#: ``forcetopo compare --as-photo``: the photo's scale [m per pixel] when not given (PeGS2's
#: Step09 photos), run files rendered, every k-th rho target rendered.
COMPARE_M_PER_PX = 4.375e-5
COMPARE_AS_PHOTO_REALIZATIONS = 2
COMPARE_AS_PHOTO_RHO_EVERY = 1

#: ``forcetopo demo``: disks, wall speed [d_ave / tau_c] (the paper: 2.5e-5), preset and
#: output directory.
DEMO_N = 400
DEMO_VC = 1e-4
DEMO_PRESET = "poly-kinetic"
DEMO_OUT = "forcetopo-demo"

#: ``forcetopo figures``: formats, and the system of Figs. 1-3 (the paper's).
FIGURE_FORMATS = "png,pdf"
FIGURE_SYSTEM = "poly-kinetic"

#: ``forcetopo reproduce``: bootstrap resamples of rho_c per ensemble.
RESAMPLES = 400
