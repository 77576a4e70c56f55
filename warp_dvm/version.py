"""The package's version, in a module of its own so that the store can record it without
importing the package's front (``warp_dvm/__init__.py`` imports the whole engine)."""

__version__ = "0.2.0"
