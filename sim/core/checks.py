"""Shape checks at a public function's boundary (as kornia does), for numpy and torch arrays.

``check_shape(x, "points", (..., 3))`` raises ``ValueError("points: expected (..., 3), got
(5, 4)")``. A pattern is a tuple of sizes: an int must match, None matches any size, and a
leading ``...`` matches any number of leading (batch) axes.
"""

from __future__ import annotations

from typing import Any

Pattern = tuple[Any, ...]


def _text(pattern: Pattern) -> str:
    parts = ["..." if p is Ellipsis else "*" if p is None else str(p) for p in pattern]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def matches(shape: tuple[int, ...], pattern: Pattern) -> bool:
    """Whether ``shape`` fits ``pattern``."""
    if pattern and pattern[0] is Ellipsis:
        tail = pattern[1:]
        if len(shape) < len(tail):
            return False
        shape = shape[len(shape) - len(tail):]
        pattern = tail
    return len(shape) == len(pattern) and all(p is None or p == s
                                               for s, p in zip(shape, pattern))


def check_shape(x: Any, name: str, pattern: Pattern) -> None:
    """Raise ValueError naming ``name`` when ``x.shape`` does not fit ``pattern``."""
    shape = tuple(getattr(x, "shape", ()))
    if not matches(shape, tuple(pattern)):
        raise ValueError(f"{name}: expected {_text(tuple(pattern))}, got {_text(shape)}")
