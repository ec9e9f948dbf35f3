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


def add_format_flag(p):
    """``--format pdf,png,svg``: the file formats of every figure the command writes."""
    p.add_argument("--format", type=str, default="png,pdf", metavar="LIST", dest="formats",
                   help="figure file formats, comma-separated, of png (300 dpi), pdf and svg")


def formats_from_args(args):
    """The checked ``--format`` list (a tuple), or ValueError naming the flag and the allowed formats."""
    from .._report import parse_formats

    try:
        return parse_formats(getattr(args, "formats", None))
    except ValueError as exc:
        raise ValueError(f"--format: {exc}") from None
