"""The simulation's section of ``footplan report``: when the plan directory holds a simulation
(``simulation.json``, and ``walk.mp4`` from ``footplan simulate --video``), the page embeds the
video (base64, so the page stays self-contained) and the metrics. Reads files only: no MuJoCo.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from footplan.sim.outputs import JSON_NAME, VIDEO_NAME

METRIC_ROWS = (
    ("com_error_max_m", "CoM error, max", 1e3, "mm"),
    ("com_error_rms_m", "CoM error, RMS", 1e3, "mm"),
    ("trunk_tilt_max_rad", "trunk tilt, max", 1.0, "rad"),
    ("slip_max_m", "slip of a loaded foot, max", 1e3, "mm"),
    ("lift_offs", "lift-offs of loaded feet", 1.0, ""),
    ("force_error_rms_n", "foot force error, RMS", 1.0, "N"),
    ("sim_time_s", "simulated time", 1.0, "s"),
    ("real_time_factor", "simulated / wall time", 1.0, "×"),
)


def simulation_section(plan_dir: Path) -> str:
    """HTML for the simulation in ``plan_dir`` ('' when there is none)."""
    if not plan_dir.is_dir():
        return ""
    json_path, video_path = plan_dir / JSON_NAME, plan_dir / VIDEO_NAME
    parts = []
    if json_path.is_file():
        try:
            data = json.loads(json_path.read_text(encoding="utf-8"))
            metrics = data["metrics"]
        except (OSError, ValueError, KeyError, TypeError):
            metrics = None
        if isinstance(metrics, dict):
            rows = []
            for key, label, factor, unit in METRIC_ROWS:
                v = metrics.get(key)
                text = "—" if not isinstance(v, int | float) else f"{float(v) * factor:.3g}"
                rows.append(f"<tr><td>{label}</td><td>{text}</td><td>{unit}</td></tr>")
            fell = metrics.get("fell")
            verdict = (
                f"fell at {metrics.get('fall_time_s')} s "
                f"({html.escape(str(metrics.get('fall_reason')))})"
                if fell
                else "walked the whole plan"
            )
            parts.append(
                f"<p>MuJoCo, torque-controlled biped: {verdict}; friction scale "
                f"{html.escape(str(data.get('settings', {}).get('friction_scale')))}.</p>"
                "<table><tr><th>metric</th><th>value</th><th>unit</th></tr>"
                + "".join(rows)
                + "</table>"
            )
    if video_path.is_file():
        b64 = base64.b64encode(video_path.read_bytes()).decode("ascii")
        parts.append(
            '<figure><video controls loop muted playsinline width="768" '
            f'src="data:video/mp4;base64,{b64}"></video><figcaption><b>walk.mp4</b>: the '
            "simulated biped; discs mark the planned footholds, the thin line the planned CoM "
            "path.</figcaption></figure>"
        )
    if not parts:
        return ""
    return "<h2>Simulation</h2>\n" + "\n".join(parts)
