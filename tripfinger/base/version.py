"""The package version, recorded in every result folder and sweep."""
__version__ = "0.1.0"
