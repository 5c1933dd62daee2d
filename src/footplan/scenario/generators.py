"""Scenario generators: the kinds of terrain the paper and its demo walked over (``docs/method.md``
§9).

Each returns a scenario mapping (the schema of :mod:`footplan.scenario.schema`), reproducible from
its
arguments; the seed is recorded in the scenario's name and in a ``generator`` note.

* :func:`rough_blocks` — the authors' very rough random blocks: 0.6 m steps, one block per
  foothold whose height changes by ±(0.1–0.3) m per step, the cumulative height kept within
  ±1.2 m, apex 0.6 m/s slowing to 0.3 and 0.05 m/s on the last two steps, first foothold at
  (−0.11, −0.04), CoM 1.1 m above the feet.
* :func:`stairs` — a flight of stairs up or down (riser 0.18 m, tread 0.30 m by default).
* :func:`lateral_slope` — rough blocks on terrain sloping laterally (0.15 m of height per metre
  of lateral position, the demo's variant): foot heights then depend on the solved y.
"""

from __future__ import annotations

from typing import Any

import numpy as np

KINDS = ("rough", "stairs", "slope")


def _apex_velocities(steps: int, cruise: float) -> list[float]:
    v = [cruise] * steps
    if steps >= 4:
        v[-2], v[-1] = 0.3, 0.05
    return v


def _block_heights(steps: int, rng: np.random.Generator) -> list[float]:
    """Random walk: ±(0.1..0.3) m per step, reflected to stay within ±1.2 m."""
    z = [0.0]
    for _ in range(steps - 1):
        dz = float(rng.uniform(0.1, 0.3)) * (1.0 if rng.random() < 0.5 else -1.0)
        if abs(z[-1] + dz) > 1.2:
            dz = -dz
        z.append(round(z[-1] + dz, 4))
    return z


def rough_blocks(
    steps: int = 8, seed: int = 2012, *, step_length: float = 0.6, cruise: float = 0.6
) -> dict[str, Any]:
    """The authors' very rough random blocks (see the module docstring)."""
    rng = np.random.default_rng(seed)
    xs = [round(-0.11 + step_length * k, 4) for k in range(steps)]
    zs = _block_heights(steps, rng)
    half = 0.5 * step_length
    return {
        "name": f"rough-blocks-{steps}-seed{seed}",
        "generator": {"kind": "rough", "steps": steps, "seed": seed},
        "steps": [
            {"x": x, "apex_velocity": v} | ({"y": -0.04} if k == 0 else {})
            for k, (x, v) in enumerate(zip(xs, _apex_velocities(steps, cruise), strict=True))
        ],
        "terrain": {
            "base_height": min(zs) - 0.5,
            "blocks": [
                {"x": [round(x - (1.5 if k == 0 else half), 4), round(x + half, 4)], "top": z}
                for k, (x, z) in enumerate(zip(xs, zs, strict=True))
            ],
        },
        "com_surface": {"auto": {"height": 1.1, "dip": 0.03}},
    }


def stairs(
    steps: int = 8,
    seed: int = 0,
    *,
    riser: float = 0.18,
    tread: float = 0.30,
    up: bool = True,
    cruise: float = 0.4,
) -> dict[str, Any]:
    """A flight of ``steps − 2`` stairs between two landings, one foothold per tread."""
    del seed  # deterministic
    sign = 1.0 if up else -1.0
    xs = [round(tread * k, 4) for k in range(steps)]
    # landing (step 0), one tread per step, landing at the end
    tops = [0.0] + [round(sign * riser * k, 4) for k in range(1, steps - 1)]
    tops.append(tops[-1])
    blocks = []
    for k, (x, top) in enumerate(zip(xs, tops, strict=True)):
        lo = x - 0.5 * tread if k else x - 1.0
        hi = x + 0.5 * tread if k < steps - 1 else x + 1.0
        blocks.append({"x": [round(lo, 4), round(hi, 4)], "top": top})
    return {
        "name": f"stairs-{'up' if up else 'down'}-{riser:.2f}",
        "generator": {"kind": "stairs", "steps": steps, "riser": riser, "tread": tread, "up": up},
        "steps": [
            {"x": x, "apex_velocity": v} | ({"y": -0.06} if k == 0 else {})
            for k, (x, v) in enumerate(zip(xs, _apex_velocities(steps, cruise), strict=True))
        ],
        "terrain": {"base_height": min(tops) - 0.5, "blocks": blocks},
        "com_surface": {"auto": {"height": 1.0, "dip": 0.02}},
        "swing": {"clearance": 0.05},
    }


def lateral_slope(steps: int = 8, seed: int = 2012, *, slope: float = 0.15) -> dict[str, Any]:
    """Rough blocks on a laterally sloped terrain (height + slope · y).

    The CoM surface is drawn over the terrain's centre line (y = 0): 1.1 m above each block at
    the apexes, 3 cm lower mid-step. The feet stand off the centre line, at heights that depend
    on their solved y, so ω — and with it the lateral solution — depends on y: the planner
    solves footholds and motion together.
    """
    data = rough_blocks(steps, seed)
    data["name"] = f"slope-lateral-{slope:.2f}-{steps}-seed{seed}"
    data["generator"] = {"kind": "slope", "steps": steps, "seed": seed, "slope": slope}
    data["terrain"]["lateral_slope"] = slope
    xs = [st["x"] for st in data["steps"]]
    tops = [b["top"] for b in data["terrain"]["blocks"]]
    points = []
    for k, (x, top) in enumerate(zip(xs, tops, strict=True)):
        points.append([x, round(top + 1.1, 4)])
        if k + 1 < len(xs):
            points.append(
                [round(0.5 * (x + xs[k + 1]), 4), round(0.5 * (top + tops[k + 1]) + 1.1 - 0.03, 4)]
            )
    data["com_surface"] = {"points": points}
    return data


def generate(kind: str, steps: int, seed: int) -> dict[str, Any]:
    """Dispatch by name: ``rough``, ``stairs`` or ``slope``."""
    if kind == "rough":
        return rough_blocks(steps, seed)
    if kind == "stairs":
        return stairs(steps, seed)
    if kind == "slope":
        return lateral_slope(steps, seed)
    raise ValueError(f"unknown kind {kind!r}; choose one of {', '.join(KINDS)}")
