"""An example third-party longvil plug-in: one entry of every kind, declared by entry points
alone (``tests/plugins/dist.py`` installs it as pip would).  Each module is what its kind's
section of docs/extending.md describes."""
