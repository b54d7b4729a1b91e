"""Run parameters of a compression simulation: one dataclass, named presets, TOML files.

Precedence when a configuration is assembled by :func:`build_config`: the defaults of
:class:`SimulationConfig` (the paper's poly-kinetic system at N = 2000), then a named preset,
then a TOML file, then explicit overrides (command-line flags). Units are those of
``docs/model.md``: lengths in ``d_ave``, masses in average-disk masses, times in ``tau_c``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from ..defaults import SIMULATION as _DEFAULTS
from ..errors import InputError
from .model import KN_DEFAULT, damping_from_restitution

__all__ = [
    "SimulationConfig",
    "PRESETS",
    "KN_DEFAULT",
    "build_config",
    "load_toml",
    "min_collision_steps",
    "min_tangential_steps",
]


#: Fewest time steps a binary collision of the smallest disks may last.
MIN_STEPS_PER_COLLISION = 10

#: The paper's four systems. ``kt_over_kn`` sets ``kt`` from the final ``kn`` unless ``kt`` is
#: given explicitly.
PRESETS: dict[str, dict[str, float]] = {
    "poly-kinetic": {"rp": 0.2, "kt_over_kn": 0.0},
    "poly-static": {"rp": 0.2, "kt_over_kn": 0.8},
    "mono-static": {"rp": 0.0, "kt_over_kn": 0.8},
    "mono-kinetic": {"rp": 0.0, "kt_over_kn": 0.0},
}


@dataclass(frozen=True)
class SimulationConfig:
    """Parameters of one compression run (defaults: the paper's poly-kinetic system, from
    :data:`forcetopo.defaults.SIMULATION`).

    Attributes
    ----------
    n : int
        Number of bulk disks.
    rp : float
        Polydispersity: radii uniform in ``[r_ave (1 - rp/2), r_ave (1 + rp/2)]``, ``r_ave = 1/2``;
        0 is monodisperse. Must lie in ``[0, 1)``.
    kn : float
        Normal spring constant [average-disk mass / tau_c**2]; default ``pi**2 / 2``.
    kt : float
        Tangential (Cundall-Strack) spring constant, same unit; 0 is the kinetic-only model,
        ``0.8 kn`` static friction.
    mu : float
        Coulomb friction coefficient.
    e_n : float
        Normal restitution coefficient of a binary collision of two average disks, in ``(0, 1]``.
    dt : float
        Time step [tau_c].
    vc : float
        Inward speed of every wall [d_ave / tau_c].
    rho0 : float
        Packing fraction of the initial square lattice (a lower one is used where the largest
        disks would overlap; the file records the actual start).
    rho_min, rho_max, rho_step : float
        Snapshot schedule: packing fractions ``rho_min, rho_min + rho_step, ..., rho_max``.
    exposure : int
        Number of steps the per-particle force is averaged over before each snapshot
        (450 steps = 9 tau_c, the paper's 1e-2 s camera exposure).
    seed : int
        Seed of the random radii and initial velocities.
    v_init : float
        Standard deviation of each initial velocity component [d_ave / tau_c]; the total
        momentum is removed.
    every_steps : int
        If positive, also take a snapshot every this many steps.
    steps : int
        Run length in steps; required where no packing-fraction target applies (open box or
        ``vc = 0``); with moving walls it stops the run early (0 = run to ``rho_max``).
    checkpoint_every : int
        Steps between checkpoints (a checkpoint is also written with every snapshot and on
        Ctrl-C / SIGTERM).
    check_every : int
        Steps between health checks (non-finite values, overlaps, runaway kinetic energy).
    wall_rows : {"affine", "rigid"}
        Wall model (``docs/model.md``, "Walls"). ``"affine"`` (default): each row of touching
        unit disks contracts with the perpendicular side of the box, keeping the corners
        self-similar, so that no corner pocket closes on a disk. ``"rigid"``: rows of touching
        disks that keep their spacing, reach past the corners and slide through each other
        there (the corner crush, and corner disks that carry most of the force below
        jamming); the model of runs written before the default changed, and of files whose
        ``config`` has no ``wall_rows`` (:data:`STORED_WALL_ROWS`).
    preset : str
        Name of the preset the configuration started from ("" if none); informational.
    """

    n: int = _DEFAULTS["n"]
    rp: float = _DEFAULTS["rp"]
    kn: float = _DEFAULTS["kn"]
    kt: float = _DEFAULTS["kt"]
    mu: float = _DEFAULTS["mu"]
    e_n: float = _DEFAULTS["e_n"]
    dt: float = _DEFAULTS["dt"]
    vc: float = _DEFAULTS["vc"]
    rho0: float = _DEFAULTS["rho0"]
    rho_min: float = _DEFAULTS["rho_min"]
    rho_max: float = _DEFAULTS["rho_max"]
    rho_step: float = _DEFAULTS["rho_step"]
    exposure: int = _DEFAULTS["exposure"]
    seed: int = _DEFAULTS["seed"]
    v_init: float = _DEFAULTS["v_init"]
    every_steps: int = _DEFAULTS["every_steps"]
    steps: int = _DEFAULTS["steps"]
    checkpoint_every: int = _DEFAULTS["checkpoint_every"]
    check_every: int = _DEFAULTS["check_every"]
    wall_rows: str = _DEFAULTS["wall_rows"]
    preset: str = _DEFAULTS["preset"]

    def __post_init__(self) -> None:
        _coerce_and_validate(self)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], *, source: str = "config") -> "SimulationConfig":
        """Build from a stored mapping (a run file's ``config``, a manifest), refusing unknown
        keys with a one-line :class:`InputError`.

        A missing field takes its default, except ``wall_rows``: a mapping without it was
        written before the field existed, with rigid rows (:data:`STORED_WALL_ROWS`).
        """
        _check_keys(values, source)
        values = dict(values)
        values.setdefault("wall_rows", STORED_WALL_ROWS)
        return cls(**values)

    def replace(self, **changes: Any) -> "SimulationConfig":
        """A copy with some fields changed (validated again)."""
        _check_keys(changes, "replace()")
        return dataclasses.replace(self, **changes)

    @property
    def gamma_n(self) -> float:
        """Normal damping rate from ``e_n`` for two average disks [1 / tau_c]."""
        return damping_from_restitution(self.e_n, self.kn)

    @property
    def collision_steps(self) -> float:
        """Duration of a binary collision of the two smallest disks, in time steps."""
        return min_collision_steps(self)


FIELD_NAMES = tuple(f.name for f in fields(SimulationConfig))
_INT_FIELDS = {"n", "exposure", "seed", "every_steps", "steps", "checkpoint_every", "check_every"}
_STR_FIELDS = {"preset", "wall_rows"}

#: Values of ``wall_rows`` (the same as ``forcetopo.simulate.engine.WALL_ROWS``).
WALL_ROWS = ("rigid", "affine")

#: Wall model of a stored configuration without ``wall_rows`` (run files and manifests
#: written before the field existed, all with rigid rows): :meth:`SimulationConfig.from_dict`
#: reads them as this, not as today's default.
STORED_WALL_ROWS = "rigid"


def _half_period_steps(stiffness: float, damping: float, dt: float) -> float:
    """Steps in half a period of ``x'' = -stiffness x - damping x'`` (inf if not oscillating)."""
    w2 = stiffness - (damping / 2.0) ** 2
    return math.pi / math.sqrt(w2) / dt if w2 > 0.0 else math.inf


def _smallest_pair(config: SimulationConfig) -> tuple[float, float]:
    """Reduced mass of two of the smallest disks (diameter ``1 - rp/2``, mass ``d**2``) and
    the damping rate ``gamma_n`` [1 / tau_c]; that pair has the fastest oscillations."""
    mbar = (1.0 - config.rp / 2.0) ** 2 / 2.0
    return mbar, damping_from_restitution(config.e_n, config.kn)


def min_collision_steps(config: SimulationConfig) -> float:
    """Steps taken by a head-on collision of the two smallest disks of ``config``.

    The damped linear oscillator lasts ``pi / sqrt(kn/mbar - (gamma_n/2)**2)``; the smallest
    disks (diameter ``1 - rp/2``, mass ``d**2``) have the smallest reduced mass and the shortest
    collision. ``gamma_n`` is a rate (the force is ``gamma_n mbar v_n``), the same for all pairs.
    """
    mbar, gamma_n = _smallest_pair(config)
    return _half_period_steps(config.kn / mbar, gamma_n, config.dt)


def min_tangential_steps(config: SimulationConfig) -> float:
    """Steps per half period of the tangential spring at a contact of the two smallest disks.

    A sticking contact is a spring ``kt`` acting on the tangential displacement of the contact
    point; with rotation (moment of inertia ``m r**2 / 2``, lever arm ``r``) each disk adds
    ``1/m + r**2/I = 3/m`` to the inverse effective mass, so the displacement obeys
    ``x'' = -(3 kt / mbar) x - 3 gamma_t x'`` with ``gamma_t = gamma_n / 2``. Its half period
    is ``pi / sqrt(3 kt / mbar - (3 gamma_t / 2)**2)``; infinite for ``kt = 0``.
    """
    if config.kt <= 0.0:
        return math.inf
    mbar, gamma_n = _smallest_pair(config)
    return _half_period_steps(3.0 * config.kt / mbar, 1.5 * gamma_n, config.dt)


def _check_keys(values: Mapping[str, Any], source: str) -> None:
    unknown = sorted(set(values) - set(FIELD_NAMES))
    if unknown:
        raise InputError(
            f"unknown parameter {unknown[0]!r} in {source}; known parameters: "
            + ", ".join(FIELD_NAMES)
        )


def _coerce_and_validate(cfg: SimulationConfig) -> None:
    for name in FIELD_NAMES:
        value = getattr(cfg, name)
        if name in _STR_FIELDS:
            if not isinstance(value, str):
                raise InputError(f"{name} must be a string, got {value!r}")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "an integer" if name in _INT_FIELDS else "a number"
            raise InputError(f"{name} must be {kind}, got {value!r}")
        if name in _INT_FIELDS:
            if isinstance(value, float):
                if not value.is_integer():
                    raise InputError(f"{name} must be an integer, got {value!r}")
                object.__setattr__(cfg, name, int(value))
        else:
            if not math.isfinite(value):
                raise InputError(f"{name} must be finite, got {value!r}")
            object.__setattr__(cfg, name, float(value))

    def bad(name: str, rule: str) -> InputError:
        return InputError(f"{name}={getattr(cfg, name)!r} is invalid: {rule}")

    if cfg.n < 1:
        raise bad("n", "the number of disks must be at least 1 (e.g. --n 2000)")
    if not 0.0 <= cfg.rp < 1.0:
        raise bad("rp", "polydispersity must lie in [0, 1) (0 = monodisperse, paper: 0.2)")
    if cfg.kn <= 0.0:
        raise bad("kn", f"the normal spring constant must be positive (default {KN_DEFAULT:.6g})")
    if cfg.kt < 0.0:
        raise bad("kt", "the tangential spring constant must be >= 0 (0 = kinetic friction)")
    if cfg.mu < 0.0:
        raise bad("mu", "the friction coefficient must be >= 0 (paper: 0.5)")
    if not 0.0 < cfg.e_n <= 1.0:
        raise bad("e_n", "the restitution coefficient must lie in (0, 1] (paper: 0.5)")
    if cfg.dt <= 0.0:
        raise bad("dt", "the time step must be positive (paper: 0.02 tau_c)")
    steps = min_collision_steps(cfg)
    if steps < MIN_STEPS_PER_COLLISION:
        d_min = 1.0 - cfg.rp / 2.0
        tc = steps * cfg.dt
        raise InputError(
            f"dt={cfg.dt!r} resolves a collision of the smallest disks (diameter {d_min:.3g}, "
            f"duration {tc:.4g} tau_c with kn={cfg.kn:.6g}) in only {steps:.3g} steps; use "
            f"dt <= {tc / MIN_STEPS_PER_COLLISION:.4g} or a smaller kn"
        )
    steps = min_tangential_steps(cfg)
    if steps < MIN_STEPS_PER_COLLISION:
        mbar, gamma_n = _smallest_pair(cfg)
        w = math.pi / (MIN_STEPS_PER_COLLISION * cfg.dt)
        kt_max = mbar * (w**2 + (0.75 * gamma_n) ** 2) / 3.0
        raise InputError(
            f"kt={cfg.kt:.6g} with dt={cfg.dt!r}: the tangential spring of the smallest disks "
            f"oscillates in only {steps:.3g} steps per half period (at least "
            f"{MIN_STEPS_PER_COLLISION} needed); use kt <= {kt_max:.4g} or "
            f"dt <= {cfg.dt * steps / MIN_STEPS_PER_COLLISION:.4g} (static friction: kt = 0.8 kn)"
        )
    if cfg.vc < 0.0:
        raise bad("vc", "the wall speed must be >= 0 (walls move inward; paper: 2.5e-5)")
    if not 0.0 < cfg.rho0 < math.pi / 4:
        raise bad("rho0", f"the lattice packing fraction must lie in (0, {math.pi / 4:.4f})")
    if cfg.rho_step <= 0.0:
        raise bad("rho_step", "the schedule step must be positive (default 0.005)")
    if not 0.0 < cfg.rho_min <= cfg.rho_max:
        raise bad("rho_min", f"need 0 < rho_min <= rho_max (rho_max={cfg.rho_max!r})")
    if cfg.rho_max >= 1.0:
        raise bad("rho_max", "the last packing fraction must be below 1 (paper: 0.90)")
    if cfg.exposure < 1:
        raise bad("exposure", "the force is averaged over at least 1 step (default 450)")
    if cfg.seed < 0:
        raise bad("seed", "the seed must be a non-negative integer")
    if cfg.v_init < 0.0:
        raise bad("v_init", "the initial velocity spread must be >= 0")
    for name in ("every_steps", "steps", "checkpoint_every"):
        if getattr(cfg, name) < 0:
            raise bad(name, "must be >= 0 (0 = off)")
    if cfg.check_every < 1:
        raise bad("check_every", "health checks need an interval of at least 1 step")
    if cfg.wall_rows not in WALL_ROWS:
        raise InputError(
            f"wall_rows={cfg.wall_rows!r} is invalid: choose affine (rows contract with the "
            "box, the default) or rigid (rows keep their spacing; docs/model.md)"
        )
    if cfg.preset and cfg.preset not in PRESETS:
        raise InputError(f"unknown preset {cfg.preset!r}; choose one of {', '.join(PRESETS)}")


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file of configuration fields (flat ``key = value``; ``preset`` allowed).

    Raises
    ------
    InputError
        If the file is missing, not valid TOML, nested, or has unknown keys.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"config file {str(path)!r} not found; check the path") from None
    except OSError as exc:
        raise InputError(f"cannot read config file {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    for key, value in data.items():
        if isinstance(value, dict):
            raise InputError(
                f"config file {str(path)!r}: table [{key}] not supported; write flat "
                "'name = value' lines"
            )
    _check_keys(data, f"config file {str(path)!r}")
    return data


def build_config(
    *,
    preset: str | None = None,
    toml: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> SimulationConfig:
    """Assemble a :class:`SimulationConfig`: defaults < preset < TOML file < overrides.

    A static-friction preset sets ``kt = 0.8 kn`` from the final ``kn`` unless ``kt`` is given
    explicitly in the file or the overrides. A ``preset`` key in the TOML file is used when no
    ``preset`` argument is given.

    Examples
    --------
    >>> cfg = build_config(preset="poly-static", overrides={"n": 100, "kn": 10.0})
    >>> cfg.rp, cfg.kt
    (0.2, 8.0)
    """
    file_values = load_toml(toml) if toml is not None else {}
    overrides = dict(overrides or {})
    _check_keys(overrides, "overrides")
    name = preset or overrides.get("preset") or file_values.get("preset") or ""
    values: dict[str, Any] = {}
    kt_ratio = None
    if name:
        if not isinstance(name, str) or name not in PRESETS:
            raise InputError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
        preset_values = dict(PRESETS[name])
        kt_ratio = preset_values.pop("kt_over_kn")
        values.update(preset_values)
        values["preset"] = name
    values.update({k: v for k, v in file_values.items() if k != "preset"})
    values.update({k: v for k, v in overrides.items() if k != "preset"})
    if kt_ratio is not None and "kt" not in file_values and "kt" not in overrides:
        kn = values.get("kn", KN_DEFAULT)
        if isinstance(kn, (int, float)) and not isinstance(kn, bool):
            values["kt"] = kt_ratio * float(kn)
    return SimulationConfig(**values)
