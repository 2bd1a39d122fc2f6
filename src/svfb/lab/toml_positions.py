"""Line numbers of the keys and tables of a TOML file, which ``tomllib`` does not report.

The scanner follows TOML's lexical rules far enough to know where each key and table
header sits: strings (basic, literal, multi-line) and comments are skipped, and keys
inside arrays and inline tables are attributed to the key that holds them.
"""

from __future__ import annotations

import re

Path = tuple[str | int, ...]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def key_lines(text: str) -> dict[Path, int]:
    """Map each table, array-of-tables element and key path to the line (from 1) that defines it.

    Paths use table names and, for arrays of tables, element indices:
    ``("conditions", 1, "learner")`` is the ``learner`` key of the second ``[[conditions]]``.
    """
    positions: dict[Path, int] = {}
    array_counts: dict[Path, int] = {}
    array_tables: set[tuple[str, ...]] = set()
    current: Path = ()
    lines = _logical_lines(text)
    for number, line in lines:
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("[["):
            names = _parse_key(stripped[2:])[0]
            array_tables.add(tuple(names))
            parent = _resolve(names[:-1], array_tables, array_counts)
            slot = (*parent, names[-1])
            index = array_counts.get(slot, -1) + 1
            array_counts[slot] = index
            current = (*slot, index)
            positions.setdefault(slot, number)
            positions[current] = number
        elif stripped.startswith("["):
            names = _parse_key(stripped[1:])[0]
            current = _resolve(names, array_tables, array_counts)
            positions.setdefault(current, number)
        else:
            names, rest = _parse_key(stripped)
            if not names or not rest.lstrip().startswith("="):
                continue
            for depth in range(1, len(names) + 1):
                positions.setdefault((*current, *names[:depth]), number)
    return positions


def line_of(positions: dict[Path, int], path: Path) -> int:
    """The line of ``path``, or of its nearest enclosing key or table; 1 if none is known."""
    for length in range(len(path), 0, -1):
        if path[:length] in positions:
            return positions[path[:length]]
    return 1


def _resolve(
    names: list[str], array_tables: set[tuple[str, ...]], array_counts: dict[Path, int]
) -> Path:
    """A header's dotted names as a path: each array of tables it passes through gets its latest index."""
    path: list[str | int] = []
    for depth, name in enumerate(names):
        path.append(name)
        if tuple(names[: depth + 1]) in array_tables:
            path.append(max(array_counts.get(tuple(path), 0), 0))
    return tuple(path)


def _parse_key(text: str) -> tuple[list[str], str]:
    """A (dotted, possibly quoted) key at the start of ``text``, and what follows it."""
    names: list[str] = []
    rest = text.lstrip()
    while rest:
        if rest[0] in "\"'":
            quote = rest[0]
            end = rest.find(quote, 1)
            while quote == '"' and end > 0 and rest[end - 1] == "\\":
                end = rest.find(quote, end + 1)
            if end < 0:
                return names, rest
            names.append(rest[1:end])
            rest = rest[end + 1 :].lstrip()
        else:
            match = _BARE_KEY.match(rest)
            if not match:
                return names, rest
            names.append(match.group())
            rest = rest[match.end() :].lstrip()
        if rest.startswith("."):
            rest = rest[1:].lstrip()
        else:
            break
    return names, rest


def _logical_lines(text: str) -> list[tuple[int, str]]:
    """The lines that start a statement, with strings' and brackets' inner lines left out.

    A line that begins inside a multi-line string, array or inline table continues an
    earlier statement, so it can define no key or table of its own.
    """
    result: list[tuple[int, str]] = []
    depth = 0
    i, n, line_number = 0, len(text), 1
    line_start, at_statement = 0, True
    while i < n:
        ch = text[i]
        if ch == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        if ch == "\n":
            line_number += 1
            line_start = i + 1
            at_statement = depth == 0
            i += 1
            continue
        if at_statement and i == _first_non_blank(text, line_start):
            end = text.find("\n", line_start)
            result.append((line_number, text[line_start : n if end < 0 else end]))
            at_statement = False
        if ch in "\"'":
            delimiter = ch * 3 if text.startswith(ch * 3, i) else ch
            i, line_number, line_start = _past_string(
                text, i + len(delimiter), delimiter, line_number, line_start
            )
            continue
        if depth > 0 or not _is_header(text, line_start, i):
            if ch in "[{":
                depth += 1
            elif ch in "]}":
                depth = max(0, depth - 1)
        i += 1
    return result


def _past_string(
    text: str, i: int, delimiter: str, line_number: int, line_start: int
) -> tuple[int, int, int]:
    """Scan a string's body from ``i`` to just past its closing ``delimiter``.

    Returns that position, and the line number and line start as they stand there. An escaped
    newline (a basic string's line-ending backslash) counts as a line but starts none.
    """
    n = len(text)
    while i < n:
        ch = text[i]
        if delimiter in ('"', '"""') and ch == "\\":
            if text[i + 1 : i + 2] == "\n":
                line_number += 1
            i += 2
            continue
        if text.startswith(delimiter, i):
            i += len(delimiter)
            # A multi-line string may end with up to two extra quotes.
            while len(delimiter) == 3 and text[i : i + 1] == delimiter[0]:
                i += 1
            return i, line_number, line_start
        if ch == "\n":
            line_number += 1
            line_start = i + 1
        i += 1
    return i, line_number, line_start


def _first_non_blank(text: str, start: int) -> int:
    i = start
    while i < len(text) and text[i] in " \t":
        i += 1
    return i


def _is_header(text: str, line_start: int, i: int) -> bool:
    """Whether position ``i`` is within a table header line (its brackets are not arrays)."""
    first = _first_non_blank(text, line_start)
    if first >= len(text) or text[first] != "[":
        return False
    # A header's brackets come before any ``=`` on the line.
    return "=" not in text[first:i]
