"""``fixedtime explore``: a local web page to move gains and see the closed loop rerun.

Needs the ``explore`` extra (``pip install 'fixedtime[explore]'``, Bokeh).
Bokeh's JavaScript and CSS are served by the local server from the installed
package, so the page works offline. The logic that the page drives
(configurations, the command line, the gains file) is in
:mod:`fixedtime.explore.config` and needs no web library.
"""

from .config import ExploreConfig, RobotSpec, build, gain_specs, gains_toml, run_config, to_command

__all__ = ["ExploreConfig", "RobotSpec", "build", "gain_specs", "gains_toml", "run_config", "to_command", "serve"]


def serve(port: int = 5006, host: str = "127.0.0.1", open_browser: bool = True, ready=None, base=None):
    """Start the explorer's server on ``host:port`` and block until interrupted. ``base``: the
    page's first :class:`ExploreConfig` (default: the paper's arm; ``ExploreConfig(robot=...)``
    for a robot page)."""
    from .server import serve as _serve

    return _serve(port=port, host=host, open_browser=open_browser, ready=ready, base=base)
