"""Bridges to other control-systems libraries (optional extras).

* :mod:`iadrc.interop.c`: the controller as a generated C99 library
  (:mod:`iadrc.interop.cgen` translates the kernels; needs only a C compiler).
* :mod:`iadrc.interop.control`: python-control (``pip install 'iadrc[control]'``).
* :mod:`iadrc.interop.rotorpy`: RotorPy (``pip install 'iadrc[rotorpy]'``).

Nothing here is imported by the core package; ``control`` and ``rotorpy`` need their
extras.
"""

from __future__ import annotations

__all__: list[str] = []
