"""``forcetopo simulate``: run a compression and write its HDF5 snapshots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import defaults
from ._parser import command


def _default(name: str) -> str:
    """The default of a SimulationConfig field as ``--help`` shows it (``2.5e-5``, ``0.6``)."""
    return f"{defaults.SIMULATION[name]:g}".replace("e-0", "e-").replace("e+0", "e+")


#: Help for each SimulationConfig field exposed as ``--name`` (underscores become dashes).
FIELD_HELP = {
    "n": f"number of bulk disks (default {_default('n')})",
    "rp": f"polydispersity in [0, 1): radii uniform in r_ave(1 +- rp/2) (default {_default('rp')})",
    "kn": "normal spring constant [avg-disk mass / tau_c^2] (default pi^2/2)",
    "kt": "tangential spring constant; 0 = kinetic friction (static presets: 0.8 kn)",
    "mu": f"Coulomb friction coefficient (default {_default('mu')})",
    "e_n": f"normal restitution coefficient in (0, 1] (default {_default('e_n')})",
    "dt": f"time step [tau_c] (default {_default('dt')})",
    "vc": f"inward wall speed [d_ave / tau_c] (default {_default('vc')})",
    "rho0": f"packing fraction of the initial lattice (default {_default('rho0')})",
    "rho_min": f"first packing fraction of the snapshot schedule (default {_default('rho_min')})",
    "rho_max": f"last packing fraction of the snapshot schedule (default {_default('rho_max')})",
    "rho_step": f"packing-fraction step of the schedule (default {_default('rho_step')})",
    "exposure": "steps the force is averaged over before each snapshot (default "
    f"{_default('exposure')})",
    "seed": f"random seed of radii and initial velocities (default {_default('seed')})",
    "v_init": "std of the initial velocity components [d_ave / tau_c] (default "
    f"{_default('v_init')})",
    "every_steps": f"also take a snapshot every K steps (default {_default('every_steps')} = off)",
    "steps": "run length in steps where no rho target applies (open box, vc=0); stops early "
    f"otherwise (default {_default('steps')})",
    "checkpoint_every": "steps between checkpoints (default "
    f"{defaults.SIMULATION['checkpoint_every']})",
    "check_every": f"steps between health checks (default {_default('check_every')})",
    "wall_rows": "wall model: affine = rows contract with the box, no corner pockets; rigid = "
    "rows keep their spacing and slide through each other at the corners (default "
    f"{defaults.SIMULATION['wall_rows']}; docs/model.md)",
}

#: String fields and their choices (the values of ``forcetopo.simulate.config.WALL_ROWS``).
_CHOICE_FIELDS = {"wall_rows": ("affine", "rigid")}

#: Fields parsed as integers (the same set as in ``forcetopo.simulate.config``, which this
#: module does not import so that ``--help`` stays light; a test keeps them equal).
_INT_FIELDS = {"n", "exposure", "seed", "every_steps", "steps", "checkpoint_every", "check_every"}


#: ``forcetopo simulate --help``: the one-line summary and the description.
HELP = "run a DEM compression and write HDF5 snapshots"
DESCRIPTION = (
    "Compress 2D disks between four rough walls (Kondic et al. 2012) and write force "
    "snapshots at packing fractions rho_min..rho_max to an HDF5 file "
    "(docs/file-format.md). Precedence: defaults < --preset < --config file < flags."
)


def _declare(p) -> None:
    """The options of ``forcetopo simulate``."""
    p.add_argument("--out", "-o", metavar="FILE.h5", help="output file (required unless --resume)")
    p.add_argument("--preset", metavar="NAME",
                   help="poly-kinetic, poly-static, mono-static or mono-kinetic")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of parameters (name = value)")
    p.add_argument("--resume", metavar="FILE.h5",
                   help="continue an interrupted run from its checkpoint (its own parameters)")
    p.add_argument("--init", metavar="FILE",
                   help="start from a configuration: CSV x,y,r[,vx,vy,omega] or an HDF5 run "
                   "file (FILE.h5 or FILE.h5:K for snapshot K; default the last)")
    p.add_argument("--walls", choices=("none", "box", "snapshot"),
                   help="none = open box; box = walls at --box (default for the lattice); "
                   "snapshot = the walls of the HDF5 init snapshot")
    p.add_argument("--box", metavar="XL,XR,YB,YT",
                   help="wall-disk centre lines x_left,x_right,y_bottom,y_top [d_ave]; with "
                   "a negative first value write --box=-0.5,20.5,-0.5,20.5")
    p.add_argument("--allow-overlap", action="store_true",
                   help="accept initial overlaps up to 40%% of the smaller diameter")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.add_argument("--flush-seconds", type=float, default=defaults.FLUSH_SECONDS, metavar="S",
                   help="least time between rewrites of the output file; a crash loses at "
                   f"most this much (default {defaults.FLUSH_SECONDS:g}; 0 = write every "
                   "snapshot at once)")
    p.add_argument("--threads", type=int, default=defaults.THREADS, metavar="K",
                   help="threads for the engine (same results for any K; used from N = 8000 "
                   "disks on, and only faster with a free core per thread, see "
                   f"docs/simulate.md; default {defaults.THREADS})")
    add_field_flags(p.add_argument_group("parameters (see docs/simulate.md)"), FIELD_HELP)


add_parser = command("simulate", _declare, help=HELP, description=DESCRIPTION)


def add_field_flags(group, fields: dict[str, str]) -> None:
    """Declare one ``--name`` flag (default None: not given) per SimulationConfig field in
    ``fields`` (name -> help): choices for string fields, int or float for the others."""
    for name, text in fields.items():
        flag = "--" + name.replace("_", "-")
        if name in _CHOICE_FIELDS:
            group.add_argument(flag, dest=name, choices=_CHOICE_FIELDS[name], default=None,
                               help=text)
            continue
        group.add_argument(
            flag, dest=name, type=int if name in _INT_FIELDS else float,
            default=None, metavar="K" if name in _INT_FIELDS else "X", help=text,
        )


def parse_box(text: str) -> list[float]:
    """``"x_left,x_right,y_bottom,y_top"`` -> 4 floats, or InputError."""
    from ..errors import InputError

    parts = [s.strip() for s in text.split(",")]
    try:
        values = [float(s) for s in parts]
    except ValueError:
        values = []
    if len(values) != 4:
        raise InputError(
            f"--box {text!r} is malformed; give four numbers x_left,x_right,y_bottom,y_top "
            "(e.g. --box=-0.5,20.5,-0.5,20.5)"
        )
    return values


def overrides_from_args(args: argparse.Namespace) -> dict:
    """The parameter flags that were given, as SimulationConfig fields."""
    return {name: getattr(args, name) for name in FIELD_HELP if getattr(args, name) is not None}


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo simulate``."""
    from ..errors import InputError
    from ..simulate.config import build_config
    from ..simulate.run import resume_run, simulate

    overrides = overrides_from_args(args)
    progress = False if args.quiet else None
    if args.resume:
        extra = [f"--{k.replace('_', '-')}" for k in overrides]
        for flag, value in (("--out", args.out), ("--preset", args.preset),
                            ("--config", args.config), ("--init", args.init),
                            ("--walls", args.walls), ("--box", args.box)):
            if value is not None:
                extra.append(flag)
        extra += [flag for flag, on in (("--allow-overlap", args.allow_overlap),
                                        ("--overwrite", args.overwrite)) if on]
        if extra:
            raise InputError(
                f"--resume continues with the parameters stored in {args.resume!r}; drop "
                + ", ".join(extra)
            )
        summary = resume_run(args.resume, progress=progress, flush_seconds=args.flush_seconds,
                             threads=args.threads)
    else:
        if not args.out:
            raise InputError("give the output file with --out FILE.h5 (or --resume FILE.h5)")
        if args.init and "n" in overrides:
            raise InputError("--n does not apply with --init: the number of disks comes from "
                             f"{args.init!r}; drop --n")
        config = build_config(preset=args.preset, toml=args.config, overrides=overrides)
        box = parse_box(args.box) if args.box is not None else None
        summary = simulate(
            config, args.out, init=args.init, walls=args.walls, box=box,
            allow_overlap=args.allow_overlap, overwrite=args.overwrite, progress=progress,
            flush_seconds=args.flush_seconds, threads=args.threads,
        )
    if summary.status == "interrupted":
        print(
            f"Interrupted by {summary.signal} at step {summary.step:,} of {summary.end_step:,} "
            f"({summary.snapshots} snapshots written); checkpoint saved. Continue with: "
            f"forcetopo simulate --resume {summary.path}",
            file=sys.stderr,
        )
        return 143 if summary.signal == "SIGTERM" else 130
    print(describe_run(summary.path))
    return 0


def describe_run(path: str | Path) -> str:
    """A short summary of a run file: N, snapshots, rho range, steps, status."""
    from ..io.hdf5 import read_run_attrs, snapshot_table

    config, attrs = read_run_attrs(path)
    table = snapshot_table(path)
    rhos = [float(row["rho"]) for row in table]
    last_step = int(table[-1]["step"]) if table else 0
    text = (f"{path}: {attrs.get('status', '?')} run of N={config['n']} disks "
            f"(preset {config.get('preset') or 'none'}), {len(rhos)} snapshot"
            + ("" if len(rhos) == 1 else "s"))
    if rhos and all(r == r for r in rhos):
        text += f" at rho {min(rhos):.4f}..{max(rhos):.4f}"
    text += f", {last_step:,} steps of dt={config['dt']:g}"
    if "imported" not in config:  # files written before wall_rows existed: rigid rows
        text += f", {config.get('wall_rows', 'rigid')} wall rows"
    worst = float(attrs.get("max_wall_overlap", 0.0))
    if worst > 0.0:
        text += f"; largest bulk-wall overlap {100 * worst:.0f}% of a diameter"
        if worst > 0.4:
            text += " (corner crush of rigid rows: --wall-rows affine avoids it)"
    return text
