"""The executor flags shared by the commands that run batches.

``add_executor_arguments(parser)`` adds ``--executor process|none|dask|ray``,
``--workers N``, ``--scheduler ADDRESS`` (Dask) and ``--address ADDRESS`` (Ray);
``executor_from_args(args)`` checks them and returns a context manager that
yields the executor (``None`` for ``none``) and shuts down what it started::

    with executor_from_args(args) as ex:
        cert = certify(args.out, settings=settings, executor=ex, threads=chunk_threads(args))
"""

from __future__ import annotations

from ..executors import EXECUTORS, open_executor
from ..executors import _reach as reach


#: the one default of ``--executor`` for every command that takes the flags
DEFAULT_EXECUTOR = "process"


def add_executor_arguments(parser):
    """Add the executor flags to ``parser`` (an argparse parser) in their own group: one
    declaration, the same flags and defaults for every command that runs batches."""
    import argparse

    g = parser.add_argument_group(
        "where the runs go",
        "process: a pool of --workers processes on this machine; none: in this process; dask: a Dask "
        "cluster (--scheduler tcp://HOST:8786, or without it a local cluster of --workers processes); "
        "ray: a Ray cluster (--address ray://HOST:10001, HOST:6379 or auto, or without it a local Ray "
        "instance of --workers CPUs)")
    g.add_argument("--executor", choices=EXECUTORS, default=DEFAULT_EXECUTOR, help="what runs the chunks")
    # SUPPRESS: no value unless given (a remote cluster refuses --workers), and no "(default: None)" in the help
    g.add_argument("--workers", type=int, default=argparse.SUPPRESS,
                   help="processes of a local pool or cluster (default: the CPU count; not with --scheduler "
                        "or --address, whose cluster has its own workers)")
    g.add_argument("--scheduler", default=argparse.SUPPRESS, metavar="ADDRESS",
                   help="Dask scheduler address, tcp://HOST:PORT (--executor dask)")
    g.add_argument("--address", default=argparse.SUPPRESS, metavar="ADDRESS",
                   help="Ray cluster address: ray://HOST:PORT (Ray client), HOST:PORT or auto (--executor ray)")
    return g


def executor_from_args(args):
    """Check the executor flags of ``args``; return ``open_executor(...)`` for them.

    Raises ValueError (the CLI turns it into exit code 2 and one line) for a
    --scheduler without dask, an --address without ray, or --workers below 1."""
    name = args.executor
    if name not in EXECUTORS:
        raise ValueError(f"--executor must be one of {'|'.join(EXECUTORS)}, got {name!r}")
    workers = getattr(args, "workers", None)
    from ..executors import MAX_WORKERS

    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be in 1..{MAX_WORKERS}, got {workers}")
    scheduler, address = getattr(args, "scheduler", None), getattr(args, "address", None)
    if scheduler is not None and name != "dask":
        raise ValueError(f"--scheduler is the Dask scheduler's address: use it with --executor dask, not {name}")
    if address is not None and name != "ray":
        raise ValueError(f"--address is the Ray cluster's address: use it with --executor ray, not {name}")
    if scheduler is not None and address is not None:  # pragma: no cover - excluded above
        raise ValueError("give --scheduler or --address, not both")
    if name in ("dask", "ray") and (scheduler or address) and workers is not None:
        flag = "--scheduler" if scheduler else "--address"
        raise ValueError(f"--workers sizes a local cluster; the cluster at {flag} has its own workers (drop --workers)")
    # a port that is not a number, or one where nothing listens: an error now, naming the flag
    if scheduler is not None:
        reach("dask", scheduler, flag="--scheduler")
    if address is not None:
        reach("ray", address, flag="--address")
    return open_executor(name, workers=workers, address=scheduler if name == "dask" else address)


def chunk_threads(args):
    """Batch threads per chunk: 1 when workers run the chunks side by side (their
    processes already use the cores), None (leave as is) in this process."""
    return None if args.executor == "none" else 1
