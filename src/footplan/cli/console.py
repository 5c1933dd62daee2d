"""The command line's two consoles and the one way text reaches them (shared by every module
of :mod:`footplan.cli`).

User text — a scenario name, an unknown key, a field value, a file name, an ``--out`` path,
any message that quotes them — is data, never markup. Every message is printed by
:func:`say` (or :func:`error`, :func:`warn`, :func:`fail`), which assembles a
:class:`rich.text.Text` from fixed styled labels (:class:`Label`) and plain parts: rich then
interprets no markup (``[/x]`` or ``[bold]`` in a name is printed as written, never raises
``MarkupError`` nor drops text), no emoji code and no highlighting in them. Control characters
in the parts (ESC, NUL, CR, the other C0 and C1 codes, DEL, Unicode bidi overrides and line
separators) are shown escaped, ``\\x1b`` or ``\\u202e`` (:func:`shown`), so that nothing a
file or the command line holds reaches the terminal raw. Rich tables take :func:`cell` texts.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import typer
from rich.console import Console
from rich.text import Text

from footplan.errors import FootplanError

out_console = Console()
err_console = Console(stderr=True, soft_wrap=True)

# C0 (tab and newline are handled by ``shown``), DEL, C1, and the Unicode format characters
# that reorder or break lines: ALM, LRM/RLM, LRE…RLO, LRI…PDI, the line/paragraph separators.
_CONTROLS = r"\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069"
_UNSAFE = re.compile(f"[{_CONTROLS}]")
_UNSAFE_OR_LAYOUT = re.compile(rf"[\t\n{_CONTROLS}]")


def _escaped(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def shown(value: object, *, layout: bool = False) -> str:
    """``str(value)`` with every control character written as an escape (``\\x1b``,
    ``\\u202e``). With ``layout``, newlines and tabs are kept (the line breaks of a composed
    message, such as one error per field); without, they are escaped too (a name, a path)."""
    return (_UNSAFE if layout else _UNSAFE_OR_LAYOUT).sub(_escaped, str(value))


@dataclass(frozen=True)
class Label:
    """A fixed piece of the program's own text with its rich style (``"error:"`` in bold red);
    the only styled part of a message."""

    text: str
    style: str


ERROR = Label("error:", "bold red")
INFEASIBLE = Label("infeasible plan:", "bold red")
FIX = Label("fix:", "bold")
WARNING = Label("warning:", "bold yellow")
OK = Label("ok", "green")


def text(*parts: object, layout: bool = False) -> Text:
    """One line (or message) of :class:`Label` parts and plain parts: every other part is
    ``str()``-ed and :func:`shown` (``layout``: newlines and tabs kept), never markup."""
    out = Text()
    for part in parts:
        if isinstance(part, Label):
            out.append(part.text, style=part.style)
        else:
            out.append(shown(part, layout=layout))
    return out


def cell(value: object) -> Text:
    """A table cell or title holding user text (a rich table renders ``str`` as markup)."""
    return text(value)


def say(*parts: object, console: Console | None = None, layout: bool = False) -> None:
    """Print one message (:func:`text` of ``parts``) on ``console`` (default: stdout), not
    wrapped by rich (a long path stays whole: the terminal wraps it)."""
    (console or out_console).print(text(*parts, layout=layout), soft_wrap=True)


def error(message: str, *, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr; the exit to raise (default code 2, invalid input)."""
    say(ERROR, " ", message, console=err_console, layout=True)
    return typer.Exit(code)


def warn(message: str) -> None:
    """Print ``warning: message`` on stderr."""
    say(WARNING, " ", message, console=err_console, layout=True)


def fail(err: FootplanError) -> typer.Exit:
    """Print a footplan error (and its remedy) without a traceback; exit with its code
    (1 infeasible plan, 2 invalid input). The message, its location and the remedy are text,
    whatever file names, keys or values they quote."""
    kind = INFEASIBLE if err.exit_code == 1 else ERROR
    say(kind, " ", err.message, console=err_console, layout=True)
    if err.remedy:
        say(FIX, " ", err.remedy, console=err_console, layout=True)
    return typer.Exit(err.exit_code)
