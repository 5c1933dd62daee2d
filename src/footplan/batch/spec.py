"""The sweep file: a base scenario and the parameters to vary, parsed once into frozen records.

A sweep file (TOML, YAML or JSON) holds::

    name = "speed-and-dual"          # optional; default: the file's stem
    mode = "grid"                    # optional: "grid" (default) or "zip"

    [base]                           # the scenario every run starts from, either a file …
    file = "../flat_1p2.toml"        # … relative to the sweep file,
    # generator = "rough"            # … or a generator: rough | stairs | slope, with its
    # steps = 8                      #     arguments (steps, seed and the keyword options of
    # seed = 1                       #     footplan.scenario.generators, e.g. cruise = 0.6)

    [[vary]]
    path = "steps[*].apex_velocity"  # a parameter path (footplan.batch.paths)
    values = [0.5, 0.7, 0.9]         # or range = [low, high, count]
                                     # or random = {low = 0.4, high = 1.0, count = 50, seed = 1}
    # apply = "scale"                # multiply the base value instead of replacing it
    # name = "speed"                 # the column's name (default: the path; path:scale)
    # group = "g"                    # entries of one group are zipped (see below)

What the value forms mean: ``values`` lists them; ``range = [low, high, count]`` is ``count``
evenly spaced values from ``low`` to ``high``, both included (``numpy.linspace``);
``random = {low, high, count, seed}`` draws ``count`` values with ``numpy.random.default_rng
(seed)``: uniform in [low, high) for a real field, whole numbers in [low, high] (both included)
for an integer one (``generator.seed``, ``generator.steps``).

The runs: a **grid** is the Cartesian product of the entries, the first entry varying slowest
(as ``itertools.product``): 3 apex velocities × 2 fractions = 6 runs, run 0 = (0.5, 0.1),
run 1 = (0.5, 0.2), run 2 = (0.7, 0.1) … ``mode = "zip"`` pairs the entries instead (all of
the same count n: n runs, run i takes the i-th value of each). Entries sharing a ``group`` are
zipped with each other and the groups crossed: two scaled paths that move together, crossed
with a speed.

Every run's number (0 … n − 1) and values follow from this record alone: the same file gives the
same runs on any machine, which is what lets a results directory be resumed.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np

from footplan.batch.paths import GENERATORS, ParamPath, Value, generator_arguments, resolve
from footplan.errors import ScenarioError, SweepError

MAX_RUNS = 10_000_000
TOP_KEYS = ("name", "mode", "base", "vary")
VARY_KEYS = ("path", "values", "range", "random", "apply", "name", "group")
RANDOM_KEYS = ("low", "high", "count", "seed")
Apply = Literal["set", "scale"]


@dataclass(frozen=True, kw_only=True)
class FileBase:
    """A base scenario read from ``file`` (``text``: as the sweep file names it), held as the
    JSON text of its mapping (a terrain grid file already read into it)."""

    file: Path
    text: str
    mapping_json: str

    def mapping(self) -> dict[str, Any]:
        """A fresh copy of the scenario mapping."""
        data: dict[str, Any] = json.loads(self.mapping_json)
        return data

    def canonical(self) -> dict[str, Any]:
        return {"file": self.text, "mapping_sha256": _sha256(self.mapping_json)}


@dataclass(frozen=True, kw_only=True)
class GeneratorBase:
    """A base scenario made by a generator (``rough``, ``stairs``, ``slope``) with ``arguments``
    (those given in ``[base]``; the others keep the generator's defaults)."""

    kind: str
    arguments: tuple[tuple[str, Value], ...]

    def mapping(self, overrides: Mapping[str, Value] | None = None) -> dict[str, Any]:
        """The generated scenario mapping, ``overrides`` replacing arguments."""
        return GENERATORS[self.kind](**(dict(self.arguments) | dict(overrides or {})))

    def argument(self, name: str, default: Value | None) -> Value | None:
        return dict(self.arguments).get(name, default)

    def canonical(self) -> dict[str, Any]:
        return {"generator": self.kind, "arguments": dict(self.arguments)}


Base = FileBase | GeneratorBase


@dataclass(frozen=True, kw_only=True)
class Parameter:
    """One ``[[vary]]`` entry: the ``path`` it varies, its results ``column``, whether its
    values replace the field (``"set"``) or multiply it (``"scale"``), its ``values`` (already
    expanded from ``values``/``range``/``random``), the ``group`` it is zipped in and the
    column's ``kind``: the field's type, "float" for a scale factor, and for a field of several
    forms the one its values share."""

    index: int
    path: ParamPath
    column: str
    apply: Apply
    values: tuple[Value, ...]
    group: int
    kind: str  # the column's type: float, int, bool or str


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A parsed sweep: its ``name``, the sweep file (``source``), the ``base`` scenario, the
    ``parameters`` in file order and the ``groups`` (positions in ``parameters``) whose
    Cartesian product is the set of runs (parameters of one group are zipped)."""

    name: str
    source: str
    base: Base
    parameters: tuple[Parameter, ...]
    groups: tuple[tuple[int, ...], ...]

    @property
    def group_sizes(self) -> tuple[int, ...]:
        return tuple(len(self.parameters[g[0]].values) for g in self.groups)

    @property
    def run_count(self) -> int:
        return math.prod(self.group_sizes)

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(p.column for p in self.parameters)

    def canonical(self) -> dict[str, Any]:
        """What defines the runs (not the name): base, parameters and their values, groups."""
        return {
            "base": self.base.canonical(),
            "parameters": [
                {
                    "column": p.column,
                    "path": p.path.text,
                    "apply": p.apply,
                    "values_sha256": _sha256(json.dumps(list(p.values))),
                    "count": len(p.values),
                }
                for p in self.parameters
            ],
            "groups": [list(g) for g in self.groups],
        }

    @cached_property
    def fingerprint(self) -> str:
        """SHA-256 of :meth:`canonical`: equal for two sweeps with the same runs."""
        return _sha256(json.dumps(self.canonical(), sort_keys=True))


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; every problem is one :class:`SweepError` naming the file
    and field (``base.file``, ``vary[1].range`` …) with a fix."""
    from footplan.io.scenario_file import SUFFIXES, read_mapping

    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise SweepError(
            f"unknown sweep file format '{p.suffix or '(no suffix)'}'",
            location=str(p),
            remedy="use a .toml, .yaml/.yml or .json file",
        )
    try:
        data = read_mapping(p)
    except ScenarioError as err:
        raise SweepError(err.message, remedy=err.remedy) from None
    return spec_from_dict(data, base_dir=p.parent, source=str(p), default_name=p.stem)


def spec_from_dict(
    data: Any, *, base_dir: Path, source: str = "sweep", default_name: str = "sweep"
) -> SweepSpec:
    """Check a parsed sweep mapping (see the module docstring); ``base.file`` is read relative
    to ``base_dir``; errors name ``source``."""
    if not isinstance(data, dict):
        raise SweepError("the sweep must be a table/mapping at the top level", location=source)
    _known_keys(data, TOP_KEYS, source, "")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise SweepError("must be a non-empty string", location=f"{source}: name")
    mode = data.get("mode", "grid")
    if mode not in ("grid", "zip"):
        raise SweepError(
            f"must be 'grid' or 'zip', not {mode!r}",
            location=f"{source}: mode",
            remedy="grid crosses the [[vary]] entries, zip pairs them",
        )
    base = _base(data.get("base"), base_dir=base_dir, source=source)
    entries = data.get("vary")
    if not isinstance(entries, list) or not entries:
        raise SweepError(
            "no [[vary]] entry: a sweep varies at least one parameter",
            location=source,
            remedy='add [[vary]] path = "steps[*].apex_velocity" values = [0.5, 0.7]',
        )
    generator = base.kind if isinstance(base, GeneratorBase) else None
    group_keys: list[str] = []
    drafts = []
    for i, entry in enumerate(entries):
        where = f"{source}: vary[{i}]"
        if not isinstance(entry, dict):
            raise SweepError("must be a table with a 'path' and its values", location=where)
        draft = _parameter(entry, index=i, where=where, generator=generator)
        if mode == "zip":
            if "group" in entry:
                raise SweepError(
                    "'group' has no meaning with mode = \"zip\" (every entry is zipped)",
                    location=f"{where}.group",
                    remedy='drop the group, or use mode = "grid" to cross the groups',
                )
            key = "zip"
        else:
            group = entry.get("group")
            if group is not None and (not isinstance(group, str) or not group):
                raise SweepError("must be a non-empty string", location=f"{where}.group")
            key = f"group:{group}" if group is not None else f"entry:{i}"
        if key not in group_keys:
            group_keys.append(key)
        drafts.append((draft, group_keys.index(key)))
    parameters = tuple(
        Parameter(
            index=d.index,
            path=d.path,
            column=d.column,
            apply=d.apply,
            values=d.values,
            group=g,
            kind=d.kind,
        )
        for d, g in drafts
    )
    groups = tuple(
        tuple(p for p, param in enumerate(parameters) if param.group == g)
        for g in range(len(group_keys))
    )
    _check_distinct(parameters, source)
    _check_group_counts(parameters, groups, source, mode)
    spec = SweepSpec(
        name=name.strip(), source=source, base=base, parameters=parameters, groups=groups
    )
    if spec.run_count > MAX_RUNS:
        raise SweepError(
            f"the sweep has {spec.run_count:,} runs, more than {MAX_RUNS:,}",
            location=source,
            remedy="split it into several sweeps (each with its own --out)",
        )
    from footplan.batch.expand import check_values

    check_values(spec)
    return spec


def _known_keys(table: Mapping[str, Any], known: tuple[str, ...], source: str, at: str) -> None:
    import difflib

    for key in table:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.5)
            raise SweepError(
                f"unknown key {key!r}",
                location=f"{source}: {at}{key}",
                remedy=f"did you mean {at}{close[0]}?"
                if close
                else f"the keys here are {', '.join(known)}",
            )


def _base(table: Any, *, base_dir: Path, source: str) -> Base:
    where = f"{source}: base"
    if not isinstance(table, dict):
        raise SweepError(
            "missing [base]: the scenario every run starts from",
            location=source,
            remedy='add [base] file = "scenario.toml" (relative to the sweep file), or '
            '[base] generator = "rough", steps = 8, seed = 1',
        )
    if ("file" in table) == ("generator" in table):
        raise SweepError(
            "give one of 'file' (a scenario file) or 'generator' (rough, stairs, slope)",
            location=where,
        )
    if "file" in table:
        _known_keys(table, ("file",), source, "base.")
        return _file_base(table["file"], base_dir=base_dir, where=f"{where}.file")
    kind = table["generator"]
    if kind not in GENERATORS:
        raise SweepError(
            f"unknown generator {kind!r}",
            location=f"{where}.generator",
            remedy=f"use one of {', '.join(GENERATORS)}",
        )
    arguments = generator_arguments(kind)
    _known_keys(table, ("generator", *arguments), source, "base.")
    given: list[tuple[str, Value]] = []
    for key, value in table.items():
        if key == "generator":
            continue
        path = resolve(f"generator.{key}", where=f"{where}.{key}", generator=kind)
        given.append((key, _coerce(value, path.kind, f"{where}.{key}")))
    return GeneratorBase(kind=kind, arguments=tuple(given))


def _file_base(name: Any, *, base_dir: Path, where: str) -> FileBase:
    from footplan.io.scenario_file import read_scenario_mapping

    if not isinstance(name, str) or not name:
        raise SweepError("must be the name of a scenario file", location=where)
    file = (base_dir / name).resolve()
    try:
        data = read_scenario_mapping(file)
    except ScenarioError as err:
        raise SweepError(
            err.message,
            location=where,
            remedy=err.remedy or f"the path is relative to the sweep file's folder {base_dir}",
        ) from None
    return FileBase(file=file, text=name, mapping_json=json.dumps(data, sort_keys=True))


@dataclass(frozen=True)
class _Draft:
    index: int
    path: ParamPath
    column: str
    apply: Apply
    values: tuple[Value, ...]
    kind: str


def _parameter(entry: dict[str, Any], *, index: int, where: str, generator: str | None) -> _Draft:
    _known_keys(entry, VARY_KEYS, where.split(": ")[0], f"vary[{index}].")
    text = entry.get("path")
    if not isinstance(text, str):
        raise SweepError(
            "needs a 'path' (a string such as \"steps[*].apex_velocity\")", location=where
        )
    path = resolve(text, where=f"{where}.path", generator=generator)
    apply = entry.get("apply", "set")
    if apply not in ("set", "scale"):
        raise SweepError(
            f"must be 'set' or 'scale', not {apply!r}",
            location=f"{where}.apply",
            remedy="set replaces the field's value, scale multiplies it",
        )
    if apply == "scale" and path.kind != "float":
        raise SweepError(
            f"{text} is a {path.kind} field: only a real-valued field can be scaled",
            location=f"{where}.apply",
            remedy='drop apply = "scale" and give the values themselves',
        )
    forms = [k for k in ("values", "range", "random") if k in entry]
    if len(forms) != 1:
        raise SweepError(
            "give exactly one of 'values', 'range' or 'random'"
            + (f" (not {' and '.join(forms)})" if forms else ""),
            location=where,
            remedy="values = [0.5, 0.7], range = [0.5, 0.9, 5] or "
            "random = {low = 0.5, high = 0.9, count = 20, seed = 1}",
        )
    kind: str = "float" if apply == "scale" else path.kind
    form = forms[0]
    if kind == "any" and form != "values":
        kind = "float"  # a range or draws of a field of several forms: numbers
    at = f"{where}.{form}"
    if form == "values":
        values = _values(entry["values"], kind, at)
    elif form == "range":
        values = _range(entry["range"], kind, at)
    else:
        values = _random(entry["random"], kind, at, where.split(": ")[0], index=index)
    if path.choices:
        bad = [v for v in values if v not in path.choices]
        if bad:
            raise SweepError(
                f"{bad[0]!r} is not one of {', '.join(map(repr, path.choices))}",
                location=at,
            )
    if kind == "any":
        kind = _common_kind(values, f"{where}.values", text)
    column = entry.get("name", text if apply == "set" else f"{text}:scale")
    if not isinstance(column, str) or not column.strip():
        raise SweepError("must be a non-empty string", location=f"{where}.name")
    return _Draft(
        index=index, path=path, column=column.strip(), apply=apply, values=values, kind=kind
    )


def _common_kind(values: tuple[Value, ...], where: str, text: str) -> str:
    """The one kind of the values given for a field of several forms (reals for numbers)."""
    kinds = {
        "bool" if isinstance(v, bool) else "str" if isinstance(v, str) else "float" for v in values
    }
    if len(kinds) > 1:
        raise SweepError(
            f"{text} takes several forms, but one entry's values must share one "
            f"(here {' and '.join(sorted(kinds))})",
            location=where,
            remedy="split them into two sweeps, or give only numbers (or only text)",
        )
    return kinds.pop()


def _coerce(value: Any, kind: str, where: str) -> Value:
    """A value of a field of ``kind``: reals accept whole numbers, integers whole reals; a field
    of several forms (``"any"``) takes text, true/false or a finite number (as a real)."""
    if kind == "any":
        if isinstance(value, bool | str):
            return value
        kind = "float"
    if kind == "bool":
        if isinstance(value, bool):
            return value
    elif kind == "str":
        if isinstance(value, str):
            return value
    elif isinstance(value, bool):
        pass
    elif isinstance(value, int | float):
        if not math.isfinite(value):
            raise SweepError(f"{value!r} is not a finite number", location=where)
        if kind == "float":
            return float(value)
        if float(value).is_integer():
            return int(value)
        raise SweepError(
            f"{value!r} is not a whole number (this field is an integer)", location=where
        )
    names = {"float": "a number", "int": "a whole number", "bool": "true or false", "str": "text"}
    raise SweepError(f"{value!r} is not {names[kind]}", location=where)


def _values(values: Any, kind: str, where: str) -> tuple[Value, ...]:
    if not isinstance(values, list) or not values:
        raise SweepError("must be a non-empty list of values", location=where)
    return tuple(_coerce(v, kind, f"{where}[{i}]") for i, v in enumerate(values))


def _count(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SweepError(f"the count {value!r} is not a whole number", location=where)
    if not float(value).is_integer():
        raise SweepError(f"the count {value!r} is not a whole number", location=where)
    if value < 1:
        raise SweepError(
            f"the count is {int(value)}: the range is empty",
            location=where,
            remedy="give a count of at least 1",
        )
    return int(value)


def _range(spec: Any, kind: str, where: str) -> tuple[Value, ...]:
    if kind not in ("float", "int"):
        raise SweepError(f"a range needs a numeric field (this one is {kind})", location=where)
    if not isinstance(spec, list) or len(spec) != 3:
        raise SweepError(
            "must be [low, high, count]", location=where, remedy="e.g. range = [0.5, 0.9, 5]"
        )
    low = float(_coerce(spec[0], "float", f"{where}[0]"))
    high = float(_coerce(spec[1], "float", f"{where}[1]"))
    count = _count(spec[2], f"{where}[2]")
    if high < low:
        raise SweepError(
            f"high {high:g} is below low {low:g}: the range is empty",
            location=where,
            remedy=f"range = [{high:g}, {low:g}, {count}]",
        )
    if count == 1 and high != low:
        raise SweepError(
            f"one value cannot span [{low:g}, {high:g}]",
            location=where,
            remedy=f"values = [{low:g}], or a count of at least 2",
        )
    grid = np.linspace(low, high, count)
    if kind == "int":
        if not all(float(v).is_integer() for v in grid):
            whole = int(high - low) + 1 if float(high - low).is_integer() else None
            raise SweepError(
                f"this field takes whole numbers, and [{low:g}, {high:g}] in {count} values "
                f"gives {grid[1]:g}",
                location=where,
                remedy=f"range = [{low:g}, {high:g}, {whole}] (step 1)"
                if whole
                else "give whole low and high values",
            )
        return tuple(int(v) for v in grid)
    return tuple(float(v) for v in grid)


def _random(spec: Any, kind: str, where: str, source: str, *, index: int) -> tuple[Value, ...]:
    if kind not in ("float", "int"):
        raise SweepError(f"random draws need a numeric field (this one is {kind})", location=where)
    if not isinstance(spec, dict):
        raise SweepError(
            "must be a table {low, high, count, seed}",
            location=where,
            remedy="e.g. random = {low = 0.5, high = 0.9, count = 20, seed = 1}",
        )
    _known_keys(spec, RANDOM_KEYS, source, f"vary[{index}].random.")
    missing = [k for k in RANDOM_KEYS if k not in spec]
    if missing:
        raise SweepError(
            f"needs {', '.join(missing)}"
            + (" (a seed makes the draws reproducible)" if "seed" in missing else ""),
            location=where,
        )
    low = float(_coerce(spec["low"], "float", f"{where}.low"))
    high = float(_coerce(spec["high"], "float", f"{where}.high"))
    count = _count(spec["count"], f"{where}.count")
    seed = _coerce(spec["seed"], "int", f"{where}.seed")
    assert isinstance(seed, int)
    if seed < 0:
        raise SweepError(f"the seed {seed} is negative", location=f"{where}.seed")
    rng = np.random.default_rng(seed)
    if kind == "int":
        if not (low.is_integer() and high.is_integer()):
            raise SweepError("low and high must be whole numbers for this field", location=where)
        if high < low:
            raise SweepError(f"high {high:g} is below low {low:g}: nothing to draw", location=where)
        return tuple(int(v) for v in rng.integers(int(low), int(high), size=count, endpoint=True))
    if not high > low:
        raise SweepError(
            f"high {high:g} must be above low {low:g}: nothing to draw",
            location=where,
            remedy="for a single value, use values = [low]",
        )
    return tuple(float(v) for v in rng.uniform(low, high, size=count))


def _check_distinct(parameters: tuple[Parameter, ...], source: str) -> None:
    """No two entries write the same field, and no two columns share a name."""
    for j, b in enumerate(parameters):
        for a in parameters[:j]:
            if a.column == b.column:
                raise SweepError(
                    f"the column {b.column!r} is also vary[{a.index}]'s",
                    location=f"{source}: vary[{b.index}]",
                    remedy="give one of them another 'name'",
                )
            if _overlap(a.path, b.path):
                raise SweepError(
                    f"{b.path.text} writes the same field as vary[{a.index}] ({a.path.text})",
                    location=f"{source}: vary[{b.index}].path",
                    remedy="vary each field in one entry only",
                )


def _overlap(a: ParamPath, b: ParamPath) -> bool:
    if len(a.parts) != len(b.parts):
        return False
    return all(
        p == q or (isinstance(p, int | None) and isinstance(q, int | None) and None in (p, q))
        for p, q in zip(a.parts, b.parts, strict=True)
    )


def _check_group_counts(
    parameters: tuple[Parameter, ...], groups: tuple[tuple[int, ...], ...], source: str, mode: str
) -> None:
    for group in groups:
        counts = {parameters[i].index: len(parameters[i].values) for i in group}
        if len(set(counts.values())) > 1:
            what = 'mode = "zip" pairs' if mode == "zip" else "a group zips"
            listed = ", ".join(f"vary[{i}] has {n}" for i, n in counts.items())
            raise SweepError(
                f"{what} values one to one, but the counts differ: {listed}",
                location=source,
                remedy="give every zipped entry the same number of values",
            )
