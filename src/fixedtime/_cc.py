"""The system C compiler: finding it and compiling with it (the C export and the
controller laws compiled outside the package use these)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

#: the folder of the shipped C sources (the engine's headers among them)
C_DIR = Path(__file__).resolve().parent / "c"
#: flags for the builds of the C export (no fused multiply-add: the same roundings as Python)
BUILD_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")


def find_compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on PATH."""
    cc = os.environ.get("CC")
    if cc:
        return cc
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    raise FileNotFoundError("no C compiler found: install cc/gcc/clang or set CC")


def compile_c(sources, output, *, flags=BUILD_FLAGS, extra=(), cwd=None, cc=None):
    """Compile ``sources`` into ``output`` (libraries: pass '-shared' in extra);
    raises RuntimeError with the compiler's messages on failure."""
    for name, v in (("flags", flags), ("extra", extra)):
        if not isinstance(v, (list, tuple)) or not all(isinstance(f, str) for f in v):
            raise TypeError(f"{name} must be a sequence of compiler flags (strings), e.g. ('-O2',), got {v!r}")
    cmd = [cc or find_compiler(), *flags, *extra, "-o", str(output), *map(str, sources), "-lm"]
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"C compilation failed ({' '.join(cmd)}):\n{r.stdout}{r.stderr}")
    return r
