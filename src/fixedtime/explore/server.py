"""The Bokeh server that hosts the explorer page (bound to 127.0.0.1 by default)."""

from __future__ import annotations


def _bokeh():
    try:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server
    except ImportError as exc:
        raise ImportError("fixedtime explore needs Bokeh: pip install 'fixedtime[explore]'") from exc
    return Application, FunctionHandler, Server


def make_server(port: int = 5006, host: str = "127.0.0.1", base=None):
    """A started-but-not-running Bokeh server for the explorer at ``http://host:port/``;
    ``base``: the page's first configuration (default: the paper's arm)."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer in 0..65535, got {port!r}")
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be an address such as 127.0.0.1, got {host!r}")
    Application, FunctionHandler, Server = _bokeh()
    from functools import partial

    from .app import make_document

    origins = [f"{host}:{port}", f"localhost:{port}", f"127.0.0.1:{port}"]
    # resources="server": BokehJS and its CSS come from this server's /static (the installed package), no CDN
    try:
        return Server({"/": Application(FunctionHandler(partial(make_document, base=base)))}, port=port,
                      address=host, allow_websocket_origin=origins, num_procs=1)
    except OSError as exc:  # an unknown host name, a port in use or reserved: say which, in one line
        why = exc.strerror or str(exc)
        hint = "; give another --port (0 picks a free one)" if exc.errno in (13, 98) else \
            "; --host takes an address of this machine, e.g. 127.0.0.1"
        raise ValueError(f"cannot listen on host {host!r}, port {port}: {why}{hint}") from None


def warm_up(base=None):
    """Compile (or load from the cache) the closed loop before the first page asks for it."""
    from .config import ExploreConfig, run_config

    run_config((base or ExploreConfig()).with_(t_final=0.01))


def serve(port: int = 5006, host: str = "127.0.0.1", open_browser: bool = True, ready=None, base=None):
    warm_up(base)
    server = make_server(port, host, base)
    server.start()
    url = f"http://{host}:{server.port}/"
    print(f"fixedtime explore: serving {url} (Ctrl+C to stop)", flush=True)
    if ready is not None:
        ready(url)
    if open_browser:
        server.io_loop.add_callback(server.show, "/")
    try:
        server.io_loop.start()
    finally:
        # Ctrl-C and SIGTERM end it as they end every command: the command line says
        # "interrupted" (exit code 130) or "terminated" (143)
        server.stop()
    return 0
