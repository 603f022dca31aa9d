"""The package version (a leaf: low layers read it without importing the package root)."""

__version__ = "0.3.1"
