"""The version of imuchar, for the documents it writes (the front door re-exports it)."""

__version__ = "0.1.0.dev0"
