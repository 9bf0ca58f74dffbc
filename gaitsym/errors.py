"""The one error family of gaitsym.

Every error a user is expected to handle derives from :class:`GaitsymError`. Messages say
what is wrong, where (file, field, frame), what was expected and found, and what to do.
The CLI prints them as one line and maps the class to an exit code.
"""


class GaitsymError(Exception):
    """Base class of every error gaitsym raises on purpose."""

    exit_code = 2


class ConfigError(GaitsymError, ValueError):
    """An invalid configuration value (names the field, the value and the valid range)."""


class InputError(GaitsymError):
    """An input file or value that cannot be used (unusable input: exit code 2)."""


class DamagedFileError(GaitsymError):
    """A damaged file whose intact part could still be used (exit code 3)."""

    exit_code = 3
