"""What a replanned plan records about its making (``docs/method.md`` §11): the measured state
it starts from and what the replanning changed. ``plan.json`` uses these field names."""

from __future__ import annotations

from dataclasses import dataclass

ComState = tuple[float, float, float, float]  # (x, ẋ, y, ẏ): m, m/s, m, m/s

# the quantities an adjustment changes, with their units
ADJUSTMENT_UNITS = {
    "timing": "s",  # the dual-support length of the transition into ``step``
    "step_x": "m",  # the sagittal position of foothold ``step``
    "step_z": "m",  # its height, read from the terrain at the new x
    "apex_velocity": "m/s",  # the apex speed of ``step``
    "step_y": "m",  # foothold ``step`` held at a width bound: the correction spread over two
}


@dataclass(frozen=True, kw_only=True)
class ReplanOrigin:
    """Where a replanned plan starts: the measured CoM ``com_state`` = (x, ẋ, y, ẏ) at
    ``time_s`` (absolute, s) during the single support of ``step``; the request's ``horizon``
    (None: to the end of the walk), ``adjust`` order and ``contacts``; ``previous`` is the
    origin of the plan it was replanned from, when that was itself replanned."""

    time_s: float
    step: int
    com_state: ComState
    horizon: int | None
    adjust: tuple[str, ...]
    contacts: bool = True
    previous: ReplanOrigin | None = None


@dataclass(frozen=True, kw_only=True)
class Adjustment:
    """One planned quantity the measured state could not keep: ``kind`` (see
    :data:`ADJUSTMENT_UNITS`) of ``step`` changed from ``from_value`` to ``to_value``
    (``unit``)."""

    kind: str
    step: int
    from_value: float
    to_value: float
    unit: str

    def __str__(self) -> str:
        return (
            f"{self.kind} of step {self.step}: {self.from_value:.4f} → {self.to_value:.4f} "
            f"{self.unit}"
        )


def outcome(adjustments: tuple[Adjustment, ...]) -> str:
    """How a push was absorbed: ``"as planned"`` (only the times and the re-solved lateral
    placement changed), else the adjustment kinds used, joined by ``+`` (``step_z`` goes with
    ``step_x``; ``step_y`` reads ``lateral spread``)."""
    kinds: list[str] = []
    for a in adjustments:
        name = {"step_z": "step_x", "step_y": "lateral spread"}.get(a.kind, a.kind)
        if name not in kinds:
            kinds.append(name)
    return "+".join(kinds) if kinds else "as planned"
