"""The one error family of gaitsym.

Every error a user is expected to handle derives from :class:`GaitsymError`. Messages say
what is wrong, where (file, field, frame), what was expected and found, and what to do, in
the library's words: a message about a parameter names it in ``option`` (the parameter's
name, e.g. ``"phase_source"``), and the command line adds the flag that sets it. The CLI
prints them as one line and maps the class to an exit code.
"""


class GaitsymError(Exception):
    """Base class of every error gaitsym raises on purpose.

    ``message``: the one-line text (what, where, what to do). ``option``: the name of the library parameter the error is about, if any (the command
    line shows the flag of the same name beside the message).
    """

    exit_code = 2

    def __init__(self, message: str = "", *, option: str | None = None) -> None:
        super().__init__(message)
        self.option = option


class ConfigError(GaitsymError, ValueError):
    """An invalid configuration value (names the field, the value and the valid range)."""


class InputError(GaitsymError):
    """An input file or value that cannot be used (unusable input: exit code 2)."""


class DamagedFileError(GaitsymError):
    """A damaged file whose intact part could still be used (exit code 3)."""

    exit_code = 3
