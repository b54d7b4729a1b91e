"""The CLI shell itself: entry points, version, error boundary."""

import subprocess
import sys

import forcetopo


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "forcetopo", *args], capture_output=True, text=True, timeout=300
    )


def test_version():
    out = _run("--version")
    assert out.returncode == 0
    assert forcetopo.__version__ in out.stdout


def test_no_command_is_usage_error():
    out = _run()
    assert out.returncode == 2


def test_unknown_option_is_usage_error_without_traceback():
    out = _run("--no-such-option")
    assert out.returncode == 2
    assert "Traceback" not in out.stderr


def test_import_does_not_load_matplotlib_or_dask():
    code = "import sys, forcetopo; print('matplotlib' in sys.modules, 'dask' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.split() == ["False", "False"]


def test_every_public_name_resolves():
    for name in forcetopo.__all__:
        assert getattr(forcetopo, name) is not None, name
    import importlib

    homology = importlib.import_module("forcetopo.homology")
    simulate = importlib.import_module("forcetopo.simulate")
    assert forcetopo.betti_curve is homology.betti_curve
    assert forcetopo.resume_run is simulate.resume_run
