"""The one error type of the script language."""


class ScriptError(ValueError):
    """A problem in a walk script, located at a 1-based line and column.

    ``str(err)`` reads ``line 2, col 18: expected a number after 'during', found 'x'``.
    Errors that are not tied to one place (e.g. a plan that cannot be built) still point
    at the command that caused them.
    """

    def __init__(self, message: str, line: int, col: int):
        self.message = message
        self.line = int(line)
        self.col = int(col)
        super().__init__(f"line {self.line}, col {self.col}: {message}")
