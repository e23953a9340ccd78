"""Exception types raised by iadrc.

Every configuration error names the offending field, the value given and
what is allowed, so a user can fix the input without reading the code.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

__all__ = ["ConfigError", "MissingExtraError", "VehicleMismatchWarning", "config_error",
           "in_file", "missing_extra"]


class ConfigError(ValueError):
    """A configuration value (parameter, preset, scenario, schedule) is invalid."""


class VehicleMismatchWarning(UserWarning):
    """A preset's gains, made for one vehicle, are flown on another.

    The gains of a preset are absolute numbers for the airframe they were
    designed or tuned for (``[meta] vehicle``); on another one they may ring,
    limit-cycle or crash. The command line prints it as one line.
    """


class MissingExtraError(ConfigError, ImportError):
    """An optional dependency (an extra of the package) is not installed.

    Both a :class:`ConfigError` (the CLI prints it as one line, exit 2) and an
    :class:`ImportError` (``except ImportError`` sees it).
    """


def missing_extra(feature: str, module: str, extra: str) -> MissingExtraError:
    """Build a :class:`MissingExtraError` naming the extra to install.

    Parameters
    ----------
    feature : str
        What needs the module, e.g. ``"iadrc.interop.control"``.
    module : str
        The missing import, e.g. ``"control"`` (python-control).
    extra : str
        The package extra that provides it, e.g. ``"control"``.

    Returns
    -------
    MissingExtraError
    """
    return MissingExtraError(f"{feature} needs the {module!r} package, which is not installed: "
                             f"pip install 'iadrc[{extra}]'")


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


@contextlib.contextmanager
def in_file(path: str, name: str) -> Iterator[None]:
    """Prefix every ConfigError raised in the block with the file it is about.

    Parameters
    ----------
    path : str
        The file ("" when the data did not come from a file).
    name : str
        What to name instead when there is no file.
    """
    try:
        yield
    except ConfigError as exc:
        raise ConfigError(f"{Path(path).name if path else name}: {exc}") from None
