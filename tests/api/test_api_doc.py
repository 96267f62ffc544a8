"""docs/api.md's examples, run: the API's documentation is what the code does."""
from __future__ import annotations

import doctest

from conftest import ROOT


def test_the_api_documentation_examples_run():
    failed, tried = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False, report=True,
                                     optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert tried >= 20, f"docs/api.md: only {tried} examples found (the doctest blocks were not read)"
    assert failed == 0, f"docs/api.md: {failed} of {tried} examples failed (the report is above)"
