"""scararepro: reproduce the GRNN-SMC SCARA experiments from YAML configs.

The package is layered: ``config`` (schema) -> core (``model``, ``trajectories``,
``saturation``, ``controllers``, ``sim``, ``metrics``; pure numerics, no I/O) ->
``runner`` / ``storage`` (files) -> ``report``. Nothing is computed at import.
"""

__version__ = "0.1.0"
