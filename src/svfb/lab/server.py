"""The study server of ``svfb lab serve``: many participants at once, each through the whole study.

Each participant has their own page (``/p/ID/``) that takes them through consent,
instructions, each condition in their order, the questionnaires and their completion
code. A condition is taught in the teaching console's own page and WebSocket
(:class:`svfb.teach.server.TeachingConsole`), bound to that participant's console session
for the condition. Every participant route needs that participant's own token; the admin
page (``/admin/``) needs the admin token; Host and Origin are checked by
:mod:`svfb.teach.access` before anything else. Messages are limited in size and rate.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from importlib import resources
from typing import Any, cast
from urllib.parse import quote, urlencode

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from svfb.errors import StoreError, UserError
from svfb.lab.database import (
    AT_END,
    COMPLETED,
    CONSENTED,
    DECLINED,
    ENROLLED,
    PARTICIPANT_ID,
    TEACHING,
    ParticipantError,
    StudyDatabase,
)
from svfb.teach import modes
from svfb.teach.access import LOOPBACK_NAMES, AccessPolicy, GuardedApp, is_loopback, is_wildcard
from svfb.teach.live import LiveSession
from svfb.teach.server import MAX_MESSAGE_CHARS, TeachingConsole
from svfb.teach.store import OPEN, EventStore

PARTICIPANT_COOKIE = "svfb_lab"  # "ID:TOKEN": the participant's pages, API and console socket
ADMIN_COOKIE = "svfb_lab_admin"
MAX_BODY_BYTES = 16_384
REFUSED_IN_STUDY = {
    "new_session": "a study session follows its protocol: the next condition starts from the study page",
    "pace": "the pace of a study condition is set by its protocol",
}


@dataclass
class RateLimit:
    """A token bucket per participant: ``rate`` messages a second, bursts of ``burst``."""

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


class StudyServer:
    """The study's state shared by all requests: the database, the consoles open now."""

    def __init__(
        self,
        database: StudyDatabase,
        admin_token: str,
        join_token: str | None = None,
        limit: RateLimit | None = None,
        outlet: Any = None,
    ) -> None:
        self.database = database
        self.protocol = database.protocol
        self.admin_token = admin_token
        self.join_token = join_token  # None: anyone who reaches the server may join
        self.limit = RateLimit() if limit is None else limit
        self.outlet = outlet
        self.consoles: dict[int, TeachingConsole] = {}
        self._consoles_lock = threading.Lock()

    # --- who is asking ----------------------------------------------------------------

    def check_participant(self, participant: str, token: str | None) -> None:
        if not token or not PARTICIPANT_ID.fullmatch(participant):
            raise Refused(401, "this page needs the participant's own link (its token)")
        if not self.database.token_matches(participant, token):
            raise Refused(403, "this link's token is not this participant's")

    def check_admin(self, token: str | None) -> None:
        if not token or not hmac.compare_digest(token.encode(), self.admin_token.encode()):
            raise Refused(
                401, "the admin page needs the admin token: open the link svfb lab serve printed"
            )

    # --- joining ---------------------------------------------------------------------

    def join(self, query: dict[str, str]) -> tuple[str, str]:
        """Enroll a participant (id from the URL parameter the protocol names, else made)."""
        if self.join_token is not None:
            given = query.get("token", "")
            if not hmac.compare_digest(given.encode(), self.join_token.encode()):
                raise Refused(401, "joining this study needs the study link with its token")
        wanted = (
            query.get(self.protocol.participant_param) if self.protocol.participant_param else None
        )
        enrollment = self.database.enroll(wanted or None)
        return enrollment.participant, enrollment.token

    # --- where a participant is --------------------------------------------------------

    def state(self, participant: str) -> dict[str, Any]:
        """What the participant's page shows next; finishes a condition whose session ended."""
        database, protocol = self.database, self.protocol
        record = database.participant(participant)
        base: dict[str, Any] = {
            "participant": participant,
            "title": protocol.title,
            "conditions": len(record.conditions),
            "position": record.position,
        }
        if record.state == ENROLLED:
            return {**base, "step": "consent", "text": protocol.consent}
        if record.state == DECLINED:
            return {**base, "step": "declined"}
        if record.state == COMPLETED:
            return {**base, "step": "done", **self._completion(participant, record.completion_code)}
        position = record.position
        if position < len(record.conditions):
            reference = database.condition_session(participant, position)
            if reference is not None:
                console = self.console(participant, reference.session)
                if not console.live.closed:
                    return {
                        **base,
                        "step": "teaching",
                        "condition": position,
                        "session": reference.session,
                        **self.schedule_state(participant, console.live),
                    }
                # Ended, but the server stopped before it moved on: move on now.
                database.finish_condition(participant, position)
                record = database.participant(participant)
                position = record.position
        answered = database.answered(participant)
        if position > 0:
            done_condition = record.conditions[position - 1]
            for questionnaire in protocol.after_each_condition:
                if (questionnaire, done_condition) not in answered:
                    return {
                        **base,
                        "position": position,
                        "step": "questionnaire",
                        "condition_id": done_condition,
                        "questionnaire": self.questionnaire_json(questionnaire),
                    }
        if position < len(record.conditions):
            return {
                **base,
                "position": position,
                "step": "start",
                "instructions": protocol.instructions,
            }
        for questionnaire in protocol.at_end:
            if (questionnaire, AT_END) not in answered:
                return {
                    **base,
                    "position": position,
                    "step": "questionnaire",
                    "condition_id": AT_END,
                    "questionnaire": self.questionnaire_json(questionnaire),
                }
        code = database.complete(participant)
        return {**base, "position": position, "step": "done", **self._completion(participant, code)}

    def _completion(self, participant: str, code: str | None) -> dict[str, Any]:
        redirect = self.protocol.completion_redirect
        if redirect is not None and code is not None:
            redirect = redirect.replace("{code}", quote(code)).replace(
                "{participant}", quote(participant)
            )
        return {"code": code, "redirect": redirect}

    def questionnaire_json(self, questionnaire: str) -> dict[str, Any]:
        q = self.protocol.questionnaires[questionnaire]
        anchors = getattr(q, "anchors", None)
        return {
            "id": q.id,
            "title": q.title,
            "low": q.low,
            "high": q.high,
            "anchors": list(anchors) if anchors else None,
            "items": [{"id": item.id, "text": item.text} for item in q.items],
        }

    def schedule_state(self, participant: str, live: LiveSession) -> dict[str, Any]:
        record = self.database.participant(participant)
        schedule = self.schedule(participant, live)
        placed = len(live.trial_objects)
        starts = live.task_view.named_starts
        following = schedule[placed] if placed < len(schedule) else None
        return {
            "schedule": schedule,
            "placed": placed,
            "next_object": following,
            "next_label": None if following is None else starts[following].name,
            "order": record.presentation_order,
        }

    def schedule(self, participant: str, live: LiveSession) -> list[int]:
        record = self.database.participant(participant)
        condition = self.protocol.condition(record.conditions[record.position])
        return self.protocol.schedule(condition, record.presentation_order)

    # --- the console of a participant's condition ---------------------------------------

    def console(self, participant: str, session: int) -> TeachingConsole:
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
                console = self.consoles[session] = TeachingConsole(live)
            return console

    def current_console(self, participant: str) -> TeachingConsole | None:
        record = self.database.participant(participant)
        if record.state not in (CONSENTED, TEACHING) or record.position >= len(record.conditions):
            return None
        reference = self.database.condition_session(participant, record.position)
        if reference is None:
            return None
        return self.console(participant, reference.session)

    def refusal(self, participant: str, console: TeachingConsole, text: str) -> str | None:
        """Why the lab refuses this console message before the console sees it, if it does."""
        if len(text) > MAX_MESSAGE_CHARS:
            return f"message too long ({len(text)} characters; at most {MAX_MESSAGE_CHARS})"
        try:
            message = json.loads(text)
        except (json.JSONDecodeError, RecursionError):
            return None  # the console says what is wrong with it
        if not isinstance(message, dict):
            return None
        kind = message.get("type")
        if kind in REFUSED_IN_STUDY:
            return REFUSED_IN_STUDY[kind]
        live = console.live
        if kind in ("place", "start") and not live.closed:
            schedule = self.schedule(participant, live)
            placed = len(live.trial_objects)
            if placed >= len(schedule):
                return f"all {len(schedule)} presentations are done: end the session"
            wanted = schedule[placed]
            if message.get("start", message.get("object")) not in (wanted, "random"):
                label = live.task_view.named_starts[wanted].name
                word = live.task_view.start_word
                return f"the study presents the {label} next ({word} {wanted}, presentation {placed + 1} of {len(schedule)})"
        if kind == "end" and not live.closed:
            schedule = self.schedule(participant, live)
            if len(live.trial_objects) < len(schedule) or live.phase.value != "object":
                word = live.task_view.start_word
                return f"present all {len(schedule)} {word}s first ({len(live.trial_objects)} presented so far)"
        return None


class Refused(UserError):
    """A request refused for who sent it; ``status`` is its HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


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


async def _body(request: Request) -> dict[str, Any]:
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY_BYTES:
            raise Refused(413, f"request body too large (at most {MAX_BODY_BYTES} bytes)")
    if not body:
        return {}
    try:
        data = json.loads(body)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
        raise Refused(400, "the request body must be a JSON object") from None
    if not isinstance(data, dict):
        raise Refused(400, "the request body must be a JSON object")
    return data


def create_lab_app(server: StudyServer, policy: AccessPolicy) -> FastAPI:  # noqa: C901
    """The study's web app; ``policy`` is the Host and Origin check of its binding."""
    app = FastAPI(title="svfb lab", docs_url=None, redoc_url=None, openapi_url=None)
    app.add_middleware(GuardedApp, policy=policy)
    app.state.study = server
    lab_static = resources.files("svfb.lab") / "static"
    console_static = resources.files("svfb.teach") / "static"
    database = server.database

    def participant_guard(request: Request, participant: str, limited: bool = True) -> None:
        headers = {k.lower(): v for k, v in request.headers.items()}
        token = presented_participant_token(participant, dict(request.query_params), headers)
        server.check_participant(participant, token)
        if limited and not server.limit.allow(participant):
            raise Refused(429, "too many requests: slow down (nothing was stored)")

    def admin_guard(request: Request) -> None:
        headers = {k.lower(): v for k, v in request.headers.items()}
        server.check_admin(
            request.query_params.get("token") or _bearer(headers) or _cookie(headers, ADMIN_COOKIE)
        )

    def answer(call: Callable[[], Response]) -> Response:
        """Run a request's work in one place: a refusal or a user error is one line of JSON."""
        try:
            return call()
        except Refused as refused:
            return _error(refused.status, str(refused))
        except ParticipantError as error:
            return _error(409, str(error))
        except StoreError as error:  # a full or broken disk: nothing was stored
            return _error(503, str(error))
        except UserError as error:  # answers that do not fit their questionnaire
            return _error(400, str(error))

    def page(name: str) -> FileResponse:
        response = FileResponse(str(lab_static / name), media_type="text/html")
        response.headers["Cache-Control"] = "no-store"
        response.headers["Referrer-Policy"] = "no-referrer"  # the link's token stays here
        return response

    def with_participant_cookie(response: Response, participant: str, token: str) -> Response:
        response.set_cookie(
            PARTICIPANT_COOKIE,
            f"{participant}:{token}",
            httponly=True,
            samesite="strict",
            path="/",
        )
        return response

    @app.get("/")
    async def index(request: Request) -> Response:
        query = urlencode(dict(request.query_params))
        return RedirectResponse("/join" + (f"?{query}" if query else ""), status_code=303)

    @app.get("/join")
    def join_page(request: Request) -> Response:
        def work() -> Response:
            headers = {k.lower(): v for k, v in request.headers.items()}
            # A returning participant whose browser holds their link goes back to it.
            cookie = _cookie(headers, PARTICIPANT_COOKIE) or ""
            owner, _, token = cookie.partition(":")
            if owner and token and database.token_matches(owner, token):
                return RedirectResponse(f"/p/{owner}/", status_code=303)
            participant, token = server.join(dict(request.query_params))
            response = RedirectResponse(f"/p/{participant}/", status_code=303)
            return with_participant_cookie(response, participant, token)

        return answer(work)

    @app.post("/api/join")
    def join_api(request: Request) -> Response:
        def work() -> Response:
            participant, token = server.join(dict(request.query_params))
            return JSONResponse(
                {
                    "participant": participant,
                    "token": token,
                    "link": f"/p/{participant}/?token={token}",
                }
            )

        return answer(work)

    @app.get("/p/{participant}/")
    def participant_page(participant: str, request: Request) -> Response:
        def work() -> Response:
            participant_guard(request, participant, limited=False)
            response = page("participant.html")
            token = presented_participant_token(
                participant,
                dict(request.query_params),
                {k.lower(): v for k, v in request.headers.items()},
            )
            return with_participant_cookie(response, participant, token or "")

        return answer(work)

    @app.get("/p/{participant}/console/")
    def console_page(participant: str, request: Request) -> Response:
        def work() -> Response:
            participant_guard(request, participant, limited=False)
            response = FileResponse(str(console_static / "index.html"), media_type="text/html")
            response.headers["Cache-Control"] = "no-store"
            return response

        return answer(work)

    @app.get("/p/{participant}/api/state")
    def state(participant: str, request: Request) -> Response:
        def work() -> Response:
            participant_guard(request, participant, limited=False)
            return JSONResponse(server.state(participant))

        return answer(work)

    @app.post("/p/{participant}/api/consent")
    async def consent(participant: str, request: Request) -> Response:
        try:
            participant_guard(request, participant)
            body = await _body(request)
        except Refused as refused:
            return _error(refused.status, str(refused))

        def work() -> Response:
            agreed = body.get("agree")
            if not isinstance(agreed, bool):
                raise Refused(400, "consent needs 'agree': true or false")
            database.record_consent(participant, agreed)
            return JSONResponse(server.state(participant))

        return answer(work)

    @app.post("/p/{participant}/api/start")
    async def start(participant: str, request: Request) -> Response:
        try:
            participant_guard(request, participant)
            body = await _body(request)
        except Refused as refused:
            return _error(refused.status, str(refused))

        def work() -> Response:
            position = body.get("condition")
            if not isinstance(position, int) or isinstance(position, bool):
                raise Refused(400, "start needs 'condition': the condition's number from its state")
            reference = database.start_condition(participant, position)
            server.console(participant, reference.session)
            return JSONResponse(server.state(participant))

        return answer(work)

    @app.post("/p/{participant}/api/answers")
    async def answers(participant: str, request: Request) -> Response:
        try:
            participant_guard(request, participant)
            body = await _body(request)
        except Refused as refused:
            return _error(refused.status, str(refused))

        def work() -> Response:
            questionnaire, condition, values = (
                body.get("questionnaire"),
                body.get("condition", AT_END),
                body.get("answers"),
            )
            if not isinstance(questionnaire, str) or not isinstance(condition, str):
                raise Refused(400, "answers need 'questionnaire' and 'condition' strings")
            if not isinstance(values, dict):
                raise Refused(400, "answers need 'answers': an object of item ids and numbers")
            database.record_answers(participant, questionnaire, values, condition)
            return JSONResponse(server.state(participant))

        return answer(work)

    @app.get("/admin/")
    def admin_page(request: Request) -> Response:
        def work() -> Response:
            admin_guard(request)
            response = page("admin.html")
            response.set_cookie(
                ADMIN_COOKIE, server.admin_token, httponly=True, samesite="strict", path="/admin"
            )
            return response

        return answer(work)

    @app.get("/admin/api/progress")
    def progress(request: Request) -> Response:
        def work() -> Response:
            admin_guard(request)
            return JSONResponse(admin_progress(server))

        return answer(work)

    app.mount("/static", StaticFiles(directory=str(console_static)), name="static")
    app.mount("/lab-static", StaticFiles(directory=str(lab_static)), name="lab-static")

    @app.websocket("/ws")
    async def socket(websocket: WebSocket) -> None:
        headers = {k.lower(): v for k, v in websocket.headers.items()}
        query = dict(websocket.query_params)
        participant = query.get("participant")
        if participant is None:
            cookie = _cookie(headers, PARTICIPANT_COOKIE) or ""
            participant = cookie.partition(":")[0]
        try:
            server.check_participant(
                participant, presented_participant_token(participant, query, headers)
            )
            console = server.current_console(participant)
        except UserError:
            await websocket.close(code=1008)
            return
        if console is None:
            await websocket.close(code=1008)
            return
        await console.connect(websocket)
        try:
            while True:
                frame = await websocket.receive()
                if frame["type"] == "websocket.disconnect":
                    break
                text = frame.get("text")
                if text is None:
                    await console.handle(websocket, None)
                    continue
                if not server.limit.allow(participant):
                    await console.send(
                        websocket,
                        {
                            "type": "error",
                            "id": _message_id(text),
                            "message": "too many messages: slow down (nothing was stored)",
                            "limited": True,
                        },
                    )
                    continue
                refused = server.refusal(participant, console, text)
                if refused is not None:
                    await console.send(
                        websocket, {"type": "error", "id": _message_id(text), "message": refused}
                    )
                    continue
                await console.handle(websocket, text)
                if console.live.closed:
                    await asyncio.to_thread(_finish_if_current, server, participant, console)
        except WebSocketDisconnect:
            pass
        finally:
            await console.disconnect(websocket)

    return app


def _message_id(text: str) -> Any:
    if len(text) > MAX_MESSAGE_CHARS:
        return None
    try:
        message = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        return None
    value = message.get("id") if isinstance(message, dict) else None
    return value if isinstance(value, int | str) else None


def _finish_if_current(server: StudyServer, participant: str, console: TeachingConsole) -> None:
    record = server.database.participant(participant)
    if record.position >= len(record.conditions):
        return
    reference = server.database.condition_session(participant, record.position)
    if reference is not None and reference.session == console.live.session:
        server.database.finish_condition(participant, record.position)


def admin_progress(server: StudyServer) -> dict[str, Any]:
    """Every participant's state, condition and progress in it, for the admin page."""
    database = server.database
    rows = []
    for record in database.participants():
        row: dict[str, Any] = {
            "participant": record.id,
            "state": record.state,
            "conditions": list(record.conditions),
            "position": record.position,
            "order": record.presentation_order,
            "code": record.completion_code,
            "condition": None,
            "placed": None,
            "presentations": None,
            "steps": None,
        }
        if record.position < len(record.conditions):
            reference = database.condition_session(record.id, record.position)
            row["condition"] = record.conditions[record.position]
            console = server.consoles.get(reference.session) if reference else None
            if console is not None:
                row["placed"] = len(console.live.trial_objects)
                row["presentations"] = len(server.schedule(record.id, console.live))
                row["steps"] = len(console.live.steps)
        rows.append(row)
    return {"study": server.protocol.name, "title": server.protocol.title, "participants": rows}
