"""The dashboard's web server: a Starlette application served by uvicorn on a thread of its own.

Routes (every one behind the token when there is one):

* ``/`` — the page (``static/index.html``), the same for the live view, the replay of a trace
  and the drawing of a controller: it asks ``/api/mode`` which one it is;
* ``/static/...`` — the page's script and style, from the package (no CDN: it works offline);
* ``/api/mode``, ``/api/replay``, ``/api/controller`` — JSON for the replay and controller views;
* ``/ws`` — the live view's WebSocket: the scene, then updates; commands from the page.

Binding: loopback (127.0.0.1) unless told otherwise; on any other address a random token is
made (``secrets.token_urlsafe``), printed in the URL, and required as ``?token=`` on every
request. Whatever is refused — an unknown route, a wrong or missing token, a malformed, unknown
or oversized WebSocket message — gets a clean answer (an HTTP status, or a WebSocket close code
with the reason) and a WARNING on the ``assured.web`` logger.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import secrets
import threading
from dataclasses import dataclass
from importlib import resources
from typing import Any

from assured.errors import InputError
from assured.logs import package_logger
from assured.web.hub import (
    CLOSE_POLICY,
    Client,
    DashboardConfig,
    LiveHub,
    Refused,
    parse_command,
)

__all__ = ["Dashboard", "build_app", "is_loopback", "missing_web_extra"]

_log = package_logger("assured.web")

_WEB_EXTRA = ("the dashboard needs the web extra: pip install 'assured[web]' "
              "(starlette, uvicorn, websockets)")


def missing_web_extra() -> str | None:
    """Why the dashboard cannot run here (the ``web`` extra is not installed), or None."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
        import websockets  # noqa: F401
    except ImportError:
        return _WEB_EXTRA
    return None


def is_loopback(host: str) -> bool:
    """True for an address only this machine can reach (127.0.0.0/8, ::1, ``localhost``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class _Views:
    mode: str
    replay: dict[str, Any] | None = None
    controller: dict[str, Any] | None = None


def _static(name: str) -> bytes:
    return resources.files("assured.web").joinpath("static", name).read_bytes()


_STATIC_TYPES = {".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8",
                 ".html": "text/html; charset=utf-8", ".svg": "image/svg+xml"}


def build_app(hub: LiveHub | None, views: _Views, token: str | None) -> Any:
    """The Starlette application (typed ``Any``: starlette is an optional dependency)."""
    from starlette.applications import Starlette
    from starlette.exceptions import HTTPException
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response
    from starlette.routing import Route, WebSocketRoute
    from starlette.types import ASGIApp, Receive, Scope, Send
    from starlette.websockets import WebSocket, WebSocketDisconnect

    settings = hub.settings if hub is not None else DashboardConfig()
    static_names = {p.name for p in resources.files("assured.web").joinpath("static").iterdir()}

    def allowed(scope: Scope) -> bool:
        if token is None:
            return True
        from urllib.parse import parse_qs

        given = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [""])[0]
        return hmac.compare_digest(given.encode(), token.encode())

    def peer(scope: Scope) -> str:
        client = scope.get("client")
        return f"{client[0]}:{client[1]}" if client else "?"

    class TokenGate:
        """Every request carries the token, or is refused (403, or WebSocket close 1008)."""

        def __init__(self, app: ASGIApp) -> None:
            self.app = app

        async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
            if scope["type"] in ("http", "websocket") and not allowed(scope):
                _log.warning("refused %s %s from %s: wrong or missing token", scope["type"],
                             scope.get("path"), peer(scope))
                if scope["type"] == "http":
                    await Response("a valid ?token= is required\n", status_code=403,
                                   media_type="text/plain")(scope, receive, send)
                else:
                    await receive()  # websocket.connect
                    await send({"type": "websocket.close", "code": CLOSE_POLICY,
                                "reason": "a valid ?token= is required"})
                return
            await self.app(scope, receive, send)

    page = _static("index.html").decode("utf-8").replace(
        "__QUERY__", f"?token={token}" if token else "")

    async def index(request: Request) -> Response:
        return Response(page, media_type=_STATIC_TYPES[".html"],
                        headers={"Cache-Control": "no-store"})

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in static_names:
            raise HTTPException(404, f"no static file {name}")
        suffix = name[name.rfind("."):]
        return Response(_static(name), media_type=_STATIC_TYPES.get(suffix, "text/plain"))

    async def mode(request: Request) -> Response:
        return JSONResponse({"mode": views.mode})

    async def replay(request: Request) -> Response:
        if views.replay is None:
            raise HTTPException(404, "this dashboard shows no trace")
        return JSONResponse(views.replay)

    async def controller(request: Request) -> Response:
        if views.controller is None:
            raise HTTPException(404, "this dashboard shows no controller")
        return JSONResponse(views.controller)

    async def live(websocket: WebSocket) -> None:
        who = peer(websocket.scope)
        if hub is None:
            _log.warning("refused WebSocket from %s: this dashboard has no live run", who)
            await websocket.close(CLOSE_POLICY, "this dashboard shows no live run")
            return
        await websocket.accept()

        async def close(code: int, reason: str) -> None:
            await websocket.close(code, reason)

        client = Client(websocket.send_text, close, name=who,
                        capacity=settings.client_queue, stall_s=settings.stall_s)
        hub.add(client)
        try:
            while client.dropped_because is None:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                text = message.get("text")
                data = text if text is not None else message.get("bytes") or b""
                try:
                    command = parse_command(data, max_bytes=settings.max_message_bytes,
                                            robots=hub.robots)
                except Refused as refused:
                    _log.warning("refused a WebSocket message from %s: %s", who, refused)
                    client.send_now(json.dumps({"type": "error", "detail": str(refused)}))
                    await asyncio.sleep(0)  # let the error go out before the close
                    client.stop()
                    await websocket.close(refused.code, str(refused)[:120])
                    break
                done = hub.command(command)
                client.send_now(json.dumps({"type": "ack", "command": command.command,
                                            "robots": done}))
        except WebSocketDisconnect:
            pass
        except RuntimeError:  # closed while receiving (a dropped client)
            pass
        finally:
            hub.remove(client)

    async def not_found(request: Request, error: Exception) -> Response:
        status = getattr(error, "status_code", 404)
        detail = getattr(error, "detail", "not found")
        _log.warning("refused %s %s from %s: %s (%s)", request.method, request.url.path,
                     peer(request.scope), status, detail)
        return JSONResponse({"error": detail}, status_code=status)

    routes = [
        Route("/", index),
        Route("/static/{name}", static),
        Route("/api/mode", mode),
        Route("/api/replay", replay),
        Route("/api/controller", controller),
        WebSocketRoute("/ws", live),
    ]
    app = Starlette(routes=routes, exception_handlers={HTTPException: not_found})
    return TokenGate(app)


class Dashboard:
    """The dashboard server: :meth:`start` binds and serves on a daemon thread, :meth:`close`
    stops it. ``url`` (with the token, when there is one) is what to open.

    Give ``hub`` for a live run, ``replay`` or ``controller`` (the JSON of
    :mod:`assured.web.replay` / :mod:`assured.web.lts_view`) for the other views.
    """

    def __init__(
        self, hub: LiveHub | None = None, *, settings: DashboardConfig | None = None,
        replay: dict[str, Any] | None = None, controller: dict[str, Any] | None = None,
    ) -> None:
        missing = missing_web_extra()
        if missing:
            raise InputError(missing)
        self.settings = settings or (hub.settings if hub is not None else DashboardConfig())
        self.hub = hub
        mode = "live" if hub is not None else "replay" if replay is not None else "controller"
        self.views = _Views(mode, replay, controller)
        host = self.settings.host
        if self.settings.token is not None:
            self.token: str | None = self.settings.token
        else:
            self.token = None if is_loopback(host) else secrets.token_urlsafe(16)
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self.port = self.settings.port

    @property
    def url(self) -> str:
        host = self.settings.host
        shown = f"[{host}]" if ":" in host else host
        query = f"/?token={self.token}" if self.token else "/"
        return f"http://{shown}:{self.port}{query}"

    def start(self, timeout_s: float = 10.0) -> str:
        """Bind and serve; the URL. An address in use or not ours is an :class:`InputError`."""
        import uvicorn

        app = build_app(self.hub, self.views, self.token)
        config = uvicorn.Config(
            app, host=self.settings.host, port=self.settings.port, log_level="warning",
            lifespan="off", ws_max_size=max(65536, 4 * self.settings.max_message_bytes),
            ws_ping_interval=None, access_log=False,
        )
        server = uvicorn.Server(config)
        self._server = server
        failure: list[BaseException] = []

        def serve() -> None:
            try:
                server.run()
            except BaseException as error:  # SystemExit when the port is taken
                failure.append(error)

        self._thread = threading.Thread(target=serve, name="dashboard server", daemon=True)
        self._thread.start()
        waited = 0.0
        while not server.started and self._thread.is_alive() and waited < timeout_s:
            self._thread.join(0.02)
            waited += 0.02
        if not server.started:
            self.close()
            raise InputError(
                f"the dashboard could not listen on {self.settings.host}:{self.settings.port} "
                "(is the port in use? choose another with --port)")
        sockets = [s for srv in server.servers for s in srv.sockets]
        if sockets:
            self.port = int(sockets[0].getsockname()[1])
        return self.url

    def close(self, timeout_s: float = 5.0) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout_s)
        if self.hub is not None:
            self.hub.close()

    def __enter__(self) -> Dashboard:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
