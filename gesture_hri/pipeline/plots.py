"""Plot of a pipeline run: the tool trajectory over time above the gesture timeline (truth and decisions)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from gesture_hri.atomic_io import write_bytes_atomic

from gesture_hri.pipeline.summary import RunRecord, truth_events


def plot_run(record: RunRecord, path, title: str = "") -> Path:
    """Write a PNG: tool x/y/z displacement (base frame) over time, ground-truth gestures, decisions, jog commands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tool = np.asarray(record.tool, dtype=float).reshape(-1, 8)
    origin = record.start_wall_ns or (tool[0, 0] if len(tool) else 0)
    fig, (ax_pos, ax_time) = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True,
                                          gridspec_kw={"height_ratios": [2.2, 1.0]})
    if len(tool):
        t = (tool[:, 0] - origin) * 1e-9
        for k, (axis, colour) in enumerate(zip("xyz", ("tab:red", "tab:green", "tab:blue"))):
            ax_pos.plot(t, 100 * (tool[:, 1 + k] - tool[0, 1 + k]), color=colour,
                        label=f"tool {axis} (start {tool[0, 1 + k]:+.3f} m)")
    twists = np.asarray(record.twists, dtype=float).reshape(-1, 8)
    moving = twists[np.any(twists[:, 2:] != 0.0, axis=1)]
    if len(moving):
        ax_pos.plot((moving[:, 0] - origin) * 1e-9, np.full(len(moving), ax_pos.get_ylim()[0]), "|",
                    color="0.4", markersize=6, label="jog command")
    ax_pos.set_ylabel("tool displacement (cm, base frame)")
    ax_pos.legend(loc="upper right", fontsize=8, ncol=4)
    ax_pos.grid(alpha=0.3)

    for event in truth_events(record):
        start = (record.publish_time_ns(event.start_stamp) - origin) * 1e-9
        end = (record.publish_time_ns(event.end_stamp) - origin) * 1e-9
        colour = "tab:orange" if event.kind == "dynamic" else "tab:cyan"
        ax_time.broken_barh([(start, max(end - start, 0.02))], (1.0, 0.8), color=colour, alpha=0.6)
        ax_time.text(start, 1.9, event.label, fontsize=7, rotation=60, va="bottom")
    for d in record.decisions:
        t = (record.publish_time_ns(d.stamp_ns) - origin) * 1e-9
        ax_time.plot([t], [0.5], "v" if d.early else "o", color="tab:purple")
        ax_time.text(t, 0.1, d.label, fontsize=7, rotation=60, va="top", color="tab:purple")
    ax_time.set_yticks([0.5, 1.4], ["decided", "performed"])
    ax_time.set_ylim(-1.0, 3.2)
    ax_time.set_xlabel("time since replay start (s)" if record.start_wall_ns else "time (s)")
    ax_time.grid(alpha=0.3, axis="x")
    fig.suptitle(title or f"gesture_hri run: {record.source}")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return write_bytes_atomic(path, buffer.getvalue())
