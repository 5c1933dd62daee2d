"""The error hierarchy of footplan.

Every error a user can cause derives from :class:`FootplanError`. Two families map to the
CLI exit codes:

* :class:`ScenarioError` — the input is invalid (a file that cannot be read, a field with a
  wrong value). Exit code 2.
* :class:`InfeasiblePlanError` — the input is valid but no motion satisfies it (the phase
  curves of two steps do not cross, the pendulum height is not positive, a foot would have to
  go outside its step-width bounds...). Exit code 1.

Each error carries the step it concerns (when there is one) and a ``remedy``: what would fix
it, computed from the dynamics where possible (for example the apex-velocity interval for
which the transition exists).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal


def round_up(value: float, digits: int = 4) -> str:
    """``value`` printed with ``digits`` decimals, rounded towards +∞ (from its shortest
    repr, which reads back as the same float): a printed lower bound ("at least …") that still
    holds when applied as printed."""
    return _rounded(value, digits, ROUND_CEILING)


def round_down(value: float, digits: int = 4) -> str:
    """``value`` printed with ``digits`` decimals, rounded towards −∞: a printed upper bound
    ("at most …") that still holds when applied as printed."""
    return _rounded(value, digits, ROUND_FLOOR)


def _rounded(value: float, digits: int, rounding: str) -> str:
    if not math.isfinite(value):
        return str(value)
    q = Decimal(repr(float(value))).quantize(Decimal(1).scaleb(-digits), rounding=rounding)
    return f"{q:.{digits}f}" if q != 0 else f"{0:.{digits}f}"


@dataclass(frozen=True)
class SchemaLimit:
    """The bounds the scenario schema (:mod:`footplan.scenario.schema`) puts on a field;
    ``*_open``: the bound itself is not allowed (gt / lt)."""

    low: float | None
    high: float | None
    low_open: bool = False
    high_open: bool = False

    def admits(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return self.high is None or (value >= self.high if self.high_open else value <= self.high)


# the schema's limits on the fields remedies suggest values for (tests/test_remedies.py checks
# them against the schema): a remedy outside them is not offered
SCHEMA_LIMITS: dict[str, SchemaLimit] = {
    "friction": SchemaLimit(0.0, 10.0, low_open=True),
    "steps[].apex_velocity": SchemaLimit(1e-3, 20.0),
    "lateral.min_step_width": SchemaLimit(-1.0, 5.0),
    "lateral.max_step_width": SchemaLimit(0.0, 5.0, low_open=True),
    "lateral.max_com_speed_y": SchemaLimit(0.0, None, low_open=True),
    "swing.max_speed": SchemaLimit(0.0, 50.0, low_open=True),
    "legs.max_length": SchemaLimit(0.0, 10.0, low_open=True),
    "legs.min_length": SchemaLimit(0.0, 10.0),
    "dual_support.duration_s": SchemaLimit(0.0, 10.0, low_open=True),
    "com_surface.min_clearance": SchemaLimit(0.0, 5.0),
}


def beyond_schema(field: str, value: str | float) -> str | None:
    """None if the schema admits ``value`` (as printed) for ``field`` (a key of
    ``SCHEMA_LIMITS``), else the sentence that says which limit blocks it."""
    limit = SCHEMA_LIMITS[field]
    if limit.admits(float(value)):
        return None
    if limit.high is not None and float(value) >= limit.high:
        word = "below" if limit.high_open else "at most"
        return (
            f"{field} = {value} is not possible: the scenario schema allows {word} {limit.high:g}"
        )
    word = "above" if limit.low_open else "at least"
    return f"{field} = {value} is not possible: the scenario schema allows {word} {limit.low:g}"


def inside(interval: tuple[float, float], field: str, *, digits: int = 4) -> tuple[str, str] | None:
    """The open interval (low, high) for ``field`` as printed, rounded inwards at ``digits``
    decimals (a printed end that equals the exact end moves one unit inwards) and cut to the
    schema's limits (:data:`SCHEMA_LIMITS`): every value strictly between the printed ends is
    inside both. None when nothing is left."""
    low, high = interval
    limit = SCHEMA_LIMITS.get(field)
    if limit is not None:
        if limit.low is not None:
            low = max(low, limit.low)
        if limit.high is not None:
            high = min(high, limit.high)
    unit = 10.0**-digits
    lo_text, hi_text = round_up(low, digits), round_down(high, digits)
    lo = float(lo_text) if float(lo_text) > low else float(lo_text) + unit
    hi = float(hi_text) if float(hi_text) < high else float(hi_text) - unit
    lo_text, hi_text = f"{lo:.{digits}f}", f"{hi:.{digits}f}"
    if not float(lo_text) < float(hi_text):
        return None
    return lo_text, hi_text


class FootplanError(Exception):
    """Root of all footplan errors."""

    exit_code: int = 1

    def __init__(self, message: str, *, remedy: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.remedy = remedy

    def __str__(self) -> str:
        if self.remedy:
            return f"{self.message}\n  fix: {self.remedy}"
        return self.message


class FootplanDeprecationWarning(FutureWarning):
    """A scenario uses a name that still works but will be removed (shown to users: the CLI
    prints it as one ``warning:`` line)."""


class ScenarioError(FootplanError):
    """The scenario (file or dictionary) is invalid. ``location`` names the file and field."""

    exit_code = 2

    def __init__(
        self, message: str, *, location: str | None = None, remedy: str | None = None
    ) -> None:
        full = f"{location}: {message}" if location else message
        super().__init__(full, remedy=remedy)
        self.location = location


class MissingDependencyError(FootplanError):
    """An optional package needed for this feature is not installed."""

    exit_code = 2

    def __init__(self, package: str, extra: str, feature: str) -> None:
        super().__init__(
            f"{feature} needs the optional package '{package}', which is not installed",
            remedy=f"pip install 'footplan[{extra}]'",
        )
        self.package = package
        self.extra = extra


class InfeasiblePlanError(FootplanError):
    """The scenario is valid but no motion satisfies it."""

    exit_code = 1

    def __init__(self, message: str, *, step: int | None = None, remedy: str | None = None) -> None:
        super().__init__(message, remedy=remedy)
        self.step = step


@dataclass(frozen=True)
class Interval:
    """A closed interval [low, high] used to report remedies (``low`` may equal ``high``)."""

    low: float
    high: float

    @property
    def midpoint(self) -> float:
        return 0.5 * (self.low + self.high)

    def __contains__(self, value: object) -> bool:
        return isinstance(value, int | float) and self.low <= value <= self.high

    def __str__(self) -> str:
        """Rounded inwards (low up, high down) at 4 decimals: a value chosen from the printed
        interval lies in the interval (when it is at least 1e-4 wide)."""
        low, high = round_up(self.low, 4), round_down(self.high, 4)
        if float(low) > float(high):  # narrower than the printed precision: its midpoint
            low = high = f"{self.midpoint:.6f}"
        return f"[{low}, {high}]"


class SurfaceCoverageError(InfeasiblePlanError):
    """The CoM surface does not cover the x range the plan needs."""


class PendulumHeightError(InfeasiblePlanError):
    """The surface line over a stance foot is not above it: ω² = g / (a x_f + b − z_f) ≤ 0."""

    def __init__(
        self, message: str, *, step: int, segment: int, height: float, remedy: str | None = None
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.segment = segment
        self.height = height


class TransitionError(InfeasiblePlanError):
    """The forward phase curve of step k and the backward curve of step k+1 do not cross.

    ``reason`` is ``"too_slow"`` (the CoM cannot reach apex k+1 with the requested speed: it
    would stop and fall back) or ``"too_fast"`` (it passes apex k+1 faster than requested
    wherever it switches). ``next_apex_velocity_range`` is the interval of v_{k+1} that makes
    the transition exist with v_k unchanged; ``apex_velocity_range`` the interval of v_k that
    makes it exist with v_{k+1} unchanged (``None`` when empty).
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        reason: str,
        next_apex_velocity_range: Interval | None,
        apex_velocity_range: Interval | None,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.reason = reason
        self.next_apex_velocity_range = next_apex_velocity_range
        self.apex_velocity_range = apex_velocity_range


class LateralPlacementError(InfeasiblePlanError):
    """The lateral rule puts a foot outside its step-width bounds.

    ``required_y`` is where the rule wants the foot; ``allowed_y`` the interval the bounds allow.
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        required_y: float,
        allowed_y: Interval,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.required_y = required_y
        self.allowed_y = allowed_y


class LateralSpeedError(InfeasiblePlanError):
    """The lateral CoM speed exceeds ``lateral.max_com_speed_y`` during a step."""

    def __init__(
        self, message: str, *, step: int, speed: float, time_s: float, remedy: str | None = None
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.speed = speed
        self.time_s = time_s


class OutputError(FootplanError):
    """An output file or directory cannot be written."""

    exit_code = 2


class SampleLimitError(FootplanError):
    """A trajectory would have more samples (``rate × duration``) than the cap
    (:data:`footplan.results.sampling.MAX_SAMPLES`, settable with the environment variable
    ``FOOTPLAN_MAX_SAMPLES``). ``rate_hz_that_fits`` is the highest rate (rounded down) whose
    trajectory is within the cap. Exit code 2."""

    exit_code = 2

    def __init__(
        self,
        message: str,
        *,
        samples: int,
        cap: int,
        rate_hz_that_fits: float | None,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, remedy=remedy)
        self.samples = samples
        self.cap = cap
        self.rate_hz_that_fits = rate_hz_that_fits


class DualSupportTooLongError(InfeasiblePlanError):
    """No dual-support phase of the requested length joins the two phase curves.

    ``longest_duration_s`` is the longest phase that fits this transition (0 when none does).
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        duration_s: float,
        longest_duration_s: float,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.duration_s = duration_s
        self.longest_duration_s = longest_duration_s


class FrictionError(InfeasiblePlanError):
    """A contact force must leave its friction cone.

    ``margin_n`` is the best achievable worst margin μ f_n − ‖f_t‖ (N, negative) of the worst
    foot at ``time_s``; ``required_friction`` the least common μ that keeps every failing phase
    inside its cones over its whole length (the remedy prints it rounded up; ``inf`` when a foot
    would have to pull). ``docs/method.md`` §6.
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        time_s: float,
        margin_n: float,
        required_friction: float,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.time_s = time_s
        self.margin_n = margin_n
        self.required_friction = required_friction


class SwingError(InfeasiblePlanError):
    """A swing foot cannot reach its foothold in time while clearing the terrain.

    ``shortfall_s`` is how much longer the swing would have to last.
    """

    def __init__(
        self, message: str, *, step: int, shortfall_s: float, remedy: str | None = None
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.shortfall_s = shortfall_s


class LegLengthError(InfeasiblePlanError):
    """A leg in contact would be longer (or shorter) than ``legs.max_length`` (min_length)."""

    def __init__(
        self,
        message: str,
        *,
        step: int,
        time_s: float,
        length: float,
        bound: float,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.time_s = time_s
        self.length = length
        self.bound = bound


class VerticalLoadError(InfeasiblePlanError):
    """The total vertical ground force M(g + z̈) leaves [min_load, max_load]·M·g
    (``com_surface.min_load``, ``max_load``): below, the feet would pull on the ground or lose
    it; above, the legs take more than the bound.

    ``load`` is (g + z̈)/g at ``time_s``, ``bound`` the limit it crosses. When it happens on the
    blend of the polyline's interior point ``corner``, ``required_width`` is the blend width
    (m) that keeps the load within bounds there at the plan's speed; ``max_apex_velocity`` the
    apex speed of ``step`` below which the present width does (None where neither helps).
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        time_s: float,
        load: float,
        bound: float,
        corner: int | None = None,
        required_width: float | None = None,
        max_apex_velocity: float | None = None,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.time_s = time_s
        self.load = load
        self.bound = bound
        self.corner = corner
        self.required_width = required_width
        self.max_apex_velocity = max_apex_velocity


class KinkedSurfaceError(InfeasiblePlanError):
    """The CoM surface keeps kinks (blend width 0) without ``com_surface.allow_impulses``: at
    a kink ż jumps by Δa·ẋ, an impulse no body can produce. ``corners`` are the polyline's
    interior points without a blend; ``suggested_width`` a width that plans (m)."""

    def __init__(
        self,
        message: str,
        *,
        corners: tuple[int, ...],
        suggested_width: float | None,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=None, remedy=remedy)
        self.corners = corners
        self.suggested_width = suggested_width


class TerrainClearanceError(InfeasiblePlanError):
    """The CoM surface comes closer to the terrain than ``com_surface.min_clearance``."""


class AddressError(FootplanError):
    """The browser viewer cannot serve at the address asked for: the port is in use, or the
    host is not on this machine's loopback and was not allowed explicitly. Exit code 2."""

    exit_code = 2

    def __init__(self, message: str, *, host: str, port: int, remedy: str | None = None) -> None:
        super().__init__(message, remedy=remedy)
        self.host = host
        self.port = port


class SimulationSetupError(FootplanError):
    """A simulation cannot be set up as asked (``footplan simulate``): a setting out of range
    (a friction scale ≤ 0, a push outside the plan's time) or no offscreen renderer for the
    video. ``location`` names the option. Exit code 2."""

    exit_code = 2

    def __init__(
        self, message: str, *, location: str | None = None, remedy: str | None = None
    ) -> None:
        full = f"{location}: {message}" if location else message
        super().__init__(full, remedy=remedy)
        self.location = location


class ReplanInputError(ScenarioError):
    """A replanning request that cannot be taken as given (exit code 2): a time outside the
    plan or inside a dual-support phase, a measured state with ẋ ≤ 0 or non-finite values, a
    horizon below 1, an unknown adjustment. ``field`` names the argument (``time_s``,
    ``com_state``, ``horizon``, ``adjust``, ``plan``)."""

    def __init__(self, message: str, *, field: str, remedy: str | None = None) -> None:
        super().__init__(message, location=field, remedy=remedy)
        self.field = field


class NotRecoverableError(InfeasiblePlanError):
    """No adjustment allowed by the replanning request saves the measured state (exit code 1).

    ``reason`` is ``"falls_back"`` (the CoM stops and falls back over the stance foot before
    it can reach any foothold), ``"no_transition"`` (no next foothold within reach, no apex
    speed in its exact interval and no dual-phase length joins the measured state to the next
    apex), ``"lateral"`` (the lateral correction exceeds the step-width bounds even spread
    over two steps) or ``"infeasible"`` (every recovery allowed fails a check of the plan:
    vertical load, friction, swing feet, legs). ``capture_point`` is the instantaneous capture
    point (x, y) of the linear pendulum at the measured state, x + ẋ/ω and y + ẏ/ω
    (``docs/method.md`` §11), for reference; ``step`` the stance step."""

    def __init__(
        self,
        message: str,
        *,
        step: int,
        reason: str,
        capture_point: tuple[float, float],
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, step=step, remedy=remedy)
        self.reason = reason
        self.capture_point = capture_point


class SweepError(FootplanError):
    """A sweep cannot run as given: its sweep file (a field, a parameter path, a value), its
    results directory or its scheduler. ``location`` names the file and field, the directory or
    the option. Exit code 2."""

    exit_code = 2

    def __init__(
        self, message: str, *, location: str | None = None, remedy: str | None = None
    ) -> None:
        full = f"{location}: {message}" if location else message
        super().__init__(full, remedy=remedy)
        self.location = location


class PlanDirectoryError(ScenarioError):
    """A plan directory whose files do not belong together (``docs/outputs.md``, "Plan
    directories"): plan.json missing, of an unknown format, or disagreeing with its trajectory,
    its scenario copy or the plan that copy gives. ``location`` names the file. Exit code 2."""


class InputFileError(ScenarioError):
    """A scenario or grid file that cannot be taken as an input: not a regular file (a
    directory, a FIFO, a device such as ``/dev/zero``, a socket), or unreadable. ``location``
    names the file. Exit code 2."""


class InputLimitError(ScenarioError):
    """An input past one of footplan's caps (``footplan.scenario.limits``: the size of a
    scenario or grid file, the steps of a scenario, the cells of a height grid). ``size`` is
    what was given and ``limit`` the cap, in the cap's unit; ``variable`` the environment
    variable that raises it. Exit code 2."""

    def __init__(
        self,
        message: str,
        *,
        location: str,
        size: float,
        limit: float,
        variable: str,
        remedy: str | None = None,
    ) -> None:
        super().__init__(message, location=location, remedy=remedy)
        self.size = size
        self.limit = limit
        self.variable = variable
