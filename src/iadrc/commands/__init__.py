"""Sub-commands of the ``iadrc`` command line, one module each with ``register(subparsers)``."""
