"""Shared pytest fixtures."""

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def tiny_reproduction(tmp_path_factory):
    """Directory of a complete tiny reproduction (``tests/reproduction_cases.py``); read-only
    by convention: copy it before changing anything in it.

    ``FORCETOPO_TINY_REPRODUCTION=DIR`` uses an existing one (made by
    ``build_tiny_reproduction``) instead of building it, to save a minute while developing.
    """
    from reproduction_cases import build_tiny_reproduction

    given = os.environ.get("FORCETOPO_TINY_REPRODUCTION")
    if given and (Path(given) / "systems").is_dir():
        return Path(given)
    return build_tiny_reproduction(tmp_path_factory.mktemp("tiny-reproduction"))
