"""SimulationConfig: the paper's defaults, presets, TOML files and validation."""

import math

import pytest

from forcetopo.errors import InputError
from forcetopo.simulate import model
from forcetopo.simulate.config import (
    PRESETS,
    SimulationConfig,
    build_config,
    load_toml,
    min_collision_steps,
    min_tangential_steps,
)


def test_defaults_are_the_papers():
    c = SimulationConfig()
    assert (c.n, c.rp, c.kt, c.mu, c.e_n, c.dt, c.vc, c.rho0, c.exposure) == (
        2000, 0.2, 0.0, 0.5, 0.5, 0.02, 2.5e-5, 0.60, 450)
    assert c.kn == pytest.approx(math.pi**2 / 2)
    assert (c.rho_min, c.rho_max, c.rho_step) == (0.62, 0.90, 0.005)
    # e_n = 0.5 gives gamma_n = 1.354 (model.md)
    assert c.gamma_n == pytest.approx(1.354, abs=5e-4)


@pytest.mark.parametrize(
    "name, rp, kt_ratio",
    [("poly-kinetic", 0.2, 0.0), ("poly-static", 0.2, 0.8), ("mono-static", 0.0, 0.8),
     ("mono-kinetic", 0.0, 0.0)],
)
def test_presets(name, rp, kt_ratio):
    c = build_config(preset=name)
    assert c.rp == rp and c.preset == name
    assert c.kt == pytest.approx(kt_ratio * model.KN_DEFAULT)
    assert set(PRESETS) == {"poly-kinetic", "poly-static", "mono-static", "mono-kinetic"}


def test_static_preset_kt_follows_kn_unless_given():
    assert build_config(preset="poly-static", overrides={"kn": 10.0}).kt == 8.0
    assert build_config(preset="poly-static", overrides={"kn": 10.0, "kt": 1.0}).kt == 1.0


def test_precedence_defaults_preset_toml_flags(tmp_path):
    toml = tmp_path / "run.toml"
    toml.write_text('preset = "mono-static"\nn = 300\nseed = 7\nvc = 1e-4\n')
    c = build_config(toml=toml, overrides={"seed": 9})
    assert (c.preset, c.rp, c.n, c.seed, c.vc) == ("mono-static", 0.0, 300, 9, 1e-4)
    assert c.kt == pytest.approx(0.8 * model.KN_DEFAULT)
    # an explicit preset argument beats the file's preset; the file's fields still apply
    c = build_config(preset="poly-kinetic", toml=toml)
    assert (c.rp, c.kt, c.n) == (0.2, 0.0, 300)


def test_to_dict_round_trip():
    c = build_config(preset="poly-static", overrides={"n": 123, "every_steps": 50})
    assert SimulationConfig.from_dict(c.to_dict()) == c


def test_integer_valued_floats_are_accepted_as_integers():
    c = SimulationConfig(n=100.0)
    assert c.n == 100 and isinstance(c.n, int)


def test_collision_steps_match_the_damped_oscillator_of_the_smallest_disks():
    c = SimulationConfig(rp=0.4, dt=0.01)
    d_min = 1 - 0.4 / 2
    tc = model.collision_time(c.kn, c.gamma_n, mbar=d_min**2 / 2)
    assert min_collision_steps(c) == pytest.approx(tc / 0.01, rel=1e-12)


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"n": -5}, r"n=-5 .*at least 1"),
        ({"n": 0}, r"n=0 .*at least 1"),
        ({"n": 2.5}, r"n must be an integer"),
        ({"n": "many"}, r"n must be an integer"),
        ({"rp": 1.0}, r"rp=1.0 .*\[0, 1\)"),
        ({"rp": -0.1}, r"rp=-0.1 .*\[0, 1\)"),
        ({"kn": 0.0}, r"kn=0.0 .*positive"),
        ({"kt": -1.0}, r"kt=-1.0"),
        ({"mu": -0.5}, r"mu=-0.5"),
        ({"e_n": 0.0}, r"e_n=0.0 .*\(0, 1\]"),
        ({"e_n": 1.5}, r"e_n=1.5"),
        ({"dt": 0.0}, r"dt=0.0 .*positive"),
        ({"dt": 0.1}, r"dt=0.1 resolves a collision .* in only 9.\d+ steps; use dt <= 0.09"),
        ({"kn": 500.0}, r"dt=0.02 resolves a collision .*kn=500.*smaller kn"),
        ({"vc": -1e-5}, r"vc=-1e-05"),
        ({"rho0": 0.8}, r"rho0=0.8 .*\(0, 0.785"),
        ({"rho_min": 0.95}, r"rho_min=0.95 .*rho_max"),
        ({"rho_max": 1.0, "rho_min": 0.62}, r"rho_max=1.0"),
        ({"rho_step": 0.0}, r"rho_step=0.0"),
        ({"exposure": 0}, r"exposure=0"),
        ({"seed": -1}, r"seed=-1"),
        ({"v_init": -1.0}, r"v_init=-1.0"),
        ({"steps": -10}, r"steps=-10 .*>= 0"),
        ({"every_steps": -1}, r"every_steps=-1"),
        ({"check_every": 0}, r"check_every=0"),
        ({"dt": math.nan}, r"dt must be finite"),
        ({"preset": "poly"}, r"unknown preset 'poly'; choose one of poly-kinetic"),
        ({"kt": 2000.0, "mu": 10.0}, r"kt=2000 with dt=0.02: the tangential spring .* only 1.29 "
         r"steps per half period .*use kt <= 33.4\d or dt <= 0.0025\d"),
    ],
)
def test_bad_values_give_one_line_errors(changes, match):
    with pytest.raises(InputError, match=match) as info:
        SimulationConfig(**changes)
    assert "\n" not in str(info.value)


def test_dt_at_exactly_ten_steps_per_collision_is_accepted():
    c = SimulationConfig(dt=0.02)
    limit = c.dt * min_collision_steps(c) / 10
    SimulationConfig(dt=limit * (1 - 1e-9))
    with pytest.raises(InputError, match="collision"):
        SimulationConfig(dt=limit * (1 + 1e-6))


def test_unknown_preset_and_keys():
    with pytest.raises(InputError, match=r"unknown preset 'granite'; choose one of"):
        build_config(preset="granite")
    with pytest.raises(InputError, match=r"unknown parameter 'nn' in overrides; known"):
        build_config(overrides={"nn": 3})
    with pytest.raises(InputError, match=r"unknown parameter 'x'"):
        SimulationConfig().replace(x=1)


def test_toml_errors(tmp_path):
    with pytest.raises(InputError, match=r"config file .*missing.toml' not found"):
        load_toml(tmp_path / "missing.toml")
    cases = [  # (file text, function, expected message)
        ("n = = 3\n", load_toml, r"bad.toml' is not valid TOML"),
        ("n = 3\nwall_speed = 1e-4\n", build_config,
         r"unknown parameter 'wall_speed' in config file"),
        ("[run]\nn = 3\n", load_toml, r"table \[run\] not supported"),
        ('n = "lots"\n', build_config, r"n must be an integer, got 'lots'"),
        ('preset = "sand"\n', build_config, r"unknown preset 'sand'"),
    ]
    for text, function, match in cases:
        path = tmp_path / "bad.toml"
        path.write_text(text)
        with pytest.raises(InputError, match=match):
            function(path) if function is load_toml else function(toml=path)


def test_tangential_limit_allows_static_friction_and_refuses_what_the_engine_cannot_resolve():
    c = SimulationConfig(kt=0.8 * model.KN_DEFAULT)
    assert 25 < min_tangential_steps(c) < 35  # ~30 steps: well resolved at the paper's dt
    assert min_tangential_steps(SimulationConfig(kt=0.0)) == math.inf
    SimulationConfig(kt=33.0)
    with pytest.raises(InputError, match=r"kt=34 with dt=0.02"):
        SimulationConfig(kt=34.0)


def test_tangential_half_period_matches_a_sticking_contact_in_the_engine():
    """Two disks sliding past each other while pressed lightly together (soft kn, no damping,
    mu large: the contact sticks): their spin oscillates with the half period of
    min_tangential_steps."""
    import numpy as np

    from forcetopo.simulate.engine import Engine

    kn, kt, dt = 0.05, 5.0, 0.002
    engine = Engine(np.array([[0.0, 0.0], [0.99, 0.0]]), np.array([0.5, 0.5]),
                    velocities=np.array([[0.0, 0.01], [0.0, -0.01]]), kn=kn, kt=kt, e_n=1.0,
                    mu=100.0, dt=dt)
    spin = []
    while True:
        engine.run(1)
        if engine.contacts()[0].shape[0] == 0:
            break
        spin.append(engine.angular_velocities[0])
    spin = np.array(spin) - np.mean(spin)
    crossings = np.flatnonzero(np.sign(spin[1:]) != np.sign(spin[:-1]))
    assert len(crossings) >= 6  # several oscillations during the contact
    half = np.median(np.diff(crossings)) * dt
    c = SimulationConfig(rp=0.0, kn=kn, kt=kt, e_n=1.0, dt=dt)
    assert half == pytest.approx(min_tangential_steps(c) * dt, rel=0.03)
