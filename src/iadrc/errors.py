"""Exception types raised by iadrc.

Every configuration error names the offending field, the value given and
what is allowed, so a user can fix the input without reading the code.
"""

from __future__ import annotations

__all__ = ["ConfigError", "config_error"]


class ConfigError(ValueError):
    """A configuration value (parameter, preset, scenario, schedule) is invalid."""


def config_error(field: str, value: object, allowed: str) -> ConfigError:
    """Build a :class:`ConfigError` with the project's uniform message.

    Parameters
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"iadrc.phi.omega_o"``.
    value : object
        The value that was given.
    allowed : str
        Plain-language description of what is allowed.

    Returns
    -------
    ConfigError
        The error, ready to raise.
    """
    return ConfigError(f"{field} = {value!r} is invalid: {allowed}")
