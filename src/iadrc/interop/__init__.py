"""Bridges to other control-systems libraries (optional extras).

* :mod:`iadrc.interop.control`: python-control (``pip install 'iadrc[control]'``).
* :mod:`iadrc.interop.rotorpy`: RotorPy (``pip install 'iadrc[rotorpy]'``).

Nothing here is imported by the core package; each module needs its extra.
"""

from __future__ import annotations

__all__: list[str] = []
