"""Speed of the photoelastic forward model: a synthetic photo of ~1000 disks at 80 px per disk.

Scene: a jittered triangular lattice of bidisperse disks (mean diameter ``--px`` pixels), every
pair closer than ``r_i + r_j + 1 px`` a contact with random normal and tangential forces, the
outer disks also loaded by two boundary contacts. Prints medians over ``--repeat`` runs of:

- ``render_photo`` (Numba kernel, one core): grey, grey + blur 1 px + noise, supersample 2,
  RGB (three fsigma);
- the same photo's disks evaluated with vectorised NumPy (one array per disk over its pixels
  and contacts; the obvious pure-NumPy way), as the peer in the same run;
- ``disk_stress`` alone: nanoseconds per point and contact.

With ``--figure PATH`` it draws instead the figure of ``docs/render.md``: a disk under
diametral load as rendered, its intensity along the loaded diameter against the closed form
``sin^2(4 P R / (fsigma (R^2 - y^2)))``, and an RGB light-field render of part of the scene.

Run by hand (about a minute)::

    python benchmarks/render.py                # 1000 disks, 80 px per disk
    python benchmarks/render.py --disks 200 --repeat 3
    python benchmarks/render.py --figure docs/render-diametral.png
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout

from forcetopo.photo import ContactForces, Optics, Scene, disk_loads, disk_stress  # noqa: E402
from forcetopo.photo import render_photo  # noqa: E402

from _common import call_times  # noqa: E402


def lattice_scene(n_disks: int, px: float, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n_disks)))
    r_mean = px / 2
    radii = np.where(rng.random(n_disks) < 0.5, 0.9, 1.1) * r_mean
    pitch = 2.3 * r_mean  # no overlaps (radii up to 1.1 r_mean), so every pixel has one disk
    k = np.arange(n_disks)
    rows = (k // side) * pitch * math.sqrt(3) / 2
    cols = (k % side) * pitch + ((k // side) % 2) * pitch / 2
    centers = np.column_stack([rows, cols]) + rng.normal(0, 0.02 * r_mean, (n_disks, 2))
    centers += 1.3 * r_mean
    from scipy.spatial import cKDTree

    pairs = cKDTree(centers).query_pairs(2.6 * r_mean, output_type="ndarray")
    gap = np.hypot(*(centers[pairs[:, 0]] - centers[pairs[:, 1]]).T) - radii[pairs].sum(axis=1)
    pairs = pairs[gap < 0.2 * pitch]
    m = pairs.shape[0]
    i = list(pairs[:, 0])
    j = list(pairs[:, 1])
    fn = list(rng.uniform(0.2, 2.0, m))
    ft = list(rng.normal(0, 0.2, m))
    angle = [math.nan] * m
    edge = np.flatnonzero((k < side) | (k % side == 0))
    for d in edge:
        for a in rng.uniform(-math.pi, math.pi, 2):
            i.append(d)
            j.append(-1)
            fn.append(rng.uniform(0.2, 2.0))
            ft.append(0.0)
            angle.append(a)
    return Scene.build(centers, radii, ContactForces.from_arrays(i, j, fn, ft, angle))


def numpy_render(scene: Scene, fsigma: float, m_per_px: float) -> np.ndarray:
    """Per disk: all its pixels at once, all its contacts broadcast (NumPy only)."""
    from forcetopo.photo.render.stress import contact_forces

    height, width = scene.shape
    image = np.zeros(scene.shape)
    loads = disk_loads(scene.centers, scene.contacts)
    for d in range(scene.radii.size):
        (cy, cx), r = scene.centers[d], scene.radii[d]
        r0, r1 = max(0, math.ceil(cy - r)), min(height - 1, math.floor(cy + r))
        c0, c1 = max(0, math.ceil(cx - r)), min(width - 1, math.floor(cx + r))
        yy, xx = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        inside = (yy - cy) ** 2 + (xx - cx) ** 2 <= r * r
        y = ((yy[inside] - cy) * m_per_px)[:, None]
        x = ((xx[inside] - cx) * m_per_px)[:, None]
        angles, fn, ft = loads.of(d)
        fx, fy = contact_forces(angles, fn, ft)
        rm = r * m_per_px
        rx, ry = x - rm * np.cos(angles), y - rm * np.sin(angles)
        r2 = rx * rx + ry * ry
        w = -2 / math.pi * (fx * rx + fy * ry) / (r2 * r2)
        sxx, syy, sxy = (w * rx * rx).sum(1), (w * ry * ry).sum(1), (w * rx * ry).sum(1)
        image[yy[inside], xx[inside]] = np.sin(np.pi * np.hypot(sxx - syy, 2 * sxy) / fsigma) ** 2
    return image


def median_time(fn, repeat):
    return float(np.median(call_times(fn, repeat)[0]))


def figure(path: str) -> None:
    """Draw the diametral-compression check and an RGB render (``docs/render.md``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcetopo.photo import fringe_intensity, stress_difference

    radius, m_per_px, load, fsigma = 60.0, 1e-4, 1.2, 140.0
    contacts = ContactForces.from_arrays([0, 0], [-1, -1], [load, load], [0.0, 0.0],
                                         [math.pi / 2, -math.pi / 2])
    disk = Scene.build([[radius + 2, radius + 2]], [radius], contacts)
    photo = render_photo(disk, Optics(fsigma=fsigma, m_per_px=m_per_px, supersample=3))
    y_px = np.arange(disk.shape[0]) - (radius + 2)
    on = np.abs(y_px) <= radius
    y_fine = np.linspace(-0.97, 0.97, 4000) * radius * m_per_px
    r_m = radius * m_per_px
    closed = np.sin(4 * load * r_m / (fsigma * (r_m ** 2 - y_fine ** 2))) ** 2
    single = fringe_intensity(stress_difference(0 * y_px, y_px * m_per_px, r_m,
                                                [math.pi / 2, -math.pi / 2], load, 0.0),
                              fsigma)
    from forcetopo.photo import balance_forces

    scene = lattice_scene(64, 70.0)
    scene = Scene.build(scene.centers, scene.radii, balance_forces(scene)[0], scene.shape)
    rgb = render_photo(scene, Optics(fsigma=(300.0, 390.0, 480.0), m_per_px=0.01 / 70,
                                     field="light", background=0.9, blur=0.7,
                                     supersample=2)).image
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), dpi=80,
                             gridspec_kw={"width_ratios": [1, 1.5, 1]})
    axes[0].imshow(photo.image, cmap="gray", vmin=0, vmax=1)
    axes[0].set_title(f"diametral load {load:g} N, dark field", fontsize=9)
    axes[0].axis("off")
    axes[1].plot(y_fine / r_m, closed, lw=0.8, color="0.6", label="closed form")
    axes[1].plot(y_px[on] / radius, single[on], ".", ms=3, color="C3",
                 label="rendered (pixel centres)")
    axes[1].set_xlim(-1, 1)
    axes[1].set_xlabel("y / R along the loaded diameter")
    axes[1].set_ylabel("intensity")
    axes[1].legend(fontsize=8, loc="lower center")
    axes[2].imshow(rgb[:300, :300])
    axes[2].set_title("balanced loads, RGB, light field", fontsize=9)
    axes[2].axis("off")
    fig.tight_layout()
    fig.savefig(path)
    print(f"wrote {path}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--disks", type=int, default=1000)
    parser.add_argument("--px", type=float, default=80.0, help="pixels per mean diameter")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--figure", metavar="PATH", help="draw the docs figure instead")
    args = parser.parse_args(argv)
    if args.figure:
        figure(args.figure)
        return
    scene = lattice_scene(args.disks, args.px)
    m_per_px = 0.01 / args.px
    fsigma = 140.0
    base = Optics(fsigma=fsigma, m_per_px=m_per_px)
    render_photo(Scene.build(scene.centers[:2], scene.radii[:2], ContactForces.empty()),
                 base)  # compile / load the Numba cache
    ours = render_photo(scene, base).image
    peer = numpy_render(scene, fsigma, m_per_px)
    on = render_photo(scene, base).labels >= 0
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}; numpy {np.__version__}")
    print(f"scene: {scene.radii.size} disks, {len(scene.contacts)} contacts, "
          f"{scene.shape[1]} x {scene.shape[0]} px, {int(on.sum()):,} disk pixels; "
          f"max |ours - numpy| on disks = {np.abs(ours - peer)[on].max():.1e}")
    cases = [
        ("render_photo grey", lambda: render_photo(scene, base)),
        ("render_photo grey, blur 1 + noise 0.05",
         lambda: render_photo(scene, Optics(fsigma=fsigma, m_per_px=m_per_px, blur=1.0,
                                            noise=0.05), seed=1)),
        ("render_photo supersample 2",
         lambda: render_photo(scene, Optics(fsigma=fsigma, m_per_px=m_per_px, supersample=2))),
        ("render_photo RGB (3 fsigma)",
         lambda: render_photo(scene, Optics(fsigma=(120.0, 140.0, 170.0), m_per_px=m_per_px))),
        ("peer: vectorised NumPy per disk", lambda: numpy_render(scene, fsigma, m_per_px)),
    ]
    results = {}
    for name, fn in cases:
        results[name] = median_time(fn, args.repeat)
        print(f"{name:45s} {results[name]:7.3f} s (median of {args.repeat})")
    print(f"ratio numpy / render_photo grey: "
          f"{results[cases[-1][0]] / results[cases[0][0]]:.1f}")
    x = np.random.default_rng(0).uniform(-0.004, 0.004, (2, 1_000_000))
    angles = np.linspace(0, 2 * math.pi, 6, endpoint=False)
    t = median_time(lambda: disk_stress(x[0], x[1], 0.005, angles, 1.0, 0.1), args.repeat)
    print(f"disk_stress: {t / (x.shape[1] * angles.size) * 1e9:.1f} ns per point and contact")


if __name__ == "__main__":
    main()
