"""The one error type of the experiments package."""


class ExperimentError(Exception):
    """A user error (bad parameter, value, file) or an unreachable executor; the message says
    which item is at fault."""
