"""The teaching console's web server: the static page, and a WebSocket per open tab.

The first tab to connect teaches; any other tab gets a read-only view and says so.
Every teacher message is answered: ``ack`` once its event is committed, or ``error``
with a one-line reason (nothing is stored then). After each change every tab gets the
new ``view``. In the timed pace the server itself gives the null signals when a window
closes, as Algorithm 1 allows.
"""

from __future__ import annotations

import asyncio
import json
import time
from importlib import resources
from typing import Any

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from svfb.session import Phase
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.store import StoreError

MAX_MESSAGE_CHARS = 4096
READ_ONLY = "This session is being taught in another tab: this tab is a read-only view."
COMMANDS = ("place", "guide", "act", "feedback", "pace", "digest", "view")


class TeachingConsole:
    """The live session shared by the tabs, and whose turn it is."""

    def __init__(self, live: LiveSession) -> None:
        self.live = live
        self.teacher: WebSocket | None = None
        self.sockets: set[WebSocket] = set()
        self.lock = asyncio.Lock()
        self.timer: asyncio.Task | None = None
        self.deadline: float | None = None
        self.broken: str | None = None  # set when the store failed: the page must restart

    # --- commands ----------------------------------------------------------------------

    def apply(self, message: dict[str, Any]) -> dict[str, Any] | None:
        """Carry out one teacher command; returns the reply's extra fields, or None."""
        kind = message["type"]
        live = self.live
        if kind == "place":
            event = live.place_object(message.get("object"))
        elif kind == "guide":
            if "gesture" not in message:
                raise CommandError("a guide message needs a 'gesture'")
            event = live.act(message["gesture"])
        elif kind == "act":
            event = live.act(None)
        elif kind == "feedback":
            if "value" not in message:
                raise CommandError("a feedback message needs a 'value': 1, -1 or null")
            event = live.give_feedback(message["value"])
        elif kind == "pace":
            event = live.set_pace(
                message.get("pace"),
                message.get("guidance_window", live.guidance_window),
                message.get("feedback_window", live.feedback_window),
            )
        else:
            return None
        return {"seq": event.seq, "kind": event.kind}

    async def handle(self, socket: WebSocket, text: str) -> None:
        try:
            message = _parse(text)
        except CommandError as error:
            await self.send(socket, {"type": "error", "message": str(error)})
            return
        reply_id = message.get("id")
        kind = message["type"]
        if kind == "digest":
            await self.send(
                socket,
                {
                    "type": "digest",
                    "id": reply_id,
                    "digest": self.live.digest(),
                    "steps": len(self.live.steps),
                },
            )
            return
        if kind == "view":
            await self.send(socket, self.view())
            return
        if socket is not self.teacher:
            await self.send(socket, {"type": "error", "id": reply_id, "message": READ_ONLY})
            return
        if self.broken:
            await self.send(socket, {"type": "error", "id": reply_id, "message": self.broken})
            return
        async with self.lock:
            try:
                done = self.apply(message)
            except CommandError as error:
                await self.send(socket, {"type": "error", "id": reply_id, "message": str(error)})
                return
            except StoreError as error:
                self.broken = (
                    f"The session could not be saved ({error}); restart svfb teach to resume it."
                )
                await self.send(socket, {"type": "error", "id": reply_id, "message": self.broken})
                return
            await self.send(socket, {"type": "ack", "id": reply_id, **(done or {})})
            self.schedule()
        await self.broadcast()

    # --- the timed pace ---------------------------------------------------------------

    def schedule(self) -> None:
        """(Re)start the window the robot now waits in, if the pace is timed."""
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None
        self.deadline = None
        live = self.live
        if live.pace != "timed" or self.teacher is None or self.broken:
            return
        if live.phase is Phase.GUIDANCE:
            wait, message = live.guidance_window, {"type": "act"}
        elif live.phase is Phase.FEEDBACK:
            wait, message = live.feedback_window, {"type": "feedback", "value": None}
        else:
            return
        self.deadline = time.time() + wait
        self.timer = asyncio.get_running_loop().create_task(self._window_closes(wait, message))

    async def _window_closes(self, wait: float, message: dict[str, Any]) -> None:
        await asyncio.sleep(wait)
        async with self.lock:
            self.timer = None
            try:
                self.apply(message)  # a null signal
            except (CommandError, StoreError):
                return
            self.schedule()
        await self.broadcast()

    # --- sending ----------------------------------------------------------------------

    def view(self) -> dict[str, Any]:
        view = self.live.view()
        view["deadline_in"] = (
            None if self.deadline is None else max(0.0, self.deadline - time.time())
        )
        view["broken"] = self.broken
        return view

    async def send(self, socket: WebSocket, message: dict[str, Any]) -> None:
        try:
            await socket.send_text(json.dumps(message))
        except Exception:  # a tab that went away; its disconnect is handled by its own loop
            self.sockets.discard(socket)

    async def broadcast(self) -> None:
        view = self.view()
        for socket in list(self.sockets):
            await self.send(socket, view)

    async def connect(self, socket: WebSocket) -> None:
        await socket.accept()
        self.sockets.add(socket)
        role = "teacher" if self.teacher is None else "viewer"
        if role == "teacher":
            self.teacher = socket
        await self.send(
            socket,
            {
                "type": "welcome",
                "role": role,
                "session": self.live.session,
                "message": READ_ONLY if role == "viewer" else None,
            },
        )
        if role == "teacher":
            async with self.lock:
                self.schedule()
        await self.send(socket, self.view())

    async def disconnect(self, socket: WebSocket) -> None:
        self.sockets.discard(socket)
        if socket is self.teacher:
            self.teacher = None
            async with self.lock:
                self.schedule()  # no teacher: the timed pace stops


def _parse(text: str | None) -> dict[str, Any]:
    if text is None:
        raise CommandError("messages must be JSON text")
    if len(text) > MAX_MESSAGE_CHARS:
        raise CommandError(f"message too long ({len(text)} characters)")
    try:
        message = json.loads(text)
    except json.JSONDecodeError as error:
        raise CommandError(f"malformed message, not JSON: {error.msg}") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise CommandError("malformed message: expected an object with a 'type'")
    if message["type"] not in COMMANDS:
        raise CommandError(
            f"unknown message type {message['type']!r}; known: {', '.join(COMMANDS)}"
        )
    if "id" in message and not isinstance(message["id"], int | str):
        raise CommandError("a message 'id' must be a number or a string")
    return message


def create_app(live: LiveSession) -> FastAPI:
    """The console's app for one live session."""
    console = TeachingConsole(live)
    app = FastAPI(title="svfb teaching console", docs_url=None, redoc_url=None, openapi_url=None)
    static = resources.files("svfb.teach") / "static"
    app.state.console = console

    @app.get("/")
    async def index() -> FileResponse:
        return FileResponse(str(static / "index.html"), media_type="text/html")

    @app.get("/api/view")
    async def view() -> JSONResponse:
        return JSONResponse(console.view())

    app.mount("/static", StaticFiles(directory=str(static)), name="static")

    @app.websocket("/ws")
    async def socket(websocket: WebSocket) -> None:
        await console.connect(websocket)
        try:
            while True:
                frame = await websocket.receive()
                if frame["type"] == "websocket.disconnect":
                    break
                await console.handle(websocket, frame.get("text"))
        except WebSocketDisconnect:
            pass
        finally:
            await console.disconnect(websocket)

    return app
