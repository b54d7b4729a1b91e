"""The run shared by the engine's reference writers (``make_engine_*.py``): a preset at
N = 64, vc = 5e-3, seed 5, run 3000 steps and 3000 more with the force averaged."""

from forcetopo.simulate import build_config
from forcetopo.simulate.run import make_engine, prepare_initial


def reference_run(preset, out, name, *, check=None, keep_state=False):
    """Run ``preset`` and store its positions, velocities, angular velocities and averaged
    force at the end under ``out[f"{name}/..."]``; with ``keep_state``, also the engine's state
    after the first 3000 steps (``{name}/state/...``). ``check(engine)`` is called on the new
    engine before it runs."""
    cfg = build_config(preset=preset, overrides={"n": 64, "vc": 5e-3, "seed": 5})
    st = prepare_initial(cfg)
    eng = make_engine(st.config, st.state)
    if check is not None:
        check(eng)
    eng.run(3000)
    if keep_state:
        for k, v in eng.get_state().items():
            out[f"{name}/state/{k}"] = v
    eng.run(3000, accumulate=True)
    out[f"{name}/positions"] = eng.positions
    out[f"{name}/velocities"] = eng.velocities
    out[f"{name}/angular_velocities"] = eng.angular_velocities
    out[f"{name}/averaged_force"] = eng.averaged_force()
    print(name, eng.packing_fraction(), eng.coordination())
