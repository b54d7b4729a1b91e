"""The inverse model: contact forces of a packing fitted to its photoelastic photo.

- :mod:`.photo_contacts` — contacts from the geometry confirmed by the photo, wall contacts.
- :mod:`.walls` — container walls: straight edges found from the disks and the photo, or given
  in pixels.
- :mod:`.disk_fit` — contact forces of one disk fitted to its fringes (balanced by construction).
- :mod:`.contact_start` — a per-contact start for one disk's fit from the fringes near each
  contact.
- :mod:`.packing_scan` — a scan of every contact's force over the whole packing.
- :mod:`.propagation` — known contacts carried to the neighbours, the load they leave free
  scanned; the seed's scan of a disk alone where no disk is known.
- :mod:`._fit_kernels` — compiled kernels of the pixel model's cost and normal equations.
- :mod:`.packing_fit` — contact forces of a whole packing (per-disk fits, then one joint fit).
- :mod:`.edge_blur` — the optics' blur measured on the disks' edges.
- :mod:`.edge_centres` — given centres refined on the disks' own edges before the fit.
- :mod:`.parallax` — the outlines seen off-axis: two faces and one parallax field.
- :mod:`.fringe_optics` — the contact width and the fringes' blur measured on the fringes.
- :mod:`.report` — how well a solved photo fits: numbers and warnings.
- :mod:`.files` — a solution written as CSV files, a residual image and a run file.
- :mod:`.from_photo` — a photo into contact forces and its result files (what ``solve`` runs).

Walls and contacts are importable from :mod:`forcetopo.photo`, the solver's public names from
:mod:`forcetopo`. See ``docs/solve.md``.
"""
