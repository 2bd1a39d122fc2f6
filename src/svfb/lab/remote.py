"""Simulated participants that take a running ``svfb lab serve`` through the whole study over HTTP and WebSockets.

Each participant joins by the study link, consents, teaches each condition in the
console's WebSocket as the project's simulated teacher would (intended actions from
:func:`svfb.teacher.plan_intended_actions`, with its slips), waits a human-like time
before each signal, answers the questionnaires and collects the completion code. When
the server goes away mid-study (killed, restarted) the participant reconnects and
carries on from where the server says they are. Every acknowledged event is recorded, so
a benchmark can check that none was lost.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from svfb.errors import UserError
from svfb.lab.database import AT_END, AT_START
from svfb.lab.protocol import Protocol
from svfb.lab.simulated import (
    FULL,
    SimulatedParticipant,
    simulated_answers,
    simulated_form_answers,
    wrong_gesture,
)
from svfb.learners import LEARNERS
from svfb.signals.posing_teacher import PosingTeacher
from svfb.tasks.finite import FiniteTask
from svfb.tasks.sorting import SortingTask, make_sorting_task
from svfb.tasks.specs import load_task_spec
from svfb.teacher import plan_intended_actions


class SimulationError(UserError):
    """The server refused a simulated participant for good, or could not be reached in time."""


@dataclass(frozen=True)
class HumanDelays:
    """How long a simulated participant takes, in seconds (each drawn from a gamma, mean as given)."""

    signal: float = 0.8
    """Before each signal in the console (place, guidance, feedback)."""
    questionnaire: float = 5.0
    """Before sending each questionnaire's answers."""
    reading: float = 3.0
    """Reading the consent and the instructions."""

    def draw(self, rng: np.random.Generator, mean: float) -> float:
        return 0.0 if mean <= 0 else float(min(rng.gamma(2.0, mean / 2.0), 5 * mean))


@dataclass
class ParticipantLog:
    """What one simulated participant did and was told."""

    number: int
    participant: str | None = None
    acked: list[tuple[int, int, str]] = field(default_factory=list)  # (session, seq, kind)
    latencies: list[float] = field(default_factory=list)  # seconds from send to ack
    reconnects: int = 0
    limited: int = 0  # messages the rate limit refused (and that were sent again)
    code: str | None = None
    conditions_done: int = 0


class _Gone(Exception):
    """The server went away; the participant reconnects."""


class RemoteParticipant:
    """One simulated participant against the server at ``base_url`` (``http://host:port``)."""

    def __init__(
        self,
        base_url: str,
        protocol: Protocol,
        number: int,
        seed: int = 0,
        behaviour: SimulatedParticipant | None = None,
        delays: HumanDelays | None = None,
        patience: float = 60.0,
        on_condition: Callable[[ParticipantLog], None] | None = None,
        join_token: str | None = None,
    ) -> None:
        self.base = base_url.rstrip("/")
        self.protocol = protocol
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, number, 0x5EB]))
        self.behaviour = SimulatedParticipant() if behaviour is None else behaviour
        self.delays = HumanDelays() if delays is None else delays
        self.patience = patience  # how long the server may be away before giving up
        self.on_condition = on_condition
        self.join_token = join_token
        self.log = ParticipantLog(number)
        self.token: str | None = None
        self.gesture_of_action = self.rng.permutation(protocol.gestures)
        self._tasks: dict[str, _SeenTask] = {}
        self._posers: dict[str, PosingTeacher] = {}
        self._clock = 0.0  # a camera page's clock, for the nods and shakes sent

    # --- HTTP ------------------------------------------------------------------------

    def _request(self, path: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
        """One request, retried while the server is away or asks to slow down."""
        deadline = time.monotonic() + self.patience
        headers = {"Content-Type": "application/json"}
        if self.token is not None:
            headers["Authorization"] = f"Bearer {self.token}"
        data = None if body is None else json.dumps(body).encode()
        while True:
            request = urllib.request.Request(
                self.base + path,
                data=data,
                headers=headers,
                method="GET" if body is None else "POST",
            )
            try:
                with urllib.request.urlopen(request, timeout=10) as response:
                    return json.loads(response.read())
            except urllib.error.HTTPError as error:
                message = _error_text(error)
                if error.code == 429:
                    self.log.limited += 1
                    time.sleep(0.05)
                    continue
                if error.code == 409 and body is not None and self._maybe_done_already(path):
                    # The server stored it, then went away before answering: ask where we are.
                    return self._request(f"/p/{self.log.participant}/api/state")
                raise SimulationError(f"{path}: {message}") from None
            except (urllib.error.URLError, ConnectionError, TimeoutError, OSError):
                if time.monotonic() > deadline:
                    raise SimulationError(
                        f"{self.base} did not answer for {self.patience:.0f} s"
                    ) from None
                time.sleep(0.1)
                self.log.reconnects += 1

    def _maybe_done_already(self, path: str) -> bool:
        return path.endswith(("/api/consent", "/api/answers", "/api/start"))

    # --- the whole study --------------------------------------------------------------

    def run(self) -> ParticipantLog:
        query = f"?token={self.join_token}" if self.join_token else ""
        joined = self._request(f"/api/join{query}", {})
        self.log.participant, self.token = joined["participant"], joined["token"]
        me = f"/p/{self.log.participant}"
        state = self._request(f"{me}/api/state")
        while True:
            step = state["step"]
            if step == "consent":
                time.sleep(self.delays.draw(self.rng, self.delays.reading))
                state = self._request(f"{me}/api/consent", {"agree": True})
            elif step == "start":
                if state["instructions"] or state["condition_instructions"]:
                    time.sleep(self.delays.draw(self.rng, self.delays.reading))
                state = self._request(f"{me}/api/start", {"condition": state["condition"]})
            elif step == "teaching":
                practice = state["practice"]
                self._teach()
                state = self._request(f"{me}/api/state")
                if state["step"] != "teaching" and not practice:
                    self.log.conditions_done += 1
                    if self.on_condition is not None:
                        self.on_condition(self.log)
            elif step == "questionnaire":
                time.sleep(self.delays.draw(self.rng, self.delays.questionnaire))
                state = self._request(f"{me}/api/answers", self._answers(state))
            elif step == "done":
                self.log.code = state["code"]
                return self.log
            elif step in ("declined", "timeout"):
                return self.log
            else:
                raise SimulationError(f"unknown study step {step!r}")

    def _answers(self, state: dict[str, Any]) -> dict[str, Any]:
        condition, asked = state["condition_id"], state["questionnaire"]["id"]
        form = self.protocol.forms.get(asked)
        if form is not None:
            answers = simulated_form_answers(form, self.rng)
        else:
            guided = (
                condition in (AT_START, AT_END)
                or LEARNERS[self.protocol.condition(condition).learner].uses_guidance
            )
            answers = dict(simulated_answers(self.protocol.questionnaires[asked], self.rng, guided))
        return {"questionnaire": asked, "condition": condition, "answers": answers}

    # --- one condition in the console's WebSocket ---------------------------------------

    def _task(self, view: dict[str, Any]) -> _SeenTask:
        """The task the console's view names, as a participant can tell it: by its name."""
        name = view["task"]["name"]
        if name not in self._tasks:
            practice = [self.protocol.practice] if self.protocol.practice else []
            found: dict[tuple[str, str], FiniteTask] = {}
            for c in (*self.protocol.conditions, *practice):
                task: FiniteTask = (
                    make_sorting_task(condition=c.state_space, take_picture=c.take_picture)
                    if c.sorting
                    else load_task_spec(str(c.task), c.task_kwargs)
                )
                if task.name == name:
                    found[c.task_key if not c.sorting else (c.state_space, str(c.take_picture))] = (
                        task
                    )
            if len(found) != 1:
                raise SimulationError(
                    f"the console teaches task {name!r}, which {len(found)} of the protocol's"
                    " conditions teach: a simulated participant tells tasks apart by their names"
                )
            self._tasks[name] = _SeenTask(next(iter(found.values())))
        return self._tasks[name]

    def _poser(self, view: dict[str, Any], task: FiniteTask) -> PosingTeacher:
        """This participant's hand poses for the task's actions, the same all study long."""
        if task.name not in self._posers:
            self._posers[task.name] = PosingTeacher(task.n_actions, self.rng)
        return self._posers[task.name]

    def _teach(self) -> None:
        """Teach the current condition until its session ends, reconnecting if the server goes."""
        lost_since: float | None = None  # when the server went away, if it has not come back
        while True:
            acked = len(self.log.acked)
            try:
                self._teach_connected()
                return
            except _Gone:
                now = time.monotonic()
                if lost_since is None or len(self.log.acked) > acked:
                    lost_since = now  # away since now: it answered in between
                if now - lost_since > self.patience:
                    raise SimulationError(
                        f"{self.base} did not take the console back for {self.patience:.0f} s"
                    ) from None
                self.log.reconnects += 1
                time.sleep(0.1)
                # Where the server says we are: maybe the session ended just before it went.
                state = self._request(f"/p/{self.log.participant}/api/state")
                if state["step"] != "teaching":
                    return

    def _teach_connected(self) -> None:
        from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus
        from websockets.sync.client import connect

        parts = urlsplit(self.base)
        url = f"ws://{parts.netloc}/ws?participant={self.log.participant}&token={self.token}"
        try:
            socket = connect(url, open_timeout=10, close_timeout=1)
        except InvalidStatus as refused:
            if refused.response.status_code == 403:
                return  # no condition is being taught now: the study page says what is next
            raise _Gone() from None
        except (OSError, InvalidHandshake, TimeoutError):
            raise _Gone() from None
        try:
            with socket:
                session = Conversation(socket, self.log)
                session.read_until("view")
                self._drive(session)
        except (ConnectionClosed, OSError, TimeoutError):
            raise _Gone() from None

    def _drive(self, session: Conversation) -> None:
        state = self._request(f"/p/{self.log.participant}/api/state")
        if state["step"] != "teaching":
            return
        order = state["schedule"]
        behaviour, rng = self.behaviour, self.rng
        while True:
            view = session.view
            phase = view["phase"]
            if phase == "ended":
                return
            seen = self._task(view)
            task, intended = seen.task, seen.intended
            time.sleep(self.delays.draw(rng, self.delays.signal))
            if phase == "object":
                placed = view["counters"]["trial"]
                if placed < len(order):
                    session.command({"type": "place", "object": order[placed]})
                else:
                    session.command({"type": "end"})
            elif phase == "guidance":
                # The state the robot perceives in the world the table shows (a participant's
                # page shows no state numbers).
                state_index = seen.state_of(view["world"])
                wanted = int(self.gesture_of_action[int(intended[state_index])])
                gesture = None
                # The robot's screen shows the signal it recalls; without it, guide anyway.
                if view["uses_guidance"] and view.get("recalled") != wanted:
                    if rng.random() >= behaviour.missing_guidance:
                        gesture = wanted
                        if rng.random() < behaviour.wrong_guidance:
                            gesture = wrong_gesture(
                                rng,
                                self.gesture_of_action,
                                task.n_actions,
                                self.protocol.gestures,
                                "strokes" in view or "camera" in view,
                            )
                self._guide(session, view, task, gesture)
            elif phase == "feedback":
                # Judged in the state it acted in: the table as it was before the action.
                last = view["last"]
                right = last["action"] == int(intended[seen.state_of(view["world_before"])])
                if rng.random() < behaviour.wrong_feedback:
                    right = not right
                self._feed_back(session, view, 1 if right else -1)
            else:
                raise SimulationError(f"unknown console phase {phase!r}")

    def _guide(
        self, session: Conversation, view: dict[str, Any], task: FiniteTask, gesture: int | None
    ) -> None:
        if gesture is None:
            session.command({"type": "act"})
        elif "camera" in view:  # the pose this participant makes for that action
            meant = int(np.flatnonzero(self.gesture_of_action == gesture)[0])
            pose, _ = self._poser(view, task).draw_for(meant)
            try:
                session.command({"type": "pose", "hands": pose.to_json()["hands"]})
            except SimulationError as refused:
                if FULL not in str(refused):
                    raise
                session.command({"type": "act"})  # nothing was stored: unguided, then
        else:
            session.command({"type": "guide", "gesture": gesture})

    def _feed_back(self, session: Conversation, view: dict[str, Any], value: int) -> None:
        if "camera" in view:  # a nod or shake, recognised half a second after it began
            self._clock += 2.0
            start, recognised = self._clock, self._clock + 0.5
            session.command({"type": "head", "value": value, "start": start, "time": recognised})
        else:
            session.command({"type": "feedback", "value": value})


class _SeenTask:
    """A task as a participant sees it: the perceived state of the world the table shows."""

    def __init__(self, task: FiniteTask) -> None:
        self.task = task
        self.intended = plan_intended_actions(task)
        self._by_name: dict[Any, set[int]] = {}
        for world in range(task.n_worlds):
            key = self._key_of_world(world)
            self._by_name.setdefault(key, set()).add(int(task.observation[world]))

    def _key_of_world(self, world: int) -> Any:
        if isinstance(self.task, SortingTask):
            w = self.task.decode_world(world)
            return (w.left_hand, w.right_hand, w.location, w.object_index, w.photographed)
        return self.task.world_names[world]

    def state_of(self, shown: dict[str, Any]) -> int:
        """The perceived state of the world ``shown`` (a view's ``world``)."""
        if isinstance(self.task, SortingTask):
            key: Any = (
                shown["left_hand"],
                shown["right_hand"],
                shown["location"],
                shown["object"]["index"],
                shown["photographed"],
            )
        else:
            key = shown["name"]
        states = self._by_name.get(key, set())
        if len(states) != 1:
            raise SimulationError(
                f"task {self.task.name!r}: the world shown ({key!r}) is perceived as"
                f" {len(states)} states; a simulated participant needs world names that tell them apart"
            )
        return next(iter(states))


class Conversation:
    """A console WebSocket: sends a command, waits for its ack and the view that follows."""

    def __init__(self, socket: Any, log: ParticipantLog) -> None:
        self.socket = socket
        self.log = log
        self.view: dict[str, Any] = {}
        self.session: int | None = None
        self.next_id = 1

    def receive(self) -> dict[str, Any]:
        message = json.loads(self.socket.recv(timeout=30))
        if message.get("type") == "view":
            self.view = message
        elif message.get("type") == "welcome":
            self.session = message["session"]
        return message

    def read_until(self, kind: str) -> dict[str, Any]:
        while True:
            message = self.receive()
            if message.get("type") == kind:
                return message

    def command(self, message: dict[str, Any]) -> None:
        while True:
            ident = self.next_id
            self.next_id += 1
            sent = time.perf_counter()
            self.socket.send(json.dumps({**message, "id": ident}))
            while True:
                reply = self.receive()
                if reply.get("id") == ident and reply["type"] in ("ack", "error"):
                    break
            if reply["type"] == "ack":
                self.log.latencies.append(time.perf_counter() - sent)
                assert self.session is not None
                self.log.acked.append((self.session, int(reply["seq"]), str(reply["kind"])))
                self.read_until("view")
                return
            if reply.get("limited"):
                self.log.limited += 1
                time.sleep(0.05)
                continue
            raise SimulationError(f"the console refused {message['type']}: {reply['message']}")


def _error_text(error: urllib.error.HTTPError) -> str:
    try:
        return str(json.loads(error.read()).get("error", error.reason))
    except Exception:  # a body that is not our JSON
        return f"HTTP {error.code}"


def run_participants(
    base_url: str,
    protocol: Protocol,
    participants: int,
    seed: int = 0,
    behaviour: SimulatedParticipant | None = None,
    delays: HumanDelays | None = None,
    on_condition: Callable[[ParticipantLog], None] | None = None,
    join_token: str | None = None,
    patience: float = 60.0,
) -> list[ParticipantLog]:
    """``participants`` simulated participants at once, each in their own thread, to the end."""
    if participants < 1:
        raise SimulationError(f"--participants must be 1 or more, got {participants}")
    lock = threading.Lock()

    def counted(log: ParticipantLog) -> None:
        if on_condition is not None:
            with lock:
                on_condition(log)

    crowd = [
        RemoteParticipant(
            base_url,
            protocol,
            number,
            seed,
            behaviour,
            delays,
            patience,
            counted,
            join_token,
        )
        for number in range(participants)
    ]
    with ThreadPoolExecutor(max_workers=participants) as pool:
        return list(pool.map(RemoteParticipant.run, crowd))


SERVING = re.compile(r"participants join at (http://\S+?)/join")
ADMIN = re.compile(r"admin page at \S+?/admin/\?token=(\S+)")


class LabServerProcess:
    """``svfb lab serve`` in a subprocess on 127.0.0.1, its address read from what it prints.

    Args:
        protocol: the protocol file.
        db: the study database.
        port: 0 picks a free port; a restart after :meth:`kill` reuses the first one.
        extra: more flags for ``svfb lab serve``.
    """

    def __init__(
        self,
        protocol: Path,
        db: Path,
        port: int = 0,
        extra: Sequence[str] = (),
        timeout: float = 60,
    ) -> None:
        self.protocol, self.db, self.port, self.extra = protocol, db, port, tuple(extra)
        self.timeout = timeout
        self.process: subprocess.Popen[str] | None = None
        self.errors: list[str] = []  # the last lines it wrote on stderr
        self.url = ""
        self.admin_token = ""
        self.start()

    def start(self) -> None:
        command = [
            sys.executable,
            "-m",
            "svfb.cli",
            "lab",
            "serve",
            str(self.protocol),
            "--db",
            str(self.db),
            "--host",
            "127.0.0.1",
            "--port",
            str(self.port),
            *self.extra,
        ]
        if self.admin_token:
            command += ["--admin-token", self.admin_token]
        self.process = subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self.errors = []
        threading.Thread(target=self._drain_errors, daemon=True).start()
        found = self._read_address()
        if found is None:
            self.process.kill()
            self.process.wait(timeout=10)
            time.sleep(0.1)  # the last of stderr
            last = ([e.strip() for e in self.errors if e.strip()] or ["it printed nothing"])[-1]
            raise SimulationError(f"svfb lab serve did not start: {last}")
        self.url, self.admin_token = found
        self.port = int(self.url.rsplit(":", 1)[1])

    def _read_address(self) -> tuple[str, str] | None:
        assert self.process is not None and self.process.stdout is not None
        url = token = None
        lines: list[str] = []

        def read() -> None:
            assert self.process is not None and self.process.stdout is not None
            for line in self.process.stdout:
                lines.append(line)
                text = "".join(lines)
                if SERVING.search(text) and ADMIN.search(text):
                    break

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        reader.join(self.timeout)
        text = "".join(lines)
        if (match := SERVING.search(text)) is not None:
            url = match.group(1)
        if (admin := ADMIN.search(text)) is not None:
            token = admin.group(1)
        if url is None or token is None:
            return None
        # Keep draining its output, so a chatty server never blocks on a full pipe.
        threading.Thread(target=self._drain, daemon=True).start()
        return url, token

    def _drain(self) -> None:
        process = self.process
        if process is not None and process.stdout is not None:
            for _ in process.stdout:
                pass

    def _drain_errors(self) -> None:
        process = self.process
        if process is not None and process.stderr is not None:
            for line in process.stderr:
                self.errors = [*self.errors[-49:], line]

    def kill(self) -> None:
        """SIGKILL: the server gets no chance to tidy up."""
        if self.process is not None:
            self.process.kill()
            self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        if self.process is not None:
            for stream in (self.process.stdout, self.process.stderr):
                if stream is not None:
                    stream.close()

    def __enter__(self) -> LabServerProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
