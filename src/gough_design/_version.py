"""The package's version, in a module of its own: any module may import it without
importing the package's ``__init__`` (which imports most of them)."""

__version__ = "0.1.0"
