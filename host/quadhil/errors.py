"""The one kind of error a user's input causes: a file, a value or a name given to quadhil is
malformed or out of range, and the message says which and why. The CLI exits 2 with these (and
with its own CliError); any other exception is a bug in quadhil and is reported as one."""


class InputError(ValueError):
    """What the user gave is wrong; the message names it. A ValueError, so the callers that
    turn a bad value into their own message keep catching it."""
