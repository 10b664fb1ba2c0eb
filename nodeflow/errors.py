"""Error types and exit codes shared by the loader, the schedulers and the CLI.

Every error a user can cause is reported as text that names what is wrong and
where (file:line, node id, port, parameter, timestamp); the CLI turns these
into messages and exit codes, never tracebacks.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass

EXIT_OK = 0
EXIT_RUNTIME = 1
EXIT_INVALID = 2
EXIT_PARTIAL = 3
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class Location:
    """Where in a graph file something was written (1-based line)."""

    file: str
    line: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}" if self.line else self.file


@dataclass(frozen=True)
class Problem:
    """One validation problem: where, which node/port/param, what, and a hint."""

    location: Location
    message: str
    node: str | None = None
    field: str | None = None
    hint: str | None = None

    def __str__(self) -> str:
        subject = []
        if self.node:
            subject.append(f"node '{self.node}'")
        if self.field:
            subject.append(self.field)
        head = f"{self.location}: " + (" ".join(subject) + ": " if subject else "")
        tail = f" ({self.hint})" if self.hint else ""
        return head + self.message + tail


class NodeflowError(Exception):
    """Base of the errors the CLI reports as plain messages."""

    exit_code = EXIT_RUNTIME


class GraphInvalid(NodeflowError):
    """A graph (file, overrides, inputs) has one or more problems; all are listed."""

    exit_code = EXIT_INVALID

    def __init__(self, problems: Iterable[Problem]):
        self.problems = sorted(problems, key=lambda p: (p.location.file.startswith("<"),
                                                        p.location.file, p.location.line or 0))
        n = len(self.problems)
        lines = "\n".join(f"  {p}" for p in self.problems)
        super().__init__(f"{n} problem{'s' if n != 1 else ''} in the graph:\n{lines}")


class UsageError(NodeflowError):
    """The command line asks for something that cannot be (a bad option, a missing extra): exit 2."""

    exit_code = EXIT_INVALID


class UserError(NodeflowError):
    """An expected condition a node reports as a message (no face, unreadable file).

    Nodes raise it (or a subclass with its own ``exit_code``) for failures that
    are about the input, not about the code, so the CLI prints the message alone.
    """


_MESSAGE_ERRORS: list[type[BaseException]] = [UserError]


def report_as_message(error: type[BaseException]) -> type[BaseException]:
    """Declare that ``error`` (and its subclasses) is about the user's input.

    Node packages call it for their libraries' own error classes (plain
    ``ValueError`` subclasses that know nothing of the framework); nodes and
    the CLI then report such an error as its message alone, with exit code 1
    (or the error's ``exit_code``), instead of as an internal error.
    """
    if error not in _MESSAGE_ERRORS:
        _MESSAGE_ERRORS.append(error)
    return error


def is_message(exc: BaseException) -> bool:
    """Whether ``exc`` is reported as a plain message (see :func:`report_as_message`)."""
    return isinstance(exc, tuple(_MESSAGE_ERRORS))


class NodeFailed(NodeflowError):
    """A node raised while processing; carries the node id, its type and the timestamp."""

    def __init__(self, node_id: str, node_type: str, timestamp: int | None, cause: BaseException,
                 phase: str = "opening"):
        self.node_id = node_id
        self.node_type = node_type
        self.timestamp = timestamp
        self.cause = cause
        self.exit_code = getattr(cause, "exit_code", EXIT_RUNTIME)
        when = f"while {phase}" if timestamp is None else f"at timestamp {timestamp}"
        if is_message(cause):
            text = f"{cause} (node '{node_id}', {node_type}, {when})"
        else:
            text = f"node '{node_id}' ({node_type}) failed {when}: {type(cause).__name__}: {cause}"
        super().__init__(text)


def suggest(name: str, candidates: Iterable[str]) -> str | None:
    """Return 'did you mean X?' for the closest candidate names, or None."""
    matches = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    if not matches:
        lowered = {c.lower(): c for c in candidates}
        if name.lower() in lowered:
            matches = [lowered[name.lower()]]
    if not matches:
        return None
    return "did you mean " + " or ".join(repr(m) for m in matches) + "?"
