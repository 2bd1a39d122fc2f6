"""A user study's protocol file (TOML): its conditions, design, presentations and questionnaires.

:func:`load_protocol` reads and checks a file into a :class:`Protocol`; every problem is
a :class:`ProtocolError` that names the key and the line it is on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import random
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import EllipsisType
from typing import Any, Literal, cast, overload

from svfb.errors import ConfigError
from svfb.lab.questionnaires import (
    BUILT_IN,
    FORM_KINDS,
    Form,
    FormItem,
    LikertItem,
    LikertScale,
    Questionnaire,
)
from svfb.lab.toml_positions import key_lines, line_of

STATE_SPACES = ("small", "large")
# The console's gesture palette, its stroke pad, or the webcam (nods, shakes, hand poses).
SIGNAL_KINDS = ("gesture", "strokes", "camera")
CONSOLE_SIGNALS = {"gesture": "palette", "strokes": "strokes", "camera": "camera"}
"""Each signal kind's console signal mode (``svfb teach --signals``)."""
RAW_SIGNALS = ("strokes", "camera")  # the kinds whose signals a grounding reads as gestures
GROUNDINGS = (
    "feedback",
    "clustering",
)  # how drawn strokes or hand poses get their meaning (svfb.teach.modes.grounded)
CAMERA_CONSENT = (
    "Some parts of this study use your camera. It starts only when you click to start it, "
    "and a sign shows while it is on. The video is read in your browser and never leaves "
    "it: no picture or video is sent or stored. What is recorded is only what the browser "
    "recognised: each nod or shake of the head (with when it began and ended), and the "
    "positions of the points of your hand (21 per hand) when you hold a hand pose still."
)
"""Added to a study's consent text when a condition or the practice round uses the camera:
what the camera mode (svfb.teach.modes.camera) records, in the participant's words, so the
text agreed to always says it, whatever the protocol's own text says."""
AT_TIME_LIMIT = ("end", "notify")  # the condition ends there, or the page only says time is up
PACES = ("teacher", "timed")
DESIGNS = ("within", "between")
N_OBJECTS = 6
MAX_GESTURES = 24  # symbols the console's palette can draw
_ID = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")
CONDITION_KEYS = {
    "id",
    "learner",
    "state_space",
    "take_picture",
    "signal",
    "grounding",
    "pace",
    "task",
    "task_kwargs",
    "instructions",
    "time_limit",
    "at_time_limit",
    "transparency",
}
TRANSPARENCIES = ("none", "robot-screen")  # what the participant's console shows of the robot
FORM_ITEM_KEYS = {"id", "text", "kind", "options", "min", "max", "required", "expect"}

Design = Literal["within", "between"]


def lab_learners() -> tuple[str, ...]:
    """The learners a condition may name: those a person can teach (``teachable_by_person``),
    from the learner registry, so a learner registered later is a condition too."""
    from svfb.learners import learners_where

    return learners_where(lambda config: config.teachable_by_person())


class ProtocolError(ConfigError):
    """A protocol file that cannot be used; the message names the file, line and key."""


@dataclass(frozen=True)
class Condition:
    """One way of teaching the robot: a learner on a task, with a signal kind and a pace."""

    id: str
    learner: str
    state_space: str
    take_picture: bool
    signal: str = "gesture"
    pace: str = "teacher"
    task: str | None = None
    task_kwargs: dict[str, Any] = field(default_factory=dict)
    starts: int = 0  # a non-sorting task's named starts (the console's `start` choices)
    grounding: str = "feedback"  # strokes and camera only: how a signal's meaning is learned
    instructions: str = ""  # shown as the condition starts
    time_limit: float | None = None  # minutes of teaching, from the condition's start
    at_time_limit: str = "end"
    presentations: int | None = None  # the practice round: its first N presentations only
    actions: int = 0  # the task's actions (a gesture palette needs one gesture for each)
    transparency: str = "none"  # of the robot, in the participant's console (svfb.teach.audience)

    @property
    def task_key(self) -> tuple[str, str]:
        """What the task is: its spec and arguments (empty for the sorting task)."""
        if self.sorting:
            return ("", "")
        return (str(self.task), repr(sorted(self.task_kwargs.items())))

    @property
    def sorting(self) -> bool:
        """Whether this condition teaches the sorting task (its objects are presented)."""
        return self.task is None or self.task.startswith("sorting:")


@dataclass(frozen=True)
class Protocol:
    """A whole study, as read from its file."""

    name: str
    title: str
    seed: int
    gestures: int
    design: Design
    conditions: tuple[Condition, ...]
    orders: tuple[tuple[int, ...], ...]  # object presentation orders
    presentations: dict[str, int]  # presentations of each object, per state space
    consent: str  # the text agreed to; with CAMERA_CONSENT after it if the camera is used
    instructions: str
    after_each_condition: tuple[str, ...]  # questionnaire ids
    at_end: tuple[str, ...]
    questionnaires: dict[str, Questionnaire]
    completion_redirect: str | None
    text: str  # the file's text, stored with the study so its data explain themselves
    participant_param: str | None = (
        None  # the study link's URL parameter holding the participant id
    )
    study_param: str | None = None  # the study link's parameters of a crowdsourcing platform's
    session_param: str | None = None  # study and session ids, stored with the participant
    decline_redirect: str | None = None
    timeout_redirect: str | None = None
    abandon_after: float | None = None  # minutes from joining; then the participant's row frees
    free_choice: bool = False  # the participant picks what to present; deviations are flagged
    practice: Condition | None = None  # a round before the conditions, not counted
    debrief: str = ""
    forms: dict[str, Form] = field(default_factory=dict)
    # Everything asked, questionnaires and forms, in the order the participant meets it.
    asked_at_start: tuple[str, ...] = ()
    asked_after_each: tuple[str, ...] = ()
    asked_at_end: tuple[str, ...] = ()
    folder: str | None = None  # the protocol file's folder: relative module: paths start there

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def order_count(self) -> int:
        """How many presentation orders participants are balanced over: the object orders,
        or one where no condition sorts (each then draws its starts' order from its index)."""
        return len(self.orders) or 1

    def condition(self, condition_id: str) -> Condition:
        for condition in self.conditions:
            if condition.id == condition_id:
                return condition
        raise KeyError(condition_id)

    def schedule(self, condition: Condition, order_index: int) -> list[int]:
        """The presentations of ``condition`` (or of the practice round) under order ``order_index``."""
        full = self._schedule(condition, order_index)
        return full if condition.presentations is None else full[: condition.presentations]

    def _schedule(self, condition: Condition, order_index: int) -> list[int]:
        """The objects (or a non-sorting task's named starts) a participant is shown, in order,
        under ``condition`` with order ``order_index``.

        The orders are of the six sorting objects; a non-sorting task's starts come in a
        seeded random order of their own, drawn from the study seed, the condition and the
        order index, so each order index always sees the same sequence.
        """
        if condition.sorting:
            return list(self.orders[order_index]) * self.presentations.get(condition.state_space, 1)
        rng = random.Random(f"{self.seed}:{condition.id}:{order_index}")
        starts = list(range(condition.starts))
        result: list[int] = []
        for _ in range(self.presentations.get("start", 1)):
            rng.shuffle(starts)
            result += starts
        return result


def load_protocol(path: str | Path) -> Protocol:
    """Read and check a protocol file; raise :class:`ProtocolError` on the first problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProtocolError(f"{path}: no such protocol file") from None
    except IsADirectoryError:
        raise ProtocolError(f"{path} is a directory, not a protocol file") from None
    except UnicodeDecodeError as error:
        raise ProtocolError(f"{path}: not UTF-8 text ({error.reason})") from None
    except OSError as error:
        raise ProtocolError(f"{path}: cannot read it ({error.strerror})") from None
    return parse_protocol(text, str(path), path.resolve().parent)


def parse_protocol(
    text: str, source: str = "protocol", folder: str | Path | None = None
) -> Protocol:
    """Check the text of a protocol file; ``source`` names it in error messages.

    A ``module:`` task spec's relative path is taken from ``folder``, the protocol file's
    own folder (without one, from the working folder).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        match = re.search(r"\(at line (\d+), column \d+\)", message)
        line = match.group(1) if match else "1"
        reason = message[: match.start()].strip() if match else message
        raise ProtocolError(f"{source}:{line}: not valid TOML: {reason}") from None
    reader = _Reader(data, key_lines(text), source, None if folder is None else Path(folder))
    return reader.protocol(text)


class _Reader:
    """Walks the parsed file, checking each key; errors carry the key's path and line."""

    def __init__(
        self, data: dict[str, Any], positions: dict, source: str, folder: Path | None = None
    ) -> None:
        self.data = data
        self.positions = positions
        self.source = source
        self.folder = folder
        self.transparency: str | None = "none"  # the study's (from [study]), conditions' default

    def fail(self, path: tuple[str | int, ...], message: str) -> ProtocolError:
        line = line_of(self.positions, path)
        name = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path).lstrip(".")
        where = f"{name}: " if name else ""
        return ProtocolError(f"{self.source}:{line}: {where}{message}")

    def table(self, path: tuple[str | int, ...], value: Any, known: set[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"must be a table, got {_kind(value)}")
        for key in value:
            if key not in known:
                raise self.fail(
                    (*path, key), f"unknown key; expected one of {', '.join(sorted(known))}"
                )
        return value

    def get(
        self, table: dict, path: tuple, key: str, kind: type | tuple, default: Any = ...
    ) -> Any:  # a value parsed from TOML, of one of ``kind``
        if key not in table:
            if default is ...:
                raise self.fail(path, f"missing key {key!r}")
            return default
        value = table[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        # A TOML boolean is a Python int; it is not an integer setting.
        if (isinstance(value, bool) and bool not in kinds) or not isinstance(value, kinds):
            raise self.fail((*path, key), f"must be {_names(kinds)}, got {_kind(value)}")
        return value

    @overload
    def choice(
        self,
        table: dict,
        path: tuple,
        key: str,
        choices: tuple[str, ...],
        default: str | EllipsisType = ...,
    ) -> str: ...

    @overload
    def choice(
        self, table: dict, path: tuple, key: str, choices: tuple[str, ...], default: None
    ) -> str | None: ...

    def choice(
        self,
        table: dict,
        path: tuple,
        key: str,
        choices: tuple[str, ...],
        default: str | EllipsisType | None = ...,
    ) -> str | None:
        value = self.get(table, path, key, str, default)
        if key not in table:
            return value
        if value not in choices:
            raise self.fail((*path, key), f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def protocol(self, text: str) -> Protocol:
        root = self.table(
            (),
            self.data,
            {
                "study",
                "design",
                "presentation",
                "conditions",
                "consent",
                "instructions",
                "questionnaires",
                "likert",
                "form",
                "practice",
                "debrief",
            },
        )
        study = self.table(
            ("study",),
            self.get(root, (), "study", dict),
            {
                "name",
                "title",
                "seed",
                "gestures",
                "completion_redirect",
                "participant_param",
                "study_param",
                "session_param",
                "decline_redirect",
                "timeout_redirect",
                "abandon_after",
                "transparency",
            },
        )
        name = self.get(study, ("study",), "name", str)
        if not _ID.fullmatch(name):
            raise self.fail(
                ("study", "name"),
                "must be 1-40 lowercase letters, digits, '-' or '_', starting with a letter or digit",
            )
        seed = self.get(study, ("study",), "seed", int, 0)
        if seed < 0:
            raise self.fail(("study", "seed"), f"must be 0 or more, got {seed}")
        gestures = self.get(study, ("study",), "gestures", int, 10)
        if not 1 <= gestures <= MAX_GESTURES:
            raise self.fail(
                ("study", "gestures"), f"must be between 1 and {MAX_GESTURES}, got {gestures}"
            )
        redirects = {
            key: self.redirect(study, key)
            for key in ("completion_redirect", "decline_redirect", "timeout_redirect")
        }
        params = {
            key: self.url_parameter(study, key)
            for key in ("participant_param", "study_param", "session_param")
        }
        # Each names its own parameter of the study link, beside the link's own token.
        named: dict[str, str] = {}
        for key, value in params.items():
            if value is None:
                continue
            if value == "token":
                raise self.fail(("study", key), "'token' is the study link's own parameter")
            if value in named:
                raise self.fail(("study", key), f"{value!r} is already {named[value]}")
            named[value] = key
        abandon_after = self.get(study, ("study",), "abandon_after", (int, float), None)
        if abandon_after is not None and not 0 < abandon_after <= 60 * 24 * 30:
            raise self.fail(
                ("study", "abandon_after"),
                f"must be minutes above 0 (at most 30 days), got {abandon_after}",
            )
        design_table = self.table(("design",), self.get(root, (), "design", dict), {"kind"})
        design = cast(
            Literal["within", "between"],
            self.choice(design_table, ("design",), "kind", DESIGNS),
        )
        # The study's transparency is every condition's that names none of its own.
        self.transparency = self.choice(study, ("study",), "transparency", TRANSPARENCIES, "none")
        conditions = self.conditions(root)
        practice = self.practice(root)
        orders, presentations, free_choice = self.presentation(root, conditions)
        for condition in (*conditions, *([practice] if practice is not None else [])):
            self.check_gestures(condition, gestures)
        consent = self.text_table(root, "consent")
        if any(c.signal == "camera" for c in (*conditions, *([practice] if practice else []))):
            consent = f"{consent}\n\n{CAMERA_CONSENT}"
        instructions = self.text_table(root, "instructions")
        debrief = self.text_table(root, "debrief") if "debrief" in root else ""
        questionnaires = dict(BUILT_IN)
        questionnaires.update(self.likert(root))
        forms = self.forms(root, questionnaires)
        at_start, asked_after, asked_end = self.schedule(root, questionnaires, forms)
        after = tuple(q for q in asked_after if q in questionnaires)
        at_end = tuple(q for q in asked_end if q in questionnaires)
        return Protocol(
            name=name,
            title=self.title(study, ("study",), name),
            seed=seed,
            gestures=gestures,
            design=design,
            conditions=conditions,
            orders=orders,
            presentations=presentations,
            consent=consent,
            instructions=instructions,
            after_each_condition=after,
            at_end=at_end,
            questionnaires={q: questionnaires[q] for q in (*after, *at_end)},
            completion_redirect=redirects["completion_redirect"],
            text=text,
            participant_param=params["participant_param"],
            study_param=params["study_param"],
            session_param=params["session_param"],
            decline_redirect=redirects["decline_redirect"],
            timeout_redirect=redirects["timeout_redirect"],
            abandon_after=None if abandon_after is None else float(abandon_after),
            free_choice=free_choice,
            practice=practice,
            debrief=debrief,
            forms={f: forms[f] for f in (*at_start, *asked_after, *asked_end) if f in forms},
            asked_at_start=at_start,
            asked_after_each=asked_after,
            asked_at_end=asked_end,
            folder=None if self.folder is None else str(self.folder),
        )

    def redirect(self, study: dict, key: str) -> str | None:
        value = self.get(study, ("study",), key, str, None)
        if value is None:
            return None
        if not re.match(r"https?://", value):
            raise self.fail(("study", key), f"must be an http(s) URL, got {value!r}")
        # Only these are filled in; any other {name} would reach the platform as written,
        # and a participant sent there is not credited.
        filled = ("{code}", "{participant}") if key == "completion_redirect" else ("{participant}",)
        for placeholder in re.findall(r"\{[^{}]*\}", value):
            if placeholder not in filled:
                raise self.fail(
                    ("study", key),
                    f"{placeholder} is not filled in; only "
                    + (" and ".join(filled) + " are" if len(filled) > 1 else f"{filled[0]} is"),
                )
        return value

    def url_parameter(self, study: dict, key: str) -> str | None:
        value = self.get(study, ("study",), key, str, None)
        if value is not None and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", value):
            raise self.fail(
                ("study", key),
                f"must be a URL parameter name (letters, digits, '_'), got {value!r}",
            )
        return value

    def check_gestures(self, condition: Condition, gestures: int) -> None:
        """A palette with fewer gestures than the task has actions cannot guide every action."""
        if condition.signal != "gesture" or not _uses_guidance(condition.learner):
            return
        actions = condition.actions
        if gestures < actions:
            raise self.fail(
                ("study", "gestures"),
                f"{gestures} gestures cannot guide the {actions} actions of condition "
                f"{condition.id!r} (its learner takes guidance): give at least {actions}",
            )

    def conditions(self, root: dict) -> tuple[Condition, ...]:
        entries = self.get(root, (), "conditions", list)
        if not entries:
            raise self.fail(("conditions",), "needs at least one [[conditions]] table")
        result: list[Condition] = []
        for i, entry in enumerate(entries):
            path: tuple[str | int, ...] = ("conditions", i)
            entry = self.table(path, entry, CONDITION_KEYS)
            condition_id = self.get(entry, path, "id", str)
            if not _ID.fullmatch(condition_id):
                raise self.fail(
                    (*path, "id"),
                    "must be 1-40 lowercase letters, digits, '-' or '_', starting with a letter or digit",
                )
            if any(c.id == condition_id for c in result):
                raise self.fail((*path, "id"), f"condition {condition_id!r} is defined twice")
            result.append(self.condition(path, entry, condition_id))
        return tuple(result)

    def practice(self, root: dict) -> Condition | None:
        """The practice round: a condition of its own, taught before the others and not counted."""
        if "practice" not in root:
            return None
        path: tuple[str | int, ...] = ("practice",)
        entry = self.table(path, root["practice"], (CONDITION_KEYS - {"id"}) | {"presentations"})
        condition = self.condition(path, entry, "practice")
        count = self.get(entry, path, "presentations", int, 2)
        if not 1 <= count <= 20:
            raise self.fail((*path, "presentations"), f"must be 1 to 20, got {count}")
        return dataclasses.replace(condition, presentations=count)

    def condition(self, path: tuple[str | int, ...], entry: dict, condition_id: str) -> Condition:
        """One condition's keys (a [[conditions]] entry or the [practice] table)."""
        task = self.task_spec(self.get(entry, path, "task", str, None))
        state_space = self.choice(entry, path, "state_space", STATE_SPACES, None)
        picture = self.get(entry, path, "take_picture", bool, None)
        task_kwargs = self.get(entry, path, "task_kwargs", dict, {})
        starts = 0
        if task is not None and not task.startswith("sorting:"):
            starts, actions = self.named_starts(path, task, task_kwargs)
            if state_space is not None or picture is not None:
                raise self.fail(
                    (*path, "task"),
                    f"{task} is not the sorting task: state_space/take_picture do not apply",
                )
            state_space, picture = "large", True  # unused: the session's task is the spec
        elif task is not None:
            match = re.fullmatch(r"sorting:(small|large)(-picture)?", task)
            if not match or task_kwargs:
                raise self.fail(
                    (*path, "task"),
                    f"the sorting task is sorting:small, sorting:large, sorting:small-picture or sorting:large-picture, without task_kwargs, got {task!r}",
                )
            spec_space, spec_picture = match.group(1), match.group(2) is not None
            if state_space not in (None, spec_space) or picture not in (None, spec_picture):
                raise self.fail(
                    (*path, "task"),
                    f"{task} contradicts state_space/take_picture of the same condition",
                )
            state_space, picture = spec_space, spec_picture
        if state_space is None:
            raise self.fail(path, "missing key 'state_space' (or 'task')")
        if task is None or task.startswith("sorting:"):
            actions = _sorting_actions(state_space, True if picture is None else picture)
        signal = self.choice(entry, path, "signal", SIGNAL_KINDS, "gesture")
        grounding = self.choice(entry, path, "grounding", GROUNDINGS, "feedback")
        if "grounding" in entry and signal not in RAW_SIGNALS:
            raise self.fail((*path, "grounding"), 'applies only to signal = "strokes" or "camera"')
        time_limit = self.get(entry, path, "time_limit", (int, float), None)
        if time_limit is not None and not 0 < time_limit <= 600:
            raise self.fail(
                (*path, "time_limit"), f"must be minutes above 0 (at most 600), got {time_limit}"
            )
        at_limit = self.choice(entry, path, "at_time_limit", AT_TIME_LIMIT, "end")
        if "at_time_limit" in entry and time_limit is None:
            raise self.fail((*path, "at_time_limit"), "needs a time_limit")
        instructions = self.get(entry, path, "instructions", str, "").strip()
        transparency = self.choice(entry, path, "transparency", TRANSPARENCIES, self.transparency)
        return Condition(
            id=condition_id,
            learner=self.choice(entry, path, "learner", lab_learners()),
            state_space=state_space,
            take_picture=True if picture is None else picture,
            signal=signal,
            pace=self.choice(entry, path, "pace", PACES, "teacher"),
            task=task,
            task_kwargs=dict(task_kwargs),
            starts=starts,
            grounding=grounding,
            instructions=instructions,
            time_limit=None if time_limit is None else float(time_limit),
            at_time_limit=at_limit,
            actions=actions,
            transparency=str(transparency),
        )

    def task_spec(self, task: str | None) -> str | None:
        """``task`` with a ``module:`` file's relative path taken from the protocol's folder
        (made absolute, so the study's sessions load the same file from any folder)."""
        from svfb.tasks.specs import absolute_spec

        if task is None or not task.startswith("module:"):
            return task
        path_text, sep, attribute = task.removeprefix("module:").rpartition(":")
        if not sep or not path_text or self.folder is None or Path(path_text).is_absolute():
            return absolute_spec(task)
        return f"module:{(self.folder / path_text).resolve()}:{attribute}"

    def named_starts(
        self, path: tuple[str | int, ...], task: str, kwargs: dict[str, Any]
    ) -> tuple[int, int]:
        """How many named starts the task ``task`` offers, and its actions; it must load, draw
        every state a trial can reach (as the console will), and offer some starts."""
        from svfb.errors import UserError
        from svfb.tasks.specs import load_task_spec
        from svfb.tasks.views import task_view

        try:
            view = task_view(load_task_spec(task, kwargs), task, kwargs)
            view.check()
        except UserError as error:
            # The error names the spec already, or the task by its name; say it once.
            said = str(error)
            raise self.fail(
                (*path, "task"),
                f"cannot load it: {said}" if task in said else f"cannot load {task!r}: {said}",
            ) from None
        if not view.named_starts:
            raise self.fail(
                (*path, "task"),
                f"{task} has too many start states to name; the lab presents named starts",
            )
        return len(view.named_starts), view.task.n_actions

    def presentation(
        self, root: dict, conditions: tuple[Condition, ...]
    ) -> tuple[tuple[tuple[int, ...], ...], dict[str, int], bool]:
        table = self.table(
            ("presentation",),
            self.get(root, (), "presentation", dict),
            {"orders", "per_object", "free_choice"},
        )
        free_choice = self.get(table, ("presentation",), "free_choice", bool, False)
        # The orders are of the six sorting objects: needed only where a condition sorts.
        sorting = any(c.sorting for c in conditions)
        orders = self.get(table, ("presentation",), "orders", list, ... if sorting else [])
        if sorting and not orders:
            raise self.fail(("presentation", "orders"), "needs at least one order")
        checked: list[tuple[int, ...]] = []
        for i, order in enumerate(orders):
            if (
                not isinstance(order, list)
                or any(not isinstance(o, int) or isinstance(o, bool) for o in order)
                or sorted(order) != list(range(N_OBJECTS))
            ):
                raise self.fail(
                    ("presentation", "orders"),
                    f"order {i + 1} must list each object 0..{N_OBJECTS - 1} once, got {order!r}",
                )
            checked.append(tuple(order))
        per_object = self.table(
            ("presentation", "per_object"),
            self.get(table, ("presentation",), "per_object", dict),
            {*STATE_SPACES, "start"},
        )
        presentations: dict[str, int] = {}
        # "start": rounds of a non-sorting task's named starts, present only where one is used.
        other_task = any(not c.sorting for c in conditions)
        for space in (*STATE_SPACES, "start"):
            if space == "start" and not (other_task or space in per_object):
                continue
            used = any(c.sorting and c.state_space == space for c in conditions)
            count = self.get(
                per_object, ("presentation", "per_object"), space, int, ... if used else 1
            )
            if not 1 <= count <= 20:
                raise self.fail(
                    ("presentation", "per_object", space), f"must be 1 to 20, got {count}"
                )
            presentations[space] = count
        return tuple(checked), presentations, free_choice

    def text_table(self, root: dict, name: str) -> str:
        table = self.table((name,), self.get(root, (), name, dict), {"text"})
        text = self.get(table, (name,), "text", str)
        if not text.strip():
            raise self.fail((name, "text"), "must not be empty")
        return text.strip()

    def title(self, entry: dict, path: tuple[str | int, ...], default: str) -> str:
        """A study's or questionnaire's title: a heading of the participant's page, never blank."""
        title = self.get(entry, path, "title", str, default)
        if not title.strip():
            raise self.fail((*path, "title"), f"must not be empty (left out, it is {default!r})")
        return title.strip()

    def likert(self, root: dict) -> dict[str, Questionnaire]:
        scales: dict[str, Questionnaire] = {}
        for i, entry in enumerate(self.get(root, (), "likert", list, [])):
            path: tuple[str | int, ...] = ("likert", i)
            entry = self.table(path, entry, {"id", "title", "points", "anchors", "items"})
            scale_id = self.get(entry, path, "id", str)
            if not _ID.fullmatch(scale_id):
                raise self.fail((*path, "id"), "must be 1-40 lowercase letters, digits, '-' or '_'")
            if scale_id in BUILT_IN or scale_id in scales:
                raise self.fail((*path, "id"), f"questionnaire {scale_id!r} already exists")
            points = self.get(entry, path, "points", int, 7)
            if not 2 <= points <= 11:
                raise self.fail((*path, "points"), f"must be 2 to 11, got {points}")
            anchors = self.get(
                entry, path, "anchors", list, ["Strongly disagree", "Strongly agree"]
            )
            # A blank anchor leaves one end of the scale unnamed on the participant's page.
            if len(anchors) != 2 or not all(isinstance(a, str) and a.strip() for a in anchors):
                raise self.fail(
                    (*path, "anchors"), "must be two non-empty strings: the lowest and highest"
                )
            items: list[LikertItem] = []
            raw_items = self.get(entry, path, "items", list)
            if not raw_items:
                raise self.fail((*path, "items"), "needs at least one item")
            for j, raw in enumerate(raw_items):
                item_path = (*path, "items")
                if not isinstance(raw, dict) or set(raw) - {"id", "text", "reverse"}:
                    raise self.fail(
                        item_path,
                        f"item {j + 1} must be a table with id, text and optionally reverse",
                    )
                item_id, item_text = raw.get("id"), raw.get("text")
                reverse = raw.get("reverse", False)
                if not isinstance(item_id, str) or not _ID.fullmatch(item_id):
                    raise self.fail(item_path, f"item {j + 1} needs an id of lowercase letters")
                if any(it.id == item_id for it in items):
                    raise self.fail(item_path, f"item id {item_id!r} is used twice")
                if not isinstance(item_text, str) or not item_text.strip():
                    raise self.fail(item_path, f"item {j + 1} needs a text")
                if not isinstance(reverse, bool):
                    raise self.fail(item_path, f"item {j + 1}: reverse must be true or false")
                items.append(LikertItem(item_id, item_text.strip(), reverse))
            scales[scale_id] = LikertScale(
                id=scale_id,
                title=self.title(entry, path, scale_id),
                items=tuple(items),
                low=1,
                high=points,
                points=points,
                anchors=(anchors[0], anchors[1]),
            )
        return scales

    def forms(self, root: dict, questionnaires: dict[str, Questionnaire]) -> dict[str, Form]:
        """The [[form]] tables: demographics, free text, attention checks; answered, not scored."""
        forms: dict[str, Form] = {}
        for i, entry in enumerate(self.get(root, (), "form", list, [])):
            path: tuple[str | int, ...] = ("form", i)
            entry = self.table(path, entry, {"id", "title", "items"})
            form_id = self.get(entry, path, "id", str)
            if not _ID.fullmatch(form_id):
                raise self.fail((*path, "id"), "must be 1-40 lowercase letters, digits, '-' or '_'")
            if form_id in questionnaires or form_id in forms:
                raise self.fail((*path, "id"), f"questionnaire {form_id!r} already exists")
            raw_items = self.get(entry, path, "items", list)
            if not raw_items:
                raise self.fail((*path, "items"), "needs at least one item")
            items: list[FormItem] = []
            for j, raw in enumerate(raw_items):
                item = self.form_item((*path, "items"), j, raw)
                if any(other.id == item.id for other in items):
                    raise self.fail((*path, "items"), f"item id {item.id!r} is used twice")
                items.append(item)
            forms[form_id] = Form(form_id, self.title(entry, path, form_id), tuple(items))
        return forms

    def form_item(self, path: tuple[str | int, ...], j: int, raw: Any) -> FormItem:
        where = f"item {j + 1}"
        if not isinstance(raw, dict) or set(raw) - FORM_ITEM_KEYS:
            raise self.fail(path, f"{where} must be a table of {', '.join(sorted(FORM_ITEM_KEYS))}")
        item_id, text, kind = raw.get("id"), raw.get("text"), raw.get("kind", "text")
        if not isinstance(item_id, str) or not _ID.fullmatch(item_id):
            raise self.fail(path, f"{where} needs an id of lowercase letters, digits, '-' or '_'")
        if not isinstance(text, str) or not text.strip():
            raise self.fail(path, f"{where} needs a text")
        if kind not in FORM_KINDS:
            raise self.fail(
                path, f"{where}: kind must be one of {', '.join(FORM_KINDS)}, got {kind!r}"
            )
        options = raw.get("options", [])
        if kind == "choice" and (
            not isinstance(options, list)
            or len(options) < 2
            or not all(isinstance(o, str) and o.strip() for o in options)
            or len(set(options)) != len(options)
        ):
            raise self.fail(path, f"{where}: a choice needs options, two or more different strings")
        if kind != "choice" and "options" in raw:
            raise self.fail(path, f'{where}: options apply only to kind = "choice"')
        low, high = raw.get("min"), raw.get("max")
        for name, bound in (("min", low), ("max", high)):
            if bound is not None and (
                kind != "number" or isinstance(bound, bool) or not isinstance(bound, int)
            ):
                raise self.fail(path, f'{where}: {name} is a whole number, for kind = "number"')
        if low is not None and high is not None and low > high:
            raise self.fail(path, f"{where}: min is above max")
        required = raw.get("required", True)
        if not isinstance(required, bool):
            raise self.fail(path, f"{where}: required must be true or false")
        expect = raw.get("expect")
        if expect is not None and (kind != "choice" or expect not in options):
            raise self.fail(path, f"{where}: expect (an attention check) names one of its options")
        return FormItem(
            id=item_id,
            text=text.strip(),
            kind=kind,
            options=tuple(options),
            low=low,
            high=high,
            required=required,
            expect=expect,
        )

    def schedule(
        self, root: dict, questionnaires: dict[str, Questionnaire], forms: dict[str, Form]
    ) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
        path = ("questionnaires",)
        table = self.table(
            path,
            self.get(root, (), "questionnaires", dict, {}),
            {"at_start", "after_each_condition", "at_end"},
        )
        result = []
        for key in ("at_start", "after_each_condition", "at_end"):
            names = self.get(table, path, key, list, [])
            known = forms if key == "at_start" else {**questionnaires, **forms}
            for name in names:
                if not isinstance(name, str) or name not in known:
                    raise self.fail(
                        (*path, key),
                        f"unknown form {name!r}: at_start lists [[form]] ids"
                        if key == "at_start"
                        else f"unknown questionnaire {name!r}; built in: {', '.join(BUILT_IN)}, or a [[likert]] or [[form]] id",
                    )
            if len(set(names)) != len(names):
                raise self.fail((*path, key), "lists a questionnaire twice")
            result.append(tuple(names))
        return result[0], result[1], result[2]


def _uses_guidance(learner: str) -> bool:
    """Whether the learner reads the palette's guidance (fb learns from feedback alone)."""
    from svfb.learners import LEARNERS

    return LEARNERS[learner].uses_guidance


def _sorting_actions(state_space: str, picture: bool) -> int:
    from svfb.tasks.sorting import make_sorting_task

    return make_sorting_task(condition=state_space, take_picture=picture).n_actions


_KIND_NAMES = {
    bool: "a boolean",
    int: "an integer",
    float: "a number",
    str: "a string",
    list: "an array",
    dict: "a table",
}


def _kind(value: Any) -> str:
    return _KIND_NAMES.get(type(value), type(value).__name__)


def _names(kinds: tuple) -> str:
    return " or ".join(_KIND_NAMES.get(k, k.__name__) for k in kinds)
