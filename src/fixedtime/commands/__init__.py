"""One module per CLI command (see fixedtime.cli)."""

from pathlib import Path as _Path


def input_path(text: str) -> _Path:
    """argparse type of a path the command reads: an empty string is refused (``Path("")``
    would silently become the current folder ``.``)."""
    if not str(text).strip():
        import argparse

        raise argparse.ArgumentTypeError("the path is empty (give a file or folder)")
    return _Path(text)
