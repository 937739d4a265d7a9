"""The package's version (``longvil.__version__``), in a module of its own so that any module
can name it without importing the package's public API."""

__version__ = "0.1.0"
