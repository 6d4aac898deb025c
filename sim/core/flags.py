"""Option values: string modes as Literal types checked in one call (a typo is an error naming
the flag), and "A:B" pairs."""

from __future__ import annotations

from typing import Any, get_args

from sim.core.errors import ConfigError


def options_text(literal: Any) -> str:
    """``Literal["a", "b", "c"]`` -> ``"a, b or c"``."""
    names = [str(x) for x in get_args(literal)]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def check_choice(flag: str, value: object, literal: Any, error: type[Exception]) -> None:
    """Raise ``error("FLAG: expected a, b or c, got VALUE")`` unless value is one of the
    Literal type's values."""
    if value not in get_args(literal):
        raise error(f"{flag}: expected {options_text(literal)}, got {value}")


def parse_pair(text: str, flag: str, cast=float, expected: str = "LO:HI (two numbers)"):
    """"A:B" -> (cast(A), cast(B)); ConfigError naming the flag otherwise."""
    try:
        lo, hi = (cast(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"{flag}: expected {expected}, got {text!r}") from None
    return lo, hi
