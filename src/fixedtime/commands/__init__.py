"""One module per CLI command (see fixedtime.cli)."""


def input_path(text: str):
    """argparse type of a path the command reads, by the library's own rule
    (:func:`fixedtime._io.input_path`: an empty path would silently be the current folder)."""
    import argparse

    from .._io import input_path as checked

    try:
        return checked(text, "path")
    except ValueError as exc:  # argparse names the flag: keep the problem only
        raise argparse.ArgumentTypeError(f"{str(exc).split(': ', 1)[-1]} (give a file or folder)") from None
