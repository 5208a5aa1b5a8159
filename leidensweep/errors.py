"""Error types of leidensweep.

`ParameterError` is the one exception raised for bad user input (a parameter out of its
allowed range, an unknown model name, ...).  It always names the offending field and the
allowed range, so the CLI can print it as a single line and exit non-zero.
"""


import math


class ParameterError(ValueError):
    """A user-supplied value is outside its allowed range.

    Attributes
    ----------
    field : str
        The parameter name as the user wrote it (e.g. ``"E"``, ``"nu"``, ``"lambda"``).
    allowed : str
        Human-readable allowed range (e.g. ``"> 0"``, ``"-1 < nu <= 0.5"``).
    value : object
        The rejected value.
    """

    def __init__(self, field: str, value, allowed: str, hint: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        msg = f"{field} = {value!r} is out of range: allowed {allowed}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


def within(v: float, low: float, high: float, low_open: bool = True, high_open: bool = True) -> bool:
    """v is finite and inside the range (each end open or closed): the one range rule of the
    scene's parameters."""
    above = v > low if low_open else v >= low
    below = v < high if high_open else v <= high
    return bool(math.isfinite(v) and above and below)


def named(table: dict, name, field: str, cls):
    """The object of a name in a registry's table (or the object itself, an instance of cls);
    an unknown name is refused as `field`, naming the allowed ones."""
    if isinstance(name, cls):
        return name
    try:
        return table[name]
    except (KeyError, TypeError):
        raise ParameterError(field, name, " | ".join(map(str, table))) from None
