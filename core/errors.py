"""Errors that carry a message meant for the user (file, line, cell), never a traceback."""


class MeshError(ValueError):
    """A mesh file or array is unusable; the message names the file and the problem."""

    def __init__(self, message: str, path: str = "", line: int | None = None):
        self.path = str(path)
        self.line = line
        # one line always: a newline in a file name would split the message
        where = self.path.replace("\n", "\\n").replace("\r", "\\r")
        if line is not None:
            where = f"{where}:{line}" if where else f"line {line}"
        super().__init__(f"{where}: {message}" if where else message)
