"""Exceptions that carry a message meant for the user.

The command line catches :class:`DrlthError` and prints its message without a
traceback; anything else is a bug and keeps its traceback.
"""


class DrlthError(Exception):
    """Base class of every error whose message is written for the user."""


class ConfigError(DrlthError, ValueError):
    """A configuration value or file is invalid (unknown key, wrong type, bad range)."""


class MapError(DrlthError, ValueError):
    """A map is unknown, missing, malformed or empty."""


class SpawnError(DrlthError, RuntimeError):
    """A scenario cannot be placed (a crowd that does not fit, no route of the asked length)."""


class CheckpointError(DrlthError, ValueError):
    """A checkpoint is missing, malformed, unsafe or holds non-finite values."""


class SensorDataError(DrlthError, ValueError):
    """Sensor data or an action is malformed (wrong shape, NaN, out of range)."""
