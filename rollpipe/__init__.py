from rollpipe._version import __version__

__all__ = ["__version__"]
