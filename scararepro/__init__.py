"""scararepro: reproduce the GRNN-SMC SCARA experiments from YAML configs.

The package is layered: ``config`` (schema) -> core (``model``, ``trajectories``,
``saturation``, ``controllers``, ``sim``, ``metrics``; pure numerics, no I/O) ->
``runner`` / ``storage`` (files) -> ``report``. Nothing is computed at import.
"""

try:
    from scararepro._version import __version__  # stamped by setuptools-scm at build time
except ImportError:  # a source tree that was never built or installed
    __version__ = "0+unknown"
