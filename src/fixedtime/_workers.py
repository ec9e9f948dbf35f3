"""The one rule for worker processes: they die with their parent.

Every process pool of the package is a :class:`fixedtime.executors.ProcessPool`
(``open_executor("process")``). Its workers start with :func:`_die_with_parent`, which on Linux asks the kernel
to send them SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``) and
elsewhere watches the parent from a daemon thread; so a SIGKILL of the main
process leaves no worker behind (and the resource tracker, which waits on
them, then exits too). Leaving the ``with`` block through an exception
(Ctrl-C, or SIGTERM, which the command line turns into an exception)
cancels the pending work and terminates the workers instead of waiting.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

__all__ = ["install_sigterm_handler", "sigterm_deferred", "sigterm_allowed", "Terminated"]

PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int, threads=None, then=None, then_args=()):
    """Pool initializer: end this worker when the process ``parent_pid`` ends
    (then make ``threads`` the worker's batch thread count and run the caller's
    initializer ``then``)."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    # the parent may have died before prctl took effect: then we are already orphaned
    if os.getppid() != parent_pid:
        os._exit(1)
    if not armed:
        def watch():
            while True:
                if os.getppid() != parent_pid:
                    os._exit(1)
                time.sleep(0.5)

        threading.Thread(target=watch, name="fixedtime-parent-watch", daemon=True).start()
    # a worker ignores Ctrl-C: the parent decides, and terminates it
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if threads:
        from ._extension import set_threads

        set_threads(int(threads))
    if then is not None:
        then(*then_args)


def _terminate(ex):
    procs = list((getattr(ex, "_processes", None) or {}).values())
    # the queue that feeds the workers: its feeder thread may be blocked writing into a full
    # pipe that no terminated worker will read, and the pool's manager thread (which the
    # interpreter joins at exit) waits for that feeder; drop what it still holds instead
    queue = getattr(ex, "_call_queue", None)
    if queue is not None:
        with contextlib.suppress(Exception):
            queue.cancel_join_thread()
    with contextlib.suppress(Exception):
        ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
    # let the pool's manager thread see its workers gone and close its wake-up pipe now:
    # closed at interpreter exit instead, it races the exit hook that writes to that pipe
    # (which then prints a traceback with EBADF after the command has ended)
    manager = getattr(ex, "_executor_manager_thread", None)
    if manager is not None:
        with contextlib.suppress(Exception):
            manager.join(timeout=5)


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process receives SIGTERM, so that
    every ``with`` block (temporary files, worker pools) cleans up."""


#: how deep this thread is inside :func:`sigterm_deferred` blocks, and a SIGTERM that came meanwhile
_defer = {"depth": 0, "pending": None}


#: set once this process has been told to stop (SIGTERM): from then on what the libraries
#: underneath log about their own teardown (a cluster's cancelled tasks and closed
#: connections) is not the command's output (see fixedtime.executors)
STOPPING = threading.Event()


def install_sigterm_handler():
    """Turn SIGTERM into :class:`Terminated` (main thread only; returns the old handler).

    Inside a :func:`sigterm_deferred` block the signal is only noted and raised when
    the block ends (or at the next :func:`sigterm_allowed` inside it)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    _defer["pending"] = None
    if not getattr(sys.unraisablehook, "_fixedtime_terminated", False):
        sys.unraisablehook = _unraisable_hook(sys.unraisablehook)
    return signal.signal(signal.SIGTERM, _sigterm)


def _sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    STOPPING.set()
    if _defer["depth"] > 0:
        _defer["pending"] = signum
        return
    raise Terminated(f"terminated by signal {signum}")


def _unraisable_hook(previous):
    """``sys.unraisablehook`` that gives a SIGTERM back when Python swallowed its
    :class:`Terminated`: a signal handler runs wherever the main thread is, and where that
    is a finalizer or a weakref callback (matplotlib's, say, while a figure is written)
    Python prints "Exception ignored in ..." and goes on, so the command would finish as if
    never told to stop. The hook prints nothing for it, puts the handler back and delivers
    the signal to the main thread again a moment later, from another thread (delivered
    here, it could land inside this hook); another swallowed delivery repeats this. Every
    other unraisable exception goes to ``previous``."""

    def hook(unraisable):
        if not isinstance(unraisable.exc_value, Terminated):
            previous(unraisable)
            return
        import _thread

        signal.signal(signal.SIGTERM, _sigterm)
        threading.Timer(0.01, _thread.interrupt_main, (signal.SIGTERM,)).start()

    hook._fixedtime_terminated = True
    return hook


def _raise_pending():
    signum = _defer["pending"]
    if signum is not None:
        _defer["pending"] = None
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Terminated(f"terminated by signal {signum}")


def _on_sigint(signum, frame):
    """Ctrl-C inside a :func:`sigterm_deferred` block: noted like SIGTERM (a second one
    interrupts at once)."""
    if _defer["depth"] > 0 and _defer["pending"] is None:
        _defer["pending"] = signum
        return
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_deferred():
    """Hold SIGTERM and Ctrl-C back while third-party code that cannot be interrupted
    at any byte runs (Optuna's bookkeeping of a trial in its database, say): the signal
    is raised (:class:`Terminated`, KeyboardInterrupt) when the block ends, or inside it
    where the caller says it is safe (:func:`sigterm_allowed`). Main thread only;
    elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old_int = None
    if _defer["depth"] == 0 and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        old_int = signal.signal(signal.SIGINT, _on_sigint)
    _defer["depth"] += 1
    try:
        yield
    finally:
        _defer["depth"] -= 1
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
    if _defer["depth"] == 0:
        _raise_pending()


@contextlib.contextmanager
def sigterm_allowed():
    """Inside a :func:`sigterm_deferred` block: let SIGTERM raise at once here (a
    pending one raises on entry), e.g. in an Optuna objective, whose exception
    Optuna records as a failed trial."""
    if threading.current_thread() is not threading.main_thread() or _defer["depth"] == 0:
        yield
        return
    depth, _defer["depth"] = _defer["depth"], 0
    try:
        _raise_pending()
        yield
    finally:
        _defer["depth"] = depth
