"""Synthetic photos shared by the solver's tests: three disks of radius ``R`` pixels in a row
between two walls, loaded along the row and, when ``squeezed``, the middle one also across it."""

import math

import numpy as np

from forcetopo.photo.solve.packing_fit import contact_list

FSIGMA, M_PER_PX, R = 140.0, 1e-4, 40.0   # N/m, m per pixel, pixels


def disk_row(first: float = 50.0, squeezed: bool = True):
    """Centres (pixels, 80 apart along x from ``(first, first)``), radii and the contact list
    of the row: disk-disk contacts 0-1 and 1-2, walls at the row's two ends and, when
    ``squeezed``, two walls across the middle disk."""
    centers = np.array([[first, first], [first, first + 80.0], [first, first + 160.0]])
    radii = np.full(3, R)
    boundary = [[0, math.pi], [2, 0.0]]
    if squeezed:
        boundary += [[1, -math.pi / 2], [1, math.pi / 2]]
    return centers, radii, contact_list(centers, radii, pairs=[[0, 1], [1, 2]],
                                        boundary=boundary)


def row_loads(contacts, load: float):
    """Normal loads (N): ``load`` fsigma R along the row, half that across the middle disk;
    and the tangential loads (zero)."""
    unit = FSIGMA * R * M_PER_PX
    fn = np.where((contacts.j < 0) & (contacts.i == 1), 0.5, 1.0) * load * unit
    return fn, np.zeros(contacts.m)


def write_camera_photo(tmp_path, name, image, contacts):
    """Write ``image`` (intensity 0-1) as an 8-bit photo ``tmp_path / name`` and the contacts
    as ``tmp_path / "contacts.csv"`` (i, j, angle); return both paths."""
    import cv2

    photo = tmp_path / name
    cv2.imwrite(str(photo), np.rint(np.clip(image, 0, 1) * 255).astype(np.uint8))
    rows = ["i,j,angle"] + [f"{int(i)},{int(j)},{float(a)!r}" for i, j, a in
                            zip(contacts.i, contacts.j, contacts.angle)]
    (tmp_path / "contacts.csv").write_text("\n".join(rows) + "\n")
    return photo, tmp_path / "contacts.csv"


def pores_packing(seed, n=14, r=30.0, margin=20.0):
    """A loose random packing of ``n`` polydisperse disks (radii ``r`` +- 20 %) relaxed in a
    box so that pores separate most of them, each pair closer than 1 px a contact, shifted
    by ``margin``: ``(centres, radii, contacts, side)`` in pixels (``side`` the box's side
    with a margin on each end)."""
    rng = np.random.default_rng(seed)
    radii = r * rng.uniform(0.8, 1.2, n)
    side = math.sqrt(np.sum(math.pi * radii ** 2) / 0.6)
    pos = rng.uniform(0, side, (n, 2))
    eye = np.eye(n)
    for _ in range(400):
        d = pos[:, None, :] - pos[None, :, :]
        dist = np.hypot(d[..., 0], d[..., 1]) + eye
        over = np.clip(radii[:, None] + radii[None, :] - dist, 0, None) * (1 - eye)
        pos += 0.5 * ((over / dist)[..., None] * d).sum(axis=1)
        pos = np.clip(pos, radii[:, None], side - radii[:, None])
    centers = pos + margin
    d = centers[:, None, :] - centers[None, :, :]
    gap = np.hypot(d[..., 0], d[..., 1]) - radii[:, None] - radii[None, :]
    pairs = np.argwhere(np.triu(gap < 1.0, 1))
    return centers, radii, contact_list(centers, radii, pairs=pairs), side + 2 * margin


def light_row_photo(seed, load=1.4):
    """A light-field photo (gain 0.5, offset 0.2, background 0.9, noise sd 0.01) of
    :func:`disk_row` (squeezed) at ``load`` (:func:`row_loads`), 100 x 260 px:
    ``(centres, radii, contacts, fn, photo, rng)``, ``rng`` the generator that drew the
    noise (seeded ``seed``), to draw more from."""
    from forcetopo.photo.solve.packing_fit import model_image

    centers, radii, contacts = disk_row(squeezed=True)
    fn, ft = row_loads(contacts, load)
    shape = (100, 260)
    model = model_image(shape, centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="light", gain=0.5, offset=0.2)
    rng = np.random.default_rng(seed)
    photo = np.where(np.isfinite(model), model, 0.9) + rng.normal(0.0, 0.01, shape)
    return centers, radii, contacts, fn, photo, rng
