"""The CLI's error type and exit codes, shared by every command module."""

EXIT_FAIL, EXIT_USAGE, EXIT_TARGET = 1, 2, 3


class CliError(Exception):
    """A user-facing failure: the message names what was wrong; code is the exit status."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code
