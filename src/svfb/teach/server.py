"""The teaching console's web server: the static page, and a WebSocket per open tab.

The first tab to connect teaches; any other tab gets a read-only view and says so, and
the longest-waiting viewer becomes the teacher when the teaching tab closes. Every
request passes :mod:`svfb.teach.access` first (Host, Origin, token). A console serves an
:class:`~svfb.teach.audience.Audience`: a participant's tabs are sent only what the study
shows them (never the learner's insides), and their console refuses the researcher's
messages (pace, new session, digest). Every teacher message is answered: ``ack`` once its event is committed, or ``error``
with a one-line reason (nothing is stored then). After each change every tab gets the
new ``view``. In the timed pace the server itself gives the null signals when a window
closes, as Algorithm 1 allows.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import secrets
import time
from importlib import resources
from typing import Any

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from svfb import strict_json
from svfb.errors import ConfigError
from svfb.session import Phase
from svfb.teach.access import TOKEN_COOKIE, AccessPolicy, GuardedApp
from svfb.teach.audience import NO_GUIDANCE, PARTICIPANT_REFUSED, Audience
from svfb.teach.live import CommandError, LiveSession
from svfb.teach.modes import handler_for, message_types
from svfb.teach.store import StoreError

MAX_MESSAGE_CHARS = 262_144  # a drawn stroke of up to 10,000 raw points fits in one message
READ_ONLY = "This session is being taught in another tab: this tab is a read-only view."
NOW_TEACHER = "The teaching tab closed: you teach now."
CONSOLE_COMMANDS = (
    "start",
    "place",
    "act",
    "feedback",
    "undo",
    "end",
    "new_session",
    "pace",
    "digest",
    "view",
)
"""Every session's messages; a signal mode adds its own (:func:`svfb.teach.modes.message_types`)."""


class TeachingConsole:
    """The live session shared by the tabs, and whose turn it is."""

    def __init__(self, live: LiveSession, audience: Audience | None = None) -> None:
        self.live = live
        self.audience = Audience() if audience is None else audience
        self.teacher: WebSocket | None = None
        self.sockets: list[WebSocket] = []  # in the order they connected
        self.lock = asyncio.Lock()
        self.timer: asyncio.Task | None = None
        self.deadline: float | None = None
        self.broken: str | None = None  # the last write failed; the next command reloads

    # --- commands ----------------------------------------------------------------------

    def apply(self, message: dict[str, Any]) -> dict[str, Any] | None:
        """Carry out one teacher command; returns the reply's extra fields, or None."""
        kind = message["type"]
        live = self.live
        if kind in ("start", "place"):
            # "place" is the sorting task's word for starting a trial at a named start.
            event = live.start_trial(message.get("start", message.get("object")))
        elif kind == "act":
            event = live.act(None)
        elif kind == "feedback":
            if "value" not in message:
                raise CommandError("a feedback message needs a 'value': 1, -1 or null")
            event = live.give_feedback(message["value"])
        elif kind == "undo":
            event = live.undo()
        elif kind == "end":
            event = live.end()
        elif kind == "new_session":
            return self.new_session(message)
        elif kind == "pace":
            event = live.set_pace(
                message.get("pace"),
                message.get("guidance_window", live.guidance_window),
                message.get("feedback_window", live.feedback_window),
            )
        elif kind not in CONSOLE_COMMANDS:  # the signal mode's own: a gesture, a stroke
            event = handler_for(live.settings, kind)(live, message)
        else:
            return None
        return {"seq": event.seq, "kind": event.kind}

    def new_session(self, message: dict[str, Any]) -> dict[str, Any]:
        """Start a fresh session on the same store, once the current one has ended."""
        if not self.live.closed:
            raise CommandError("end this session first: 'new session' follows the end")
        current = self.live.settings
        settings = dataclasses.replace(
            current,
            learner=message.get("learner", current.learner),
            condition=message.get("condition", current.condition),
            seed=secrets.randbelow(2**31),
        )
        try:
            live = type(self.live).start(self.live.store, settings)  # the same signal mode
        except ConfigError as error:
            raise CommandError(str(error)) from None
        self.live = live
        return {"seq": 0, "kind": "settings", "session": live.session}

    def reload(self) -> None:
        """Rebuild the live session from its stored events, after a write that failed.

        The failed signal changed the learner in memory before its event could be stored;
        replaying the log gives back exactly the session the disk holds, with nothing written.
        """
        live = self.live
        self.live = type(live)(live.store, live.session, live.store.events(live.session))
        self.broken = None

    async def handle(self, socket: WebSocket, text: str | None) -> None:
        try:
            message = _parse(text)
        except CommandError as error:
            await self.send(socket, {"type": "error", "message": str(error)})
            return
        reply_id = message.get("id")
        kind = message["type"]
        if self.audience.participant:
            refused = PARTICIPANT_REFUSED.get(kind)
            if kind not in CONSOLE_COMMANDS and not self.live.run.learner.uses_guidance:
                refused = NO_GUIDANCE  # a mode's message is guidance (a gesture, a stroke)
            if refused is not None:
                await self.send(socket, {"type": "error", "id": reply_id, "message": refused})
                return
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
        async with self.lock:
            try:
                if self.broken is not None:  # the last write failed: start again from the disk
                    self.reload()
                done = self.apply(message)
            except CommandError as error:
                await self.send(socket, {"type": "error", "id": reply_id, "message": str(error)})
                return
            except StoreError as error:  # the disk, not the teacher
                self.broken = (
                    f"The session could not be saved ({error}); nothing of that signal was stored:"
                    " once the disk has room, send it again."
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
        if live.pace != "timed" or self.teacher is None or self.broken or live.closed:
            return
        if live.phase is Phase.GUIDANCE:
            wait, window = live.guidance_window, "guidance"
        elif live.phase is Phase.FEEDBACK:
            wait, window = live.feedback_window, "feedback"
        else:
            return
        self.deadline = time.time() + wait
        self.timer = asyncio.get_running_loop().create_task(self._window_closes(wait, window))

    async def _window_closes(self, wait: float, window: str) -> None:
        await asyncio.sleep(wait)
        async with self.lock:
            self.timer = None
            try:  # a null signal, marked so that a late nod is told the window closed
                if window == "guidance":
                    self.live.act(None, window_closed=True)
                else:
                    self.live.give_feedback(None, window_closed=True)
            except (CommandError, StoreError):
                return
            self.schedule()
        await self.broadcast()

    # --- sending ----------------------------------------------------------------------

    def view(self) -> dict[str, Any]:
        """The view every tab is sent: all of it for the researcher, a participant's part else."""
        view = self.live.view()
        mode = self.live.settings.signal_mode()
        view["signals"] = {"mode": mode.name, "page": f"/static/{mode.page}"}
        view["deadline_in"] = (
            None if self.deadline is None else max(0.0, self.deadline - time.time())
        )
        view["broken"] = self.broken
        return self.audience.view(view)

    async def send(self, socket: WebSocket, message: dict[str, Any]) -> None:
        try:
            await socket.send_text(json.dumps(message))
        except Exception:  # a tab that went away; its disconnect is handled by its own loop
            if socket in self.sockets:
                self.sockets.remove(socket)

    async def broadcast(self) -> None:
        view = self.view()
        for socket in list(self.sockets):
            await self.send(socket, view)

    async def connect(self, socket: WebSocket) -> None:
        await socket.accept()
        self.sockets.append(socket)
        # A tab that taught before the connection dropped (a server restart) teaches
        # again, even if a viewer tab reconnected first; that viewer goes back to watching.
        reclaims = (
            socket.query_params.get("was") == "teacher"
            and self.teacher is not None
            and self.teacher.query_params.get("was") != "teacher"
        )
        role = "teacher" if self.teacher is None or reclaims else "viewer"
        if reclaims and self.teacher is not None:
            await self.send(
                self.teacher,
                {
                    "type": "welcome",
                    "role": "viewer",
                    "session": self.live.session,
                    "message": READ_ONLY,
                },
            )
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
        if socket in self.sockets:
            self.sockets.remove(socket)
        if socket is self.teacher:
            # The longest-waiting viewer teaches now; with none, the timed pace stops.
            self.teacher = self.sockets[0] if self.sockets else None
            if self.teacher is not None:
                await self.send(
                    self.teacher,
                    {
                        "type": "welcome",
                        "role": "teacher",
                        "session": self.live.session,
                        "message": NOW_TEACHER,
                    },
                )
            async with self.lock:
                self.schedule()
            if self.teacher is not None:
                await self.send(self.teacher, self.view())


def console_page(audience: Audience) -> str:
    """The console's page for ``audience`` (under ``svfb/teach/static``): a participant's
    holds none of the researcher's panels, not even hidden."""
    return "participant.html" if audience.participant else "index.html"


def _parse(text: str | None) -> dict[str, Any]:
    if text is None:
        raise CommandError("messages must be JSON text")
    if len(text) > MAX_MESSAGE_CHARS:
        raise CommandError(f"message too long ({len(text)} characters)")
    try:
        message = strict_json.loads(text)  # NaN, Infinity and huge numbers too
    except strict_json.MalformedJSON as error:
        raise CommandError(f"malformed message, {error}") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise CommandError("malformed message: expected an object with a 'type'")
    commands = (*CONSOLE_COMMANDS, *message_types())
    if message["type"] not in commands:
        raise CommandError(
            f"unknown message type {message['type']!r}; known: {', '.join(commands)}"
        )
    if "id" in message and not isinstance(message["id"], int | str):
        raise CommandError("a message 'id' must be a number or a string")
    return message


def create_app(
    live: LiveSession, policy: AccessPolicy | None = None, audience: Audience | None = None
) -> FastAPI:
    """The console's app for one live session; ``policy`` defaults to this machine only,
    ``audience`` to the researcher (a participant's gets the participant's page)."""
    policy = AccessPolicy() if policy is None else policy
    console = TeachingConsole(live, audience)
    page = console_page(console.audience)
    app = FastAPI(title="svfb teaching console", docs_url=None, redoc_url=None, openapi_url=None)
    app.add_middleware(GuardedApp, policy=policy)
    static = resources.files("svfb.teach") / "static"
    app.state.console = console

    @app.get("/")
    async def index(request: Request) -> FileResponse:
        response = FileResponse(str(static / page), media_type="text/html")
        if policy.token is not None:
            # The link's token becomes a cookie, so the page's own requests and its
            # WebSocket carry it; SameSite keeps other sites' pages from sending it.
            response.set_cookie(
                TOKEN_COOKIE, policy.token, httponly=True, samesite="strict", path="/"
            )
        response.headers["Cache-Control"] = "no-store"
        return response

    @app.get("/favicon.ico")
    async def favicon() -> FileResponse:  # for browsers that ask before reading the page's link
        return FileResponse(str(static / "favicon.svg"), media_type="image/svg+xml")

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
