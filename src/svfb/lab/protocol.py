"""A user study's protocol file (TOML): its conditions, design, presentations and questionnaires.

:func:`load_protocol` reads and checks a file into a :class:`Protocol`; every problem is
a :class:`ProtocolError` that names the key and the line it is on.
"""

from __future__ import annotations

import hashlib
import random
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from svfb.errors import ConfigError
from svfb.lab.questionnaires import BUILT_IN, LikertItem, LikertScale, Questionnaire
from svfb.lab.toml_positions import key_lines, line_of

STATE_SPACES = ("small", "large")
SIGNAL_KINDS = ("gesture",)  # the console's gesture palette; a stroke pad will be one more
PACES = ("teacher", "timed")
DESIGNS = ("within", "between")
N_OBJECTS = 6
MAX_GESTURES = 24  # symbols the console's palette can draw
_ID = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")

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
    consent: str
    instructions: str
    after_each_condition: tuple[str, ...]  # questionnaire ids
    at_end: tuple[str, ...]
    questionnaires: dict[str, Questionnaire]
    completion_redirect: str | None
    text: str  # the file's text, stored with the study so its data explain themselves
    participant_param: str | None = (
        None  # the study link's URL parameter holding the participant id
    )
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
        """The objects (or a non-sorting task's named starts) a participant is shown, in order,
        under ``condition`` with order ``order_index``.

        The orders are of the six sorting objects; a non-sorting task's starts come in a
        seeded random order of their own, drawn from the study seed, the condition and the
        order index, so each order index always sees the same sequence.
        """
        if condition.sorting:
            return list(self.orders[order_index]) * self.presentations[condition.state_space]
        rng = random.Random(f"{self.seed}:{condition.id}:{order_index}")
        starts = list(range(condition.starts))
        result: list[int] = []
        for _ in range(self.presentations["start"]):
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

    def get(self, table: dict, path: tuple, key: str, kind: type | tuple, default: Any = ...):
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

    def choice(self, table: dict, path: tuple, key: str, choices: tuple[str, ...], default=...):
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
            },
        )
        study = self.table(
            ("study",),
            self.get(root, (), "study", dict),
            {"name", "title", "seed", "gestures", "completion_redirect", "participant_param"},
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
        redirect = self.get(study, ("study",), "completion_redirect", str, None)
        if redirect is not None and not re.match(r"https?://", redirect):
            raise self.fail(
                ("study", "completion_redirect"), f"must be an http(s) URL, got {redirect!r}"
            )
        participant_param = self.get(study, ("study",), "participant_param", str, None)
        if participant_param is not None and not re.fullmatch(
            r"[A-Za-z_][A-Za-z0-9_]{0,39}", participant_param
        ):
            raise self.fail(
                ("study", "participant_param"),
                f"must be a URL parameter name (letters, digits, '_'), got {participant_param!r}",
            )
        design_table = self.table(("design",), self.get(root, (), "design", dict), {"kind"})
        design = self.choice(design_table, ("design",), "kind", DESIGNS)
        conditions = self.conditions(root)
        orders, presentations = self.presentation(root, conditions)
        consent = self.text_table(root, "consent")
        instructions = self.text_table(root, "instructions")
        questionnaires = dict(BUILT_IN)
        questionnaires.update(self.likert(root))
        after, at_end = self.schedule(root, questionnaires)
        return Protocol(
            name=name,
            title=self.get(study, ("study",), "title", str, name),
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
            completion_redirect=redirect,
            text=text,
            participant_param=participant_param,
            folder=None if self.folder is None else str(self.folder),
        )

    def conditions(self, root: dict) -> tuple[Condition, ...]:
        entries = self.get(root, (), "conditions", list)
        if not entries:
            raise self.fail(("conditions",), "needs at least one [[conditions]] table")
        known = {
            "id",
            "learner",
            "state_space",
            "take_picture",
            "signal",
            "pace",
            "task",
            "task_kwargs",
        }
        result: list[Condition] = []
        for i, entry in enumerate(entries):
            path: tuple[str | int, ...] = ("conditions", i)
            entry = self.table(path, entry, known)
            condition_id = self.get(entry, path, "id", str)
            if not _ID.fullmatch(condition_id):
                raise self.fail(
                    (*path, "id"),
                    "must be 1-40 lowercase letters, digits, '-' or '_', starting with a letter or digit",
                )
            if any(c.id == condition_id for c in result):
                raise self.fail((*path, "id"), f"condition {condition_id!r} is defined twice")
            task = self.task_spec(self.get(entry, path, "task", str, None))
            state_space = self.choice(entry, path, "state_space", STATE_SPACES, None)
            picture = self.get(entry, path, "take_picture", bool, None)
            task_kwargs = self.get(entry, path, "task_kwargs", dict, {})
            starts = 0
            if task is not None and not task.startswith("sorting:"):
                starts = self.named_starts(path, task, task_kwargs)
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
            result.append(
                Condition(
                    id=condition_id,
                    learner=self.choice(entry, path, "learner", lab_learners()),
                    state_space=state_space,
                    take_picture=True if picture is None else picture,
                    signal=self.choice(entry, path, "signal", SIGNAL_KINDS, "gesture"),
                    pace=self.choice(entry, path, "pace", PACES, "teacher"),
                    task=task,
                    task_kwargs=dict(task_kwargs),
                    starts=starts,
                )
            )
        return tuple(result)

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

    def named_starts(self, path: tuple[str | int, ...], task: str, kwargs: dict[str, Any]) -> int:
        """How many named starts the task ``task`` offers; it must load, draw every state a
        trial can reach (as the console will), and offer some starts."""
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
        return len(view.named_starts)

    def presentation(
        self, root: dict, conditions: tuple[Condition, ...]
    ) -> tuple[tuple[tuple[int, ...], ...], dict[str, int]]:
        table = self.table(
            ("presentation",),
            self.get(root, (), "presentation", dict),
            {"orders", "per_object"},
        )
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
        return tuple(checked), presentations

    def text_table(self, root: dict, name: str) -> str:
        table = self.table((name,), self.get(root, (), name, dict), {"text"})
        text = self.get(table, (name,), "text", str)
        if not text.strip():
            raise self.fail((name, "text"), "must not be empty")
        return text.strip()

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
            if len(anchors) != 2 or not all(isinstance(a, str) for a in anchors):
                raise self.fail((*path, "anchors"), "must be two strings: the lowest and highest")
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
                title=self.get(entry, path, "title", str, scale_id),
                items=tuple(items),
                low=1,
                high=points,
                points=points,
                anchors=(anchors[0], anchors[1]),
            )
        return scales

    def schedule(
        self, root: dict, questionnaires: dict[str, Questionnaire]
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        path = ("questionnaires",)
        table = self.table(
            path, self.get(root, (), "questionnaires", dict, {}), {"after_each_condition", "at_end"}
        )
        result = []
        for key in ("after_each_condition", "at_end"):
            names = self.get(table, path, key, list, [])
            for name in names:
                if not isinstance(name, str) or name not in questionnaires:
                    raise self.fail(
                        (*path, key),
                        f"unknown questionnaire {name!r}; built in: {', '.join(BUILT_IN)}, or a [[likert]] id",
                    )
            if len(set(names)) != len(names):
                raise self.fail((*path, key), "lists a questionnaire twice")
            result.append(tuple(names))
        return result[0], result[1]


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
