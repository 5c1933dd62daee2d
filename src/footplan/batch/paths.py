"""Parameter paths: which scenario field a sweep varies, and how a value gets there.

A path names a field of the scenario file by its keys, dots between tables and brackets for
list positions, exactly as the file nests them:

* ``dual_support.fraction``, ``com_surface.auto.height``, ``terrain.lateral_slope`` — a field;
* ``steps[3].apex_velocity`` — the field of one list element (positions count from 0);
* ``steps[*].apex_velocity`` — the field of *every* element (every step gets the value);
* ``steps[0].normal[2]`` — a component of a vector;
* ``generator.seed``, ``generator.cruise`` — an argument of the generator that makes the base
  scenario (its seed, its step count ``generator.steps``, its keyword options); only when the
  sweep's ``[base]`` is a generator.

:func:`resolve` checks a path against the scenario schema (:mod:`footplan.scenario.schema`),
suggests the nearest valid path for a typo, and returns the :class:`ParamPath` with the field's
type; :func:`assign` writes a value (or multiplies the value there) into a scenario mapping.
"""

from __future__ import annotations

import difflib
import inspect
import re
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from footplan.errors import SweepError
from footplan.scenario.generators import lateral_slope, rough_blocks, stairs
from footplan.scenario.schema import ScenarioModel

# The generators a sweep's [base] can name, by their ``footplan generate`` kind.
GENERATORS: dict[str, Callable[..., dict[str, Any]]] = {
    "rough": rough_blocks,
    "stairs": stairs,
    "slope": lateral_slope,
}

Kind = Literal["float", "int", "bool", "str", "any"]  # "any": the schema checks the value
Part = str | int | None  # a key, a list position, or None for [*]
Value = float | int | bool | str

_TOKEN = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[(\*|\d+)\]")


@dataclass(frozen=True, kw_only=True)
class ParamPath:
    """A resolved path: its text, its parts (keys, positions, ``None`` for ``[*]``), whether it
    names a generator argument, the type of the field (``kind``, ``choices`` for a field with
    fixed names; ``"any"`` for a field of several forms, whose values the schema checks) and
    the schema's default (``None`` when the field has none)."""

    text: str
    parts: tuple[Part, ...]
    generator: bool
    kind: Kind
    choices: tuple[str, ...] = ()
    default: float | int | bool | str | None = None

    @property
    def option(self) -> str:
        """The generator argument a ``generator.<name>`` path names."""
        name = self.parts[1]
        assert self.generator and isinstance(name, str)
        return name


def parse(text: str, *, where: str) -> tuple[Part, ...]:
    """The parts of a path's text, or a :class:`SweepError` at ``where``."""
    parts: list[Part] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or (pos == 0 and m.group(0).startswith((".", "["))):
            raise SweepError(
                f"{text!r} is not a parameter path (at character {pos + 1})",
                location=where,
                remedy="write keys with dots and list positions in brackets, e.g. "
                "steps[*].apex_velocity or dual_support.fraction",
            )
        key, index = m.group(1), m.group(2)
        parts.append(key if key is not None else (None if index == "*" else int(index)))
        pos = m.end()
    if not parts:
        raise SweepError("the path is empty", location=where)
    return tuple(parts)


def _unwrap(annotation: Any) -> Any:
    """The type inside ``Annotated[...]`` and ``X | None``."""
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation = get_args(annotation)[0]
        elif origin in (Union, types.UnionType):
            args = [a for a in get_args(annotation) if a is not type(None)]
            if len(args) != 1:
                return annotation
            annotation = args[0]
        else:
            return annotation


def _leaf(annotation: Any) -> tuple[Kind, tuple[str, ...]] | None:
    """The kind (and fixed choices) of a scalar field type; ``None`` for anything else."""
    annotation = _unwrap(annotation)
    if annotation is Any:  # a field of several forms (com_surface.blend: "auto" or a width)
        return "any", ()
    if get_origin(annotation) is Literal:
        return "str", tuple(str(a) for a in get_args(annotation))
    for python, kind in ((bool, "bool"), (int, "int"), (float, "float"), (str, "str")):
        if annotation is python:
            return kind, ()  # type: ignore[return-value]
    return None


def _elements(annotation: Any) -> tuple[Any, int | None] | None:
    """The element type of a list or tuple type and its fixed length (``None``: any)."""
    annotation = _unwrap(annotation)
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is list and args:
        return args[0], None
    if origin is tuple and args:
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0], None
        if all(_unwrap(a) == _unwrap(args[0]) for a in args):
            return args[0], len(args)
    return None


def _model(annotation: Any) -> type[BaseModel] | None:
    annotation = _unwrap(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def scenario_paths(model: type[BaseModel] = ScenarioModel, prefix: str = "") -> list[str]:
    """Every path of a scalar field under ``model``, lists written ``[*]``."""
    out: list[str] = []
    for name, field in model.model_fields.items():
        out += _paths_of(field.annotation, f"{prefix}{name}")
    return out


def _paths_of(annotation: Any, text: str) -> list[str]:
    if _leaf(annotation) is not None:
        return [text]
    sub = _model(annotation)
    if sub is not None:
        return scenario_paths(sub, f"{text}.")
    elements = _elements(annotation)
    if elements is not None:
        return _paths_of(elements[0], f"{text}[*]")
    return []


def generator_arguments(kind: str) -> dict[str, inspect.Parameter]:
    """The arguments of a generator (``steps``, ``seed`` and its keyword options)."""
    return dict(inspect.signature(GENERATORS[kind], eval_str=True).parameters)


def generator_kind(annotation: Any) -> Kind:
    leaf = _leaf(annotation)
    assert leaf is not None, annotation
    return leaf[0]


def _unknown(text: str, candidates: list[str], where: str, detail: str = "") -> SweepError:
    """'unknown path …: did you mean …?' with the user's list positions kept."""
    stars = re.sub(r"\[\d+\]", "[*]", text)
    positions = re.findall(r"\[(?:\d+|\*)\]", text)
    close = difflib.get_close_matches(stars, candidates, n=1, cutoff=0.6)
    remedy = None
    if close:
        suggestion = close[0]
        if suggestion.count("[*]") == len(positions):
            for p in positions:
                suggestion = suggestion.replace("[*]", "\0" + p[1:-1] + "\1", 1)
            suggestion = suggestion.replace("\0", "[").replace("\1", "]")
        remedy = f"did you mean {suggestion}?"
    return SweepError(
        f"unknown path {text}{detail}",
        location=where,
        remedy=remedy or "see the scenario fields in README.md",
    )


def resolve(text: str, *, where: str, generator: str | None) -> ParamPath:
    """Check ``text`` against the scenario schema (or the arguments of the ``generator`` that
    makes the base scenario, for ``generator.…``); :class:`SweepError` naming ``where``."""
    parts = parse(text, where=where)
    if parts[0] == "generator":
        return _resolve_generator(text, parts, where=where, generator=generator)
    annotation: Any = ScenarioModel
    default: Any = None
    for i, part in enumerate(parts):
        model = _model(annotation)
        if isinstance(part, str):
            if model is None or part not in model.model_fields:
                raise _unknown(text, scenario_paths(), where)
            field = model.model_fields[part]
            annotation = field.annotation
            default = field.default
        else:
            elements = _elements(annotation)
            if elements is None:
                done = _text(parts[:i])
                raise SweepError(
                    f"{done} is not a list: drop the [{'*' if part is None else part}]",
                    location=where,
                )
            annotation, length = elements
            default = None
            if length is not None and isinstance(part, int) and part >= length:
                raise SweepError(
                    f"{_text(parts[:i])} has {length} components: position {part} is not one "
                    f"of them",
                    location=where,
                    remedy=f"use a position from 0 to {length - 1}",
                )
    leaf = _leaf(annotation)
    if leaf is None:
        below = [p for p in scenario_paths() if p.startswith(re.sub(r"\[\d+\]", "[*]", text))]
        example = f", e.g. {below[0]}" if below else ""
        raise SweepError(
            f"{text} is a table or a list, not a single value: vary one of its fields{example}",
            location=where,
        )
    kind, choices = leaf
    if default is PydanticUndefined or not isinstance(default, float | int | bool | str):
        default = None
    return ParamPath(
        text=text, parts=parts, generator=False, kind=kind, choices=choices, default=default
    )


def _resolve_generator(
    text: str, parts: tuple[Part, ...], *, where: str, generator: str | None
) -> ParamPath:
    if generator is None:
        raise SweepError(
            f"{text} varies the generator of the base scenario, but [base] names a file",
            location=where,
            remedy='make the base a generator ([base] generator = "rough", steps = 8, '
            "seed = 1), or vary a scenario field",
        )
    arguments = generator_arguments(generator)
    names = [f"generator.{n}" for n in arguments]
    if len(parts) != 2 or not isinstance(parts[1], str) or parts[1] not in arguments:
        raise _unknown(text, names, where, f" (the arguments of generator {generator!r})")
    argument = arguments[parts[1]]
    default = argument.default
    return ParamPath(
        text=text,
        parts=parts,
        generator=True,
        kind=generator_kind(argument.annotation),
        default=None if default is inspect.Parameter.empty else default,
    )


def _text(parts: tuple[Part, ...]) -> str:
    out = ""
    for p in parts:
        if isinstance(p, str):
            out += ("." if out else "") + p
        else:
            out += "[*]" if p is None else f"[{p}]"
    return out


class _Missing:
    """The marker for a field the mapping does not hold."""


MISSING = _Missing()


def assign(
    mapping: dict[str, Any], path: ParamPath, update: Callable[[Any], Any], *, where: str
) -> None:
    """Set the field ``path`` names in a scenario ``mapping`` to ``update(old)`` (``old`` is
    :data:`MISSING` where the mapping does not hold the field); missing tables on the way are
    created. Every element is set for ``[*]``. :class:`SweepError` naming ``where`` when the
    mapping does not have the list or position the path needs."""
    _assign(mapping, path.parts, update, done=(), where=where)


def _assign(
    node: Any,
    parts: tuple[Part, ...],
    update: Callable[[Any], Any],
    *,
    done: tuple[Part, ...],
    where: str,
) -> None:
    head, rest = parts[0], parts[1:]
    here = (*done, head)
    if isinstance(head, str):
        if not isinstance(node, dict):
            raise SweepError(f"{_text(done)} is not a table in the base scenario", location=where)
        if not rest:
            node[head] = update(node.get(head, MISSING))
            return
        if node.get(head) is None:
            if not isinstance(rest[0], str):
                raise SweepError(
                    f"the base scenario has no {_text(here)}: give it there to vary one of its "
                    "elements",
                    location=where,
                )
            node[head] = {}
        _assign(node[head], rest, update, done=here, where=where)
        return
    if not isinstance(node, list):
        raise SweepError(f"{_text(done)} is not a list in the base scenario", location=where)
    if head is not None and head >= len(node):
        raise SweepError(
            f"{_text(done)} has {len(node)} elements in the base scenario: there is no "
            f"{_text(here)}",
            location=where,
            remedy=f"use a position from 0 to {len(node) - 1}, or [*] for every element",
        )
    for i in range(len(node)) if head is None else (head,):
        if not rest:
            node[i] = update(node[i])
        else:
            _assign(node[i], rest, update, done=(*done, i), where=where)
