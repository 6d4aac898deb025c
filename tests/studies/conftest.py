"""Every test of tests/studies/ is marked ``study``: the README's test command leaves them out
(the product's tests only), and ``.ci/run`` runs them after it (``pytest -m "study or slow"``)."""

from __future__ import annotations

from pathlib import Path

import pytest

HERE = Path(__file__).parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if HERE in item.path.parents:
            item.add_marker(pytest.mark.study)
