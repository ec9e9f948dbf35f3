"""What a process was started for, decided before the package imports anything heavy."""

from __future__ import annotations

import os
import sys


def version_only() -> bool:
    """Whether this process was started only to print the package's version (the command
    line ``fixedtime --version`` or ``python -m fixedtime --version``): the answer needs
    neither the compiled engine nor the numerical modules, so the package defers them to
    their first use."""
    argv = list(getattr(sys, "orig_argv", None) or [])
    if len(argv) < 2 or argv[-1] != "--version":
        return False
    if argv[-3:-1] == ["-m", "fixedtime"]:
        return True
    return os.path.basename(argv[-2]) == "fixedtime"
