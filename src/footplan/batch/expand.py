"""Parameter expansion: a run's number → its parameter values → its scenario mapping.

Run numbers count the Cartesian product of the spec's groups in mixed radix, the first group
most significant (``itertools.product`` order); within a group every parameter takes the value
at the same position. A run's scenario is the base mapping (generated with the run's
``generator.…`` arguments, if the base is a generator) with every other parameter written at
its path: replaced (``apply = "set"``) or multiplied (``apply = "scale"``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from footplan.batch.paths import MISSING, Value, assign
from footplan.errors import FootplanDeprecationWarning, FootplanError, SweepError
from footplan.scenario.schema import scenario_from_dict

if TYPE_CHECKING:
    from footplan.batch.spec import Parameter, SweepSpec

MAX_CHECKED_VALUES = 64  # per parameter: its extremes and values spread between them


def group_positions(spec: SweepSpec, runs: Sequence[int]) -> np.ndarray:
    """Each run's position in each group, as a (len(runs), groups) integer array."""
    index = np.asarray(runs, dtype=np.int64)
    if index.size and (index.min() < 0 or index.max() >= spec.run_count):
        raise IndexError(f"run numbers must lie in [0, {spec.run_count})")
    return np.stack(np.unravel_index(index, spec.group_sizes), axis=-1).reshape(
        len(index), len(spec.groups)
    )


def run_values(spec: SweepSpec, run: int) -> tuple[Value, ...]:
    """The value of every parameter (in spec order) in run ``run``."""
    positions = group_positions(spec, [run])[0]
    return tuple(p.values[int(positions[p.group])] for p in spec.parameters)


def parameter_columns(spec: SweepSpec, runs: Sequence[int]) -> dict[str, list[Value]]:
    """The parameter values of ``runs``, column by column (named as the spec's columns)."""
    positions = group_positions(spec, runs)
    return {p.column: [p.values[int(i)] for i in positions[:, p.group]] for p in spec.parameters}


def scenario_mapping(
    spec: SweepSpec, values: Sequence[Value | None], *, where: str
) -> dict[str, Any]:
    """The scenario mapping with ``values[i]`` applied for parameter i (``None``: leave it as
    in the base); :class:`SweepError` naming ``where`` if a path does not fit the base."""
    from footplan.batch.spec import GeneratorBase

    params = list(zip(spec.parameters, values, strict=True))
    base = spec.base
    if isinstance(base, GeneratorBase):
        overrides: dict[str, Value] = {}
        for p, v in params:
            if v is not None and p.path.generator:
                old = base.argument(p.path.option, p.path.default)
                overrides[p.path.option] = _updated(p, v, old, where=where)
        mapping = base.mapping(overrides)
    else:
        mapping = base.mapping()
    for p, v in params:
        if v is not None and not p.path.generator:
            assign(mapping, p.path, _Update(p, v, where), where=where)
    return mapping


@dataclass(frozen=True)
class _Update:
    """The new value of a field: the parameter's (set), or the old one times it (scale)."""

    parameter: Parameter
    value: Value
    where: str

    def __call__(self, old: Any) -> Value:
        return _updated(self.parameter, self.value, old, where=self.where)


def _updated(p: Parameter, value: Value, old: Any, *, where: str) -> Value:
    if p.apply == "set":
        return value
    if old is MISSING or old is None:
        old = p.path.default
    if isinstance(old, bool) or not isinstance(old, int | float):
        raise SweepError(
            f"{p.path.text} has no value in the base scenario to scale",
            location=where,
            remedy='give it a value in the base scenario, or use apply = "set"',
        )
    assert isinstance(value, float)
    return old * value


def run_mapping(spec: SweepSpec, run: int) -> dict[str, Any]:
    """The scenario mapping of run ``run``."""
    return scenario_mapping(spec, run_values(spec, run), where=f"run {run}")


def check_values(spec: SweepSpec) -> None:
    """The base scenario is valid, and so is it with each parameter's values applied one
    parameter at a time (every value, or for more than 64 distinct values their extremes and
    62 spread between them): a mistyped value is a :class:`SweepError` before any run."""
    none: list[Value | None] = [None] * len(spec.parameters)
    _validate(spec, none, where=f"{spec.source}: base", what="the base scenario")
    for i, p in enumerate(spec.parameters):
        for value in _checked_values(p.values):
            values = list(none)
            values[i] = value
            where = f"{spec.source}: vary[{p.index}]"
            _validate(spec, values, where=where, what=f"with {p.path.text} = {value!r}")


def _checked_values(values: tuple[Value, ...]) -> list[Value]:
    distinct = sorted(set(values), key=lambda v: (str(type(v)), v))
    if len(distinct) <= MAX_CHECKED_VALUES:
        return distinct
    picks = np.linspace(0, len(distinct) - 1, MAX_CHECKED_VALUES).round().astype(int)
    return [distinct[int(i)] for i in sorted(set(picks))]


def _validate(spec: SweepSpec, values: list[Value | None], *, where: str, what: str) -> None:
    try:
        mapping = scenario_mapping(spec, values, where=where)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FootplanDeprecationWarning)
            scenario_from_dict(mapping, source=what)
    except SweepError:
        raise
    except FootplanError as err:
        lines = err.message.splitlines()  # "what: 2 invalid fields:" and one line per field
        text = (
            lines[0] if len(lines) == 1 else f"{what}: " + "; ".join(x.strip() for x in lines[1:])
        )
        raise SweepError(text, location=where, remedy=err.remedy) from None
    except (TypeError, ValueError) as err:  # a generator refusing its arguments
        raise SweepError(f"{what}: {err}", location=where) from None
