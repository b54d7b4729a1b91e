"""Shared pytest fixtures."""

import fcntl
import os
import shutil
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def tiny_reproduction(tmp_path_factory):
    """Directory of a complete tiny reproduction (``tests/reproduction_cases.py``); read-only
    by convention: copy it before changing anything in it.

    Built once per test run, also under pytest-xdist: the first worker builds it (under a file
    lock) and the others read the same directory. ``FORCETOPO_TINY_REPRODUCTION=DIR`` uses an existing one (made by
    ``build_tiny_reproduction``) instead of building it, to save a minute while developing.
    """
    from reproduction_cases import build_tiny_reproduction

    given = os.environ.get("FORCETOPO_TINY_REPRODUCTION")
    if given and (Path(given) / "systems").is_dir():
        return Path(given)
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the workers of one run share it: built once, by whoever is first
    target, done = base / "tiny-reproduction-shared", base / "tiny-reproduction-shared.done"
    with open(base / "tiny-reproduction-shared.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(target, ignore_errors=True)  # a build cut short
            target.mkdir()
            build_tiny_reproduction(target)
            done.touch()
    return target
