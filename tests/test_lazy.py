"""``footplan.dynamics.lazy``: computed once per instance on first access, then read from the
instance (frozen dataclasses included), like ``functools.cached_property``."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from footplan.dynamics.lazy import lazy


@dataclass(frozen=True)
class _Frozen:
    value: int
    calls: list[int]

    @lazy
    def doubled(self) -> int:
        """Twice the value."""
        self.calls.append(1)
        return 2 * self.value

    @cached_property
    def reference(self) -> int:
        return 2 * self.value


def test_lazy_computes_once_per_instance() -> None:
    calls: list[int] = []
    a, b = _Frozen(3, calls), _Frozen(5, calls)
    assert a.doubled == 6 and a.doubled == 6 and b.doubled == 10
    assert len(calls) == 2
    assert a.__dict__["doubled"] == 6  # (stored on the instance, shadowing the descriptor)
    assert a.doubled == a.reference and b.doubled == b.reference
    assert isinstance(_Frozen.__dict__["doubled"], lazy)
    assert _Frozen.doubled.__doc__ == "Twice the value."  # type: ignore[attr-defined]
