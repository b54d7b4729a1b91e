"""The Examples sections of forcetopo.measures run as written."""

import doctest
import importlib

import pytest

MODULES = ["contacts", "forces", "network", "percolation", "rdf", "transitions"]


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    module = importlib.import_module(f"forcetopo.measures.{name}")
    result = doctest.testmod(module, extraglobs={"np": importlib.import_module("numpy")})
    assert result.attempted > 0 and result.failed == 0
