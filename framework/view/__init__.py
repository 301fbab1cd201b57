"""``reparto view``: a web page that shows a mission's tree and robot in sync.

The page (``static/``) reads a *source* through a small JSON API and a
WebSocket (:mod:`.server`); a source is a written log read through its MCAP
index (:mod:`.logsource`) or a running mission (:mod:`.live`, kept from
the log's selection of each tick, in the log writer's process:
:mod:`.served`). Both speak the log's tick model (:mod:`.model`).
docs/viewer.md describes the page. Importing this package is cheap; the server's web
library is imported only when a server starts.
"""

DEFAULT_PORT = 8740
"""The viewer's port unless ``--port`` says otherwise."""
DEFAULT_HOST = "127.0.0.1"
"""Loopback only, unless ``--host`` says otherwise (which exposes the log)."""
