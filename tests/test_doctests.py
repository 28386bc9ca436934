"""Run the Examples of every module's docstrings (numpydoc doctests), so they cannot rot."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import prts_verify

MODULES = sorted(m.name for m in pkgutil.walk_packages(prts_verify.__path__, "prts_verify.")
                 if not m.name.split(".")[-1].startswith("_"))


@pytest.mark.parametrize("name", MODULES)
def test_module_doctests(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} doctests failed in {name}"


def test_doctests_exist():
    attempted = sum(doctest.testmod(importlib.import_module(n)).attempted for n in MODULES)
    assert attempted >= 15, f"only {attempted} doctests found: the examples went missing"
