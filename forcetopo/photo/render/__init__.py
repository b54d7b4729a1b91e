"""The forward model: a packing's contact forces into a synthetic photoelastic photo.

- :mod:`.stress` — the stress of a disk under point contact forces (sum of Flamant solutions),
  ``sigma_1 - sigma_2`` and the polariscope intensity.
- :mod:`.fringe` — fringe intensity of a principal stress difference (monochrome or white light).
- :mod:`.scene` — disks [pixels] and contact forces [N] to render; their CSV files.
- :mod:`.image` — synthetic photos: optics, camera effects, supersampling.
- :mod:`.from_snapshot` — a simulated snapshot as a scene (run lengths to pixels, model
  forces to newtons, signs of the stored tangential magnitudes).
- :mod:`.files` — photos written as PNG with provenance, from run files or CSVs.
- :mod:`.proxy_calibration` — how well the per-disk ``G^2`` proxy tracks force, on rendered
  photos of known forces.

The forward model's public names are importable from :mod:`forcetopo.photo`, the proxy
calibration's from :mod:`forcetopo`. See ``docs/render.md``.
"""
