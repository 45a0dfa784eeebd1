"""The one error type of the script language."""


class ScriptError(ValueError):
    """A problem in a walk script, located at a 1-based line and column.

    ``str(err)`` reads ``line 2, col 18: expected a number after 'during', found 'x'``.
    Errors that are not tied to one place (e.g. a plan that cannot be built) still point
    at the command that caused them. ``message`` is the text without the location.
    """

    def __init__(self, message: str, line: int, col: int):
        self.message = message
        self.line = int(line)
        self.col = int(col)
        super().__init__(f"line {self.line}, col {self.col}: {message}")

    @classmethod
    def at(cls, loc, message: str) -> "ScriptError":
        """An error at a source location ``loc`` (anything with ``.line`` and ``.col``,
        e.g. a ``script.Loc``); a missing loc (None) points at line 1, col 1."""
        if loc is None:
            return cls(message, 1, 1)
        return cls(message, loc.line, loc.col)

    def __reduce__(self):           # pickles (e.g. across processes) with its location
        return (type(self), (self.message, self.line, self.col))
