"""The one exception type for user configuration errors (bad YAML, unknown keys, bad values).

Command-line entry points catch it and print ``str(err)`` on one line with exit code 2.
"""


class ConfigError(ValueError):
    """A user-facing configuration error; the message names the file, key and reason."""
