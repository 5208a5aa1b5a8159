"""Error types of leidensweep.

`ParameterError` is the one exception raised for bad user input (a parameter out of its
allowed range, an unknown model name, ...).  It always names the offending field and the
allowed range, so the CLI can print it as a single line and exit non-zero.
"""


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
