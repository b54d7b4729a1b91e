"""Shared pytest fixtures."""

import pytest


@pytest.fixture(scope="session")
def tiny_reproduction(tmp_path_factory):
    """Directory of a complete tiny reproduction (``tests/reproduction_cases.py``); read-only
    by convention: copy it before changing anything in it."""
    from reproduction_cases import build_tiny_reproduction

    return build_tiny_reproduction(tmp_path_factory.mktemp("tiny-reproduction"))
