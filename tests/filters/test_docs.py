"""Every Python block of docs/filters.md runs, in order, in one namespace (its asserts included)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "filters.md"


def _blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"), flags=re.S | re.M)


def test_doc_has_examples() -> None:
    blocks = _blocks()
    assert len(blocks) >= 5
    assert any("random walk" in b for b in blocks)  # the example that has nothing to do with cameras


def test_doc_examples_run() -> None:
    namespace: dict[str, object] = {}
    for i, block in enumerate(_blocks()):
        try:
            exec(compile(block, f"{DOC.name}[block {i}]", "exec"), namespace)  # noqa: S102
        except Exception as exc:  # name the failing block
            pytest.fail(f"docs/filters.md block {i} failed: {type(exc).__name__}: {exc}\n{block}")
