"""The study server of ``svfb lab serve``: many participants at once, each through the whole study.

Each participant has their own page (``/p/ID/``) that takes them through consent,
instructions, a practice round where the protocol has one, each condition in their
order, the questionnaires, a debrief and their completion code. A condition is taught in
the teaching console's own page and WebSocket (:class:`svfb.teach.server.TeachingConsole`),
bound to that participant's console session for the condition. Every participant route
needs that participant's own token; the admin page (``/admin/``) needs the admin token;
Host and Origin are checked by :mod:`svfb.teach.access` before anything else.

The protocol is enforced twice over: the database refuses any write out of order
(:mod:`svfb.lab.database`), and this server refuses any console message the protocol
does not allow (another object than the scheduled one, a pace change, a new session,
anything after the participant's part is over) before the console sees it. Every refusal
is one line and stores nothing. Messages are bounded in size and rate, sockets per
participant in number, joins in rate; a socket that keeps sending refused messages is closed.
"""

from __future__ import annotations

import asyncio
import hmac
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from http.cookies import SimpleCookie
from importlib import resources
from typing import Annotated, Any, cast
from urllib.parse import quote, urlencode

from fastapi import Depends, FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from svfb import strict_json
from svfb.errors import StoreError, UserError
from svfb.lab.database import (
    AT_END,
    AT_START,
    COMPLETED,
    CONSENTED,
    DECLINED,
    ENROLLED,
    PARTICIPANT_ID,
    PRACTICE,
    TEACHING,
    TIMED_OUT,
    ConditionSession,
    Participant,
    ParticipantError,
    PlatformIds,
    StudyDatabase,
)
from svfb.lab.protocol import Condition
from svfb.lab.quality import repeated_platform_ids
from svfb.lab.questionnaires import Form
from svfb.teach import modes
from svfb.teach.access import LOOPBACK_NAMES, AccessPolicy, GuardedApp, is_loopback, is_wildcard
from svfb.teach.audience import Audience, Transparency
from svfb.teach.server import MAX_MESSAGE_CHARS, TeachingConsole, console_page
from svfb.teach.store import OPEN, EventStore

PARTICIPANT_COOKIE = "svfb_lab"  # "ID:TOKEN": the participant's pages, API and console socket
ADMIN_COOKIE = "svfb_lab_admin"
MAX_BODY_BYTES = 16_384
# A WebSocket frame is refused by the server itself beyond this, before it is read whole:
# the console's longest message (a stroke of 10,000 points) in UTF-8's bytes.
MAX_FRAME_BYTES = MAX_MESSAGE_CHARS
MAX_SOCKETS_PER_PARTICIPANT = 4  # a few tabs; more is a script
MAX_REFUSED_IN_A_ROW = 50  # refused messages with none accepted between: the socket is closed
ID_LENGTH_READ = 4_096  # a limited message's id is read only from a short message
PLATFORM_ID = re.compile(r"[A-Za-z0-9_-]{1,64}")
REFUSED_IN_STUDY = {
    "new_session": "a study session follows its protocol: the next condition starts from the study page",
    "pace": "the pace of a study condition is set by its protocol",
}
WITHDRAWN = "your data in this study were withdrawn and deleted; nothing more is stored"
PART_OVER = "this part of the study is over: the study page shows what comes next"
# The console's messages that change a session, and every signal mode's (stroke, pose, head).
STATE_CHANGING = {
    "start",
    "place",
    "guide",
    "act",
    "feedback",
    "undo",
    "end",
    *modes.message_types(),
}


@dataclass
class RateLimit:
    """A token bucket per key: ``rate`` messages a second, bursts of ``burst``."""

    rate: float = 30.0
    burst: float = 60.0
    _buckets: dict[str, tuple[float, float]] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def allow(self, key: str) -> bool:
        now = time.monotonic()
        with self._lock:
            level, then = self._buckets.get(key, (self.burst, now))
            level = min(self.burst, level + (now - then) * self.rate)
            if level < 1.0:
                self._buckets[key] = (level, now)
                return False
            self._buckets[key] = (level - 1.0, now)
            return True


def binding_policy(host: str) -> AccessPolicy:
    """Host and Origin checks for a server bound to ``host``; tokens are the lab's own."""
    if is_wildcard(host):
        return AccessPolicy(frozenset(), None)
    names = {host.strip("[]")} | (set(LOOPBACK_NAMES) if is_loopback(host) else set())
    return AccessPolicy(frozenset(names), None)


def uvicorn_options() -> dict[str, Any]:
    """How ``svfb lab serve`` runs uvicorn: frames beyond the message limit are refused unread."""
    return {"log_level": "warning", "lifespan": "off", "ws_max_size": MAX_FRAME_BYTES}


class MarkedStore:
    """The event store, sending each committed event as an LSL marker too."""

    def __init__(self, store: EventStore, outlet: Any, participant: str) -> None:
        self._store = store
        self._outlet = outlet
        self._participant = participant

    def append(self, session: int, kind: str, payload: dict[str, Any]) -> Any:
        event = self._store.append(session, kind, payload)
        self._outlet.push(self._participant, session, kind, payload)
        return event

    def __getattr__(self, name: str) -> Any:
        return getattr(self._store, name)


class Refused(UserError):
    """A request refused for who sent it; ``status`` is its HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


class Closing(UserError):
    """A console message after which the socket is closed: the participant's part is over."""


class StudyServer:
    """The study's state shared by all requests: the database, the consoles open now."""

    def __init__(
        self,
        database: StudyDatabase,
        admin_token: str,
        join_token: str | None = None,
        limit: RateLimit | None = None,
        outlet: Any = None,
        join_limit: RateLimit | None = None,
    ) -> None:
        self.database = database
        self.protocol = database.protocol
        self.admin_token = admin_token
        self.join_token = join_token  # None: anyone who reaches the server may join
        self.limit = RateLimit() if limit is None else limit
        self.join_limit = RateLimit(5.0, 50.0) if join_limit is None else join_limit
        self.outlet = outlet
        self.consoles: dict[int, TeachingConsole] = {}
        self.sockets: dict[str, int] = {}  # open console sockets per participant
        self._consoles_lock = threading.Lock()

    # --- who is asking ----------------------------------------------------------------

    def check_participant(self, participant: str, token: str | None) -> None:
        if not token or not PARTICIPANT_ID.fullmatch(participant):
            raise Refused(401, "this page needs the participant's own link (its token)")
        if not self.database.token_matches(participant, token):
            if self.database.token_withdrawn(token):
                raise Refused(410, WITHDRAWN)
            raise Refused(403, "this link's token is not this participant's")

    def check_admin(self, token: str | None) -> None:
        if not token or not hmac.compare_digest(token.encode(), self.admin_token.encode()):
            raise Refused(
                401, "the admin page needs the admin token: open the link svfb lab serve printed"
            )

    # --- joining ---------------------------------------------------------------------

    def join(self, query: dict[str, str]) -> tuple[str, str]:
        """Enroll a participant under a new pseudonymous id, with the platform's ids beside it.

        A platform id already enrolled is enrolled again, answered exactly as a new one
        (the export flags the repetition): the answer never says whether an id takes part.
        """
        if self.join_token is not None:
            given = query.get("token", "")
            if not hmac.compare_digest(given.encode(), self.join_token.encode()):
                raise Refused(401, "joining this study needs the study link with its token")
        protocol = self.protocol
        ids = {}
        for name, param in (
            ("participant", protocol.participant_param),
            ("study", protocol.study_param),
            ("session", protocol.session_param),
        ):
            value = query.get(param) if param else None
            if value is not None and not PLATFORM_ID.fullmatch(value):
                raise Refused(400, f"the link's {param} must be 1-64 letters, digits, '-' or '_'")
            ids[name] = value or None
        if not self.join_limit.allow("join"):
            raise Refused(429, "too many people are joining at once: try again in a few seconds")
        enrollment = self.database.enroll(None, PlatformIds(**ids))
        return enrollment.participant, enrollment.token

    # --- where a participant is --------------------------------------------------------

    def current_reference(self, record: Participant) -> ConditionSession | None:
        """The console session the participant teaches now (the practice round's first)."""
        if record.state not in (CONSENTED, TEACHING):
            return None
        database = self.database
        if self.protocol.practice is not None and record.position == 0:
            practice = database.condition_session(record.id, PRACTICE)
            if practice is None or practice.finished is None:
                return practice
        if record.position >= len(record.conditions):
            return None
        return database.condition_session(record.id, record.position)

    def state(self, participant: str) -> dict[str, Any]:
        """What the participant's page shows next; finishes a condition whose session ended."""
        database, protocol = self.database, self.protocol
        record = database.current(participant)
        base: dict[str, Any] = {
            "participant": participant,
            "title": protocol.title,
            "conditions": len(record.conditions),
            "position": record.position,
        }
        if record.state == ENROLLED:
            return {**base, "step": "consent", "text": protocol.consent}
        if record.state == DECLINED:
            return {**base, "step": "declined", "redirect": self._redirect("decline", record)}
        if record.state == TIMED_OUT:
            return {**base, "step": "timeout", "redirect": self._redirect("timeout", record)}
        if record.state == COMPLETED:
            return {**base, "step": "done", **self._completion(record, record.completion_code)}
        reference = self.current_reference(record)
        if reference is not None:
            console = self.console(participant, reference)
            if not console.live.closed:
                return {**base, **self.teaching_state(record, reference, console)}
            # Ended, but the server stopped before it moved on: move on now.
            database.finish_condition(participant, reference.position)
            record = database.participant(participant)
            base["position"] = record.position
        due = database.due(record)
        if due is not None:
            return {
                **base,
                "step": "questionnaire",
                "condition_id": due[1],
                "questionnaire": self.questionnaire_json(record, *due),
            }
        if record.position < len(record.conditions):
            return {**base, **self.start_state(record)}
        code = database.complete(participant)
        return {**base, "step": "done", **self._completion(record, code)}

    def start_state(self, record: Participant) -> dict[str, Any]:
        """The page before a condition (or the practice round): its instructions and a begin button."""
        practice = not self.database.practice_done(record.id)
        position = PRACTICE if practice else record.position
        condition = self.database.condition_of(record, position)
        first = position == PRACTICE or (position == 0 and self.protocol.practice is None)
        return {
            "step": "start",
            "condition": position,
            "practice": practice,
            "instructions": self.protocol.instructions if first else "",
            "condition_instructions": condition.instructions,
            "time_limit": condition.time_limit,
        }

    def teaching_state(
        self, record: Participant, reference: ConditionSession, console: TeachingConsole
    ) -> dict[str, Any]:
        condition = self.database.condition(reference)
        live = console.live
        schedule = self.protocol.schedule(condition, record.presentation_order)
        placed = len(live.trial_objects)
        starts = live.task_view.named_starts
        following = schedule[placed] if placed < len(schedule) else None
        left = self.time_left(reference, condition)
        return {
            "step": "teaching",
            "condition": reference.position,
            "practice": reference.position == PRACTICE,
            "session": reference.session,
            "schedule": schedule,
            "placed": placed,
            "free_choice": self.protocol.free_choice,
            "next_object": None if self.protocol.free_choice else following,
            "next_label": None
            if following is None or self.protocol.free_choice
            else starts[following].name,
            "start_word": live.task_view.start_word,
            "time_left": left,
            "time_up": left is not None and left <= 0,
        }

    def time_left(self, reference: ConditionSession, condition: Condition) -> float | None:
        if condition.time_limit is None:
            return None
        return condition.time_limit * 60.0 - (self.database.clock() - reference.started)

    async def enforce_time_limit(self, participant: str) -> None:
        """End the current condition once its time is up, where the protocol says so.

        On the event loop, between two console messages (never inside one), so the
        console's session is never changed under a message being handled.
        """
        database = self.database
        record = database.current(participant)
        reference = self.current_reference(record)
        if reference is None or reference.finished is not None:
            return
        condition = database.condition(reference)
        left = self.time_left(reference, condition)
        if left is None or left > 0 or condition.at_time_limit != "end":
            return
        console = self.console(participant, reference)
        if console.live.closed or console.lock.locked():
            return
        console.live.end()
        database.finish_condition(participant, reference.position)
        await console.broadcast()

    def _redirect(self, kind: str, record: Participant) -> str | None:
        template = {
            "decline": self.protocol.decline_redirect,
            "timeout": self.protocol.timeout_redirect,
            "done": self.protocol.completion_redirect,
        }[kind]
        if template is None:
            return None
        return template.replace("{participant}", quote(record.platform_id or record.id))

    def _completion(self, record: Participant, code: str | None) -> dict[str, Any]:
        redirect = self._redirect("done", record)
        if redirect is not None and code is not None:
            redirect = redirect.replace("{code}", quote(code))
        return {"code": code, "redirect": redirect, "debrief": self.protocol.debrief}

    def part_name(self, record: Participant, condition: str) -> str:
        """Which part a questionnaire is about, in the participant's words (never a condition id)."""
        if condition == AT_START:
            return "Before you start"
        if condition == AT_END:
            return "About the whole study"
        number = record.conditions.index(condition) + 1
        return f"About part {number} of {len(record.conditions)}, the one you just finished"

    def questionnaire_json(
        self, record: Participant, questionnaire: str, condition: str
    ) -> dict[str, Any]:
        part = self.part_name(record, condition)
        form = self.protocol.forms.get(questionnaire)
        if form is not None:
            return form_json(form, part)
        q = self.protocol.questionnaires[questionnaire]
        return {
            "id": q.id,
            "kind": "scale",
            "title": q.title,
            "part": part,
            "low": q.low,
            "high": q.high,
            "anchors": list(q.anchors),
            "items": [
                {"id": item.id, "text": item.text, "anchors": list(q.item_anchors(item))}
                for item in q.items
            ],
        }

    # --- the console of a participant's condition ---------------------------------------

    def console(self, participant: str, reference: ConditionSession) -> TeachingConsole:
        """The console of a participant's condition session: always a participant's console,
        showing what the condition's ``transparency`` shows of the robot, its instructions
        in the guide."""
        session = reference.session
        with self._consoles_lock:
            console = self.consoles.get(session)
            if console is None:
                store: Any = self.database.store
                if self.outlet is not None:
                    store = MarkedStore(store, self.outlet, participant)
                events = store.events(session)
                if len(events) == 1:  # only its settings: the first time it is opened
                    store.append(session, OPEN, {"resumed": False})
                    live = modes.rebuilt(cast(EventStore, store), session, store.events(session))
                else:
                    live = modes.resume(cast(EventStore, store), session)
                condition = self.database.condition(reference)
                audience = Audience(
                    participant=True,
                    transparency=cast(Transparency, condition.transparency),
                    instructions=condition.instructions,
                )
                console = self.consoles[session] = TeachingConsole(live, audience)
            return console

    def current_console(self, participant: str) -> TeachingConsole | None:
        reference = self.current_reference(self.database.current(participant))
        if reference is None:
            return None
        return self.console(participant, reference)

    def forget(self, console: TeachingConsole) -> None:
        with self._consoles_lock:
            self.consoles.pop(console.live.session, None)

    def refusal(self, participant: str, console: TeachingConsole, text: str) -> str | None:
        """Why the lab refuses this console message before the console sees it, if it does.

        Raises :class:`Closing` when the participant's part is over (withdrawn, timed
        out, another condition now): the socket is then closed.
        """
        if len(text) > MAX_MESSAGE_CHARS:
            return f"message too long ({len(text)} characters; at most {MAX_MESSAGE_CHARS})"
        try:
            message = strict_json.loads(text)
        except strict_json.MalformedJSON as error:
            return f"malformed message, {error}"
        if not isinstance(message, dict):
            return None  # the console says what is wrong with it
        kind = message.get("type")
        if kind in REFUSED_IN_STUDY:
            return REFUSED_IN_STUDY[kind]
        if kind not in STATE_CHANGING:
            return None
        try:
            record = self.database.current(participant)
        except ParticipantError:
            raise Closing(WITHDRAWN) from None
        reference = self.current_reference(record)
        live = console.live
        if reference is None or reference.session != live.session:
            raise Closing(PART_OVER)
        condition = self.database.condition(reference)
        left = self.time_left(reference, condition)
        if left is not None and left <= 0 and condition.at_time_limit == "end":
            raise Closing("the time for this part is up: the study page moves on")
        if live.closed:
            return None
        return self._schedule_refusal(kind, message, live, condition, record)

    def _schedule_refusal(
        self,
        kind: str,
        message: dict[str, Any],
        live: Any,
        condition: Condition,
        record: Participant,
    ) -> str | None:
        schedule = self.protocol.schedule(condition, record.presentation_order)
        placed = len(live.trial_objects)
        word = live.task_view.start_word
        if kind in ("place", "start"):
            if placed >= len(schedule):
                return f"all {len(schedule)} presentations are done: finish this part (end the session)"
            if self.protocol.free_choice:
                return None  # any choice, recorded as made; the export flags deviations
            wanted = schedule[placed]
            if message.get("start", message.get("object")) != wanted:
                label = live.task_view.named_starts[wanted].name
                return f"the study presents the {label} next ({word} {wanted}, presentation {placed + 1} of {len(schedule)})"
        if kind == "end" and (placed < len(schedule) or live.phase.value != "object"):
            return f"present all {len(schedule)} {word}s first ({placed} presented so far)"
        return None


def form_json(form: Form, part: str) -> dict[str, Any]:
    return {
        "id": form.id,
        "kind": "form",
        "title": form.title,
        "part": part,
        "items": [
            {
                "id": item.id,
                "text": item.text,
                "kind": item.kind,
                "options": list(item.options),
                "min": item.low,
                "max": item.high,
                "required": item.required,
            }
            for item in form.items
        ],
    }


def _cookie(headers: dict[str, str], name: str) -> str | None:
    cookie = SimpleCookie()
    try:
        cookie.load(headers.get("cookie", ""))
    except Exception:  # a malformed cookie header carries nothing
        return None
    morsel = cookie.get(name)
    return morsel.value if morsel is not None else None


def _bearer(headers: dict[str, str]) -> str | None:
    authorization = headers.get("authorization", "")
    return authorization[7:].strip() if authorization.lower().startswith("bearer ") else None


def _headers(request: Request | WebSocket) -> dict[str, str]:
    return {k.lower(): v for k, v in request.headers.items()}


def presented_participant_token(
    participant: str, query: dict[str, str], headers: dict[str, str]
) -> str | None:
    """The token a request shows for ``participant``: query, bearer, or that participant's cookie."""
    token = query.get("token") or _bearer(headers)
    if token:
        return token
    cookie = _cookie(headers, PARTICIPANT_COOKIE)
    if cookie and ":" in cookie:
        owner, _, value = cookie.partition(":")
        if owner == participant:
            return value
    return None


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _refused_response(error: Exception) -> JSONResponse:
    """Each refusal is one line of JSON with its status; nothing was stored."""
    if isinstance(error, Refused):
        return _error(error.status, str(error))
    if isinstance(error, ParticipantError):
        return _error(409, str(error))
    if isinstance(error, StoreError):  # a full or broken disk: nothing was stored
        return _error(503, str(error))
    return _error(400, str(error))  # answers that do not fit their questionnaire


# --- FastAPI dependencies -------------------------------------------------------------------


def _study(request: Request) -> StudyServer:
    return cast(StudyServer, request.app.state.study)


def participant_guard(participant: str, request: Request) -> str:
    """The participant of the path, once the request has shown their token; rate-limited."""
    server = _study(request)
    token = presented_participant_token(participant, dict(request.query_params), _headers(request))
    server.check_participant(participant, token)
    if not server.limit.allow(participant):
        raise Refused(429, "too many requests: slow down (nothing was stored)")
    return participant


def participant_reader(participant: str, request: Request) -> str:
    """The participant of the path, for a page or a read (not rate-limited: the page polls)."""
    server = _study(request)
    token = presented_participant_token(participant, dict(request.query_params), _headers(request))
    server.check_participant(participant, token)
    return participant


def admin_guard(request: Request) -> StudyServer:
    server = _study(request)
    headers = _headers(request)
    server.check_admin(
        request.query_params.get("token") or _bearer(headers) or _cookie(headers, ADMIN_COOKIE)
    )
    return server


async def json_body(request: Request) -> dict[str, Any]:
    """The request's body, a JSON object of at most MAX_BODY_BYTES (no NaN, no huge numbers)."""
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY_BYTES:
            raise Refused(413, f"request body too large (at most {MAX_BODY_BYTES} bytes)")
    if not body:
        return {}
    try:
        data = strict_json.loads(body)
    except strict_json.MalformedJSON as error:
        raise Refused(400, f"the request body must be a JSON object ({error})") from None
    if not isinstance(data, dict):
        raise Refused(400, "the request body must be a JSON object")
    return data


# A route's parameters: who asks (checked), and its body (read within bounds).
GuardedParticipant = Annotated[str, Depends(participant_guard)]
ReadingParticipant = Annotated[str, Depends(participant_reader)]
Admin = Annotated[StudyServer, Depends(admin_guard)]
Body = Annotated[dict[str, Any], Depends(json_body)]


# --- the app --------------------------------------------------------------------------------


def create_lab_app(server: StudyServer, policy: AccessPolicy) -> FastAPI:
    """The study's web app; ``policy`` is the Host and Origin check of its binding."""
    app = FastAPI(title="svfb lab", docs_url=None, redoc_url=None, openapi_url=None)
    # Its refusals name this server's command and pages, whoever made the policy.
    policy = replace(policy, command="svfb lab serve", pages="the study")
    app.add_middleware(GuardedApp, policy=policy)
    app.state.study = server

    async def refused(request: Request, error: Exception) -> Response:
        return _refused_response(error)

    app.add_exception_handler(UserError, refused)
    _join_routes(app, server)
    _participant_routes(app, server)
    _admin_routes(app)
    app.mount("/static", StaticFiles(directory=str(_CONSOLE_STATIC)), name="static")
    app.mount("/lab-static", StaticFiles(directory=str(_LAB_STATIC)), name="lab-static")
    app.add_api_websocket_route("/ws", _socket_route(server))
    return app


_LAB_STATIC = resources.files("svfb.lab") / "static"
_CONSOLE_STATIC = resources.files("svfb.teach") / "static"


def _page(name: str, referrer: str = "no-referrer") -> FileResponse:
    response = FileResponse(str(_LAB_STATIC / name), media_type="text/html")
    response.headers["Cache-Control"] = "no-store"
    # The link's token stays here. (The join page's own form needs "same-origin": with
    # "no-referrer" a browser sends its POST with Origin "null", which is refused.)
    response.headers["Referrer-Policy"] = referrer
    return response


def _with_participant_cookie(response: Response, participant: str, token: str) -> Response:
    response.set_cookie(
        PARTICIPANT_COOKIE, f"{participant}:{token}", httponly=True, samesite="strict", path="/"
    )
    return response


def _join_routes(app: FastAPI, server: StudyServer) -> None:
    database = server.database

    @app.get("/")
    async def index(request: Request) -> Response:
        query = urlencode(dict(request.query_params))
        return RedirectResponse("/join" + (f"?{query}" if query else ""), status_code=303)

    @app.get("/favicon.ico")
    async def favicon() -> FileResponse:  # for browsers that ask before reading the page's link
        return FileResponse(str(_CONSOLE_STATIC / "favicon.svg"), media_type="image/svg+xml")

    @app.get("/join")
    def join_page(request: Request) -> Response:
        """The study link: a page with a join button. A GET changes nothing (an image tag
        on another site must not enrol anyone); joining is the button's POST."""
        # A returning participant whose browser holds their link goes back to it.
        cookie = _cookie(_headers(request), PARTICIPANT_COOKIE) or ""
        owner, _, token = cookie.partition(":")
        if (
            owner
            and token
            and PARTICIPANT_ID.fullmatch(owner)
            and database.token_matches(owner, token)
        ):
            return RedirectResponse(f"/p/{owner}/", status_code=303)
        return _page("join.html", referrer="same-origin")

    @app.post("/join")
    def join_form(request: Request) -> Response:
        # Origin, where the browser sends it (every cross-site POST), was checked already.
        participant, token = server.join(dict(request.query_params))
        # The token in the address is the participant's personal link; the page shows it.
        response = RedirectResponse(f"/p/{participant}/?token={token}", status_code=303)
        return _with_participant_cookie(response, participant, token)

    @app.post("/api/join")
    def join_api(request: Request) -> Response:
        participant, token = server.join(dict(request.query_params))
        link = f"/p/{participant}/?token={token}"
        return JSONResponse({"participant": participant, "token": token, "link": link})


def _participant_routes(app: FastAPI, server: StudyServer) -> None:
    database = server.database

    @app.get("/p/{participant}/")
    def participant_page(request: Request, participant: ReadingParticipant) -> Response:
        token = presented_participant_token(
            participant, dict(request.query_params), _headers(request)
        )
        return _with_participant_cookie(_page("participant.html"), participant, token or "")

    @app.get("/p/{participant}/console/")
    def participant_console(participant: ReadingParticipant) -> Response:
        """The console in the study page's frame: always the participant's page."""
        page = console_page(Audience(participant=True))
        response = FileResponse(str(_CONSOLE_STATIC / page), media_type="text/html")
        response.headers["Cache-Control"] = "no-store"
        return response

    @app.get("/p/{participant}/api/state")
    async def state(participant: ReadingParticipant) -> Response:
        await server.enforce_time_limit(participant)
        return JSONResponse(await asyncio.to_thread(server.state, participant))

    @app.post("/p/{participant}/api/consent")
    def consent(participant: GuardedParticipant, body: Body) -> Response:
        agreed = body.get("agree")
        if not isinstance(agreed, bool):
            raise Refused(400, "consent needs 'agree': true or false")
        database.record_consent(participant, agreed)
        return JSONResponse(server.state(participant))

    @app.post("/p/{participant}/api/start")
    def start(participant: GuardedParticipant, body: Body) -> Response:
        position = body.get("condition")
        if not isinstance(position, int) or isinstance(position, bool):
            raise Refused(400, "start needs 'condition': the condition's number from its state")
        reference = database.start_condition(participant, position)
        server.console(participant, reference)
        return JSONResponse(server.state(participant))

    @app.post("/p/{participant}/api/answers")
    def answers(participant: GuardedParticipant, body: Body) -> Response:
        questionnaire, condition, values = (
            body.get("questionnaire"),
            body.get("condition", AT_END),
            body.get("answers"),
        )
        if not isinstance(questionnaire, str) or not isinstance(condition, str):
            raise Refused(400, "answers need 'questionnaire' and 'condition' strings")
        if not isinstance(values, dict):
            raise Refused(400, "answers need 'answers': an object of item ids and answers")
        database.record_answers(participant, questionnaire, values, condition)
        return JSONResponse(server.state(participant))


def _admin_routes(app: FastAPI) -> None:
    @app.get("/admin/")
    def admin_page(server: Admin) -> Response:
        response = _page("admin.html")
        response.set_cookie(
            ADMIN_COOKIE, server.admin_token, httponly=True, samesite="strict", path="/admin"
        )
        return response

    @app.get("/admin/api/progress")
    def progress(server: Admin) -> Response:
        return JSONResponse(admin_progress(server))

    @app.post("/admin/api/link/{participant}")
    def reissue(participant: str, server: Admin) -> Response:
        """A new personal link for a participant who lost theirs; the old link stops working."""
        if not PARTICIPANT_ID.fullmatch(participant):
            raise Refused(400, "a participant id is 1-64 letters, digits, '-' or '_'")
        token = server.database.reissue_token(participant)
        return JSONResponse(
            {"participant": participant, "link": f"/p/{participant}/?token={token}"}
        )


def _socket_route(server: StudyServer) -> Callable[[WebSocket], Any]:
    async def socket(websocket: WebSocket) -> None:
        headers = _headers(websocket)
        query = dict(websocket.query_params)
        participant = query.get("participant")
        if participant is None:
            participant = (_cookie(headers, PARTICIPANT_COOKIE) or "").partition(":")[0]
        try:
            server.check_participant(
                participant, presented_participant_token(participant, query, headers)
            )
            console = server.current_console(participant)
        except UserError:
            console = None
        if console is None or server.sockets.get(participant, 0) >= MAX_SOCKETS_PER_PARTICIPANT:
            await websocket.close(code=1008)
            return
        server.sockets[participant] = server.sockets.get(participant, 0) + 1
        await console.connect(websocket)
        try:
            await _serve_socket(server, participant, console, websocket)
        except WebSocketDisconnect:
            pass
        finally:
            server.sockets[participant] -= 1
            if not server.sockets[participant]:
                del server.sockets[participant]
            await console.disconnect(websocket)

    return socket


async def _serve_socket(
    server: StudyServer, participant: str, console: TeachingConsole, websocket: WebSocket
) -> None:
    refused_in_a_row = 0
    while True:
        frame = await websocket.receive()
        if frame["type"] == "websocket.disconnect":
            return
        text = frame.get("text")
        if text is None:
            await console.handle(websocket, None)
            continue
        try:
            refused = (
                "too many messages: slow down (nothing was stored)"
                if not server.limit.allow(participant)
                else server.refusal(participant, console, text)
            )
        except Closing as closing:
            await console.send(websocket, {"type": "error", "id": None, "message": str(closing)})
            if str(closing) == WITHDRAWN:
                server.forget(console)
            await websocket.close(code=1008)
            return
        except StoreError as error:  # the study's file could not be read: say so, store nothing
            refused = str(error)
        if refused is not None:
            refused_in_a_row += 1
            reply = {"type": "error", "id": _message_id(text), "message": refused}
            if refused.startswith("too many messages"):
                reply["limited"] = True
            await console.send(websocket, reply)
            if refused_in_a_row >= MAX_REFUSED_IN_A_ROW:
                await console.send(
                    websocket,
                    {
                        "type": "error",
                        "id": None,
                        "message": f"{MAX_REFUSED_IN_A_ROW} refused messages in a row: this connection is closed",
                    },
                )
                await websocket.close(code=1008)
                return
            continue
        refused_in_a_row = 0
        await console.handle(websocket, text)
        if console.live.closed:
            await asyncio.to_thread(_finish_if_current, server, participant, console)


def _message_id(text: str) -> Any:
    """The id of a refused message, to answer it by; read only from a short message (cheap)."""
    if len(text) > ID_LENGTH_READ:
        return None
    try:
        message = strict_json.loads(text)
    except strict_json.MalformedJSON:
        return None
    value = message.get("id") if isinstance(message, dict) else None
    return value if isinstance(value, int | str) else None


def _finish_if_current(server: StudyServer, participant: str, console: TeachingConsole) -> None:
    try:
        reference = server.current_reference(server.database.current(participant))
        if reference is not None and reference.session == console.live.session:
            server.database.finish_condition(participant, reference.position)
    except ParticipantError:
        pass  # withdrawn meanwhile: nothing of theirs is left to finish


def admin_progress(server: StudyServer) -> dict[str, Any]:
    """Every participant's state, condition and progress in it; completions per row."""
    database = server.database
    rows = []
    participants = database.participants()
    repeated = repeated_platform_ids(participants)
    for record in participants:
        row: dict[str, Any] = {
            "participant": record.id,
            "platform_id": record.platform_id,
            "repeated_platform_id": record.platform_id in repeated,
            "state": record.state,
            "row": record.arm,
            "conditions": list(record.conditions),
            "position": record.position,
            "order": record.presentation_order,
            "code": record.completion_code,
            "condition": None,
            "placed": None,
            "presentations": None,
            "steps": None,
        }
        reference = server.current_reference(record)
        if reference is not None:
            condition = database.condition(reference)
            row["condition"] = condition.id
            console = server.consoles.get(reference.session)
            if console is not None:
                row["placed"] = len(console.live.trial_objects)
                row["presentations"] = len(
                    server.protocol.schedule(condition, record.presentation_order)
                )
                row["steps"] = len(console.live.steps)
        rows.append(row)
    return {
        "study": server.protocol.name,
        "title": server.protocol.title,
        "design": server.protocol.design,
        "participants": rows,
        "rows": database.row_counts(),
        "withdrawals": len(database.withdrawals()),
    }
