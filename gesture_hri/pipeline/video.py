"""Pictures of a run: the video (the scene every 0.1 s, performed and decided gestures written on each
frame), the final scene at 1280 x 720, and the task timeline plot (goals, gestures, robot speed).

Rendered off-screen after the run from what the monitor recorded (joint states and object poses
every 0.1 s, gestures, operator events), with iiwa_sim's own scene and fixed camera
(gesture_hri.robot.simulation.BreakfastSim.camera_image, pybullet's TINY renderer). MP4 through
imageio's ffmpeg plug-in (H.264), or a GIF (Pillow) when that plug-in is missing.
"""
from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np

from gesture_hri.atomic_io import write_bytes_atomic
from gesture_hri.pipeline.summary import RunRecord, truth_events

FRAME_PERIOD_S = 0.1
FINAL_SIZE = (1280, 720)
VIDEO_SIZE = (512, 288)  # multiples of 16 (H.264 blocks); the TINY renderer takes about 0.1 s a frame here (loaded 2 cores)


class SceneRenderer:
    """The breakfast scene (pybullet DIRECT) posed from recorded joint states and object poses."""

    def __init__(self, robot: str = "kuka_iiwa"):
        from gesture_hri.robot.model import load_robot
        from gesture_hri.robot.simulation import BreakfastSim

        self.sim = BreakfastSim(load_robot(robot))

    def image(self, q, objects: dict, size) -> np.ndarray:
        import pybullet as pb

        if q is not None:
            self.sim.set_joint_positions(np.asarray(q, float))
        for name, pose in objects.items():
            if name in self.sim.bodies and pose is not None:
                pb.resetBasePositionAndOrientation(self.sim.bodies[name], pose[:3], pose[3:],
                                                   physicsClientId=self.sim.client)
        return self.sim.camera_image(*size)

    def close(self):
        self.sim.close()


def _latest(rows: np.ndarray, t_ns: int):
    """The row of ``rows`` (stamp first) recorded last at or before ``t_ns`` (else the first), without its stamp."""
    if not len(rows):
        return None
    k = max(int(np.searchsorted(rows[:, 0], t_ns, side="right")) - 1, 0)
    return rows[k, 1:]


def _captions(record: RunRecord, origin_ns: int):
    """Functions of time (ns) -> text: the gesture performed, the last decision, the current goal."""
    events = truth_events(record)
    decisions = [(record.publish_time_ns(d.stamp_ns), d.label) for d in record.decisions]
    goals = [(origin_ns + int(e["t"] * 1e9), e["goal"]) for e in record.operator_events
             if e["event"] == "goal_started"]
    done = [(origin_ns + int(e["t"] * 1e9), "done: " + ("SUCCESS" if e["success"] else "FAILED"))
            for e in record.operator_events if e["event"] == "task_done"]

    def performed(t):
        for e in events:
            if record.publish_time_ns(e.start_stamp) <= t <= record.publish_time_ns(e.end_stamp):
                return e.label
        return "-"

    def decided(t):
        past = [(s, label) for s, label in decisions if s <= t]
        return f"{past[-1][1]} ({(t - past[-1][0]) * 1e-9:.1f} s ago)" if past else "-"

    def goal(t):
        past = [g for g in goals + done if g[0] <= t]
        return max(past)[1] if past else "-"

    return performed, decided, goal


def _overlay(image: np.ndarray, lines) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    size = max(12, image.shape[0] // 24)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow without scalable default font
        font = ImageFont.load_default()
    y = 6
    for text in lines:
        draw.text((8, y), text, fill=(255, 255, 255), font=font, stroke_width=2, stroke_fill=(0, 0, 0))
        y += size + 4
    return np.asarray(picture)


def render_run(record: RunRecord, run_dir, *, video: bool = True, size=VIDEO_SIZE, log=print) -> dict:
    """Write ``final_scene_hd.png`` (1280 x 720), ``run.mp4`` (or ``run.gif``) and ``task_timeline.png``
    into ``run_dir``; their paths by name. Needs the joint states the monitor recorded."""
    run_dir = Path(run_dir)
    out = {"timeline": plot_task_timeline(record, run_dir / "task_timeline.png")}
    joints = np.asarray(record.joints, float).reshape(len(record.joints), -1)
    if not len(joints):
        log("no joint states recorded: no scene pictures")
        return out
    objects = {name: np.asarray(rows, float).reshape(-1, 8) for name, rows in record.objects.items()}
    renderer = SceneRenderer()
    try:
        last = int(joints[-1, 0])
        final = renderer.image(_latest(joints, last), {n: _latest(r, last) for n, r in objects.items()}, FINAL_SIZE)
        out["final_scene"] = _write_png(final, run_dir / "final_scene_hd.png")
        if video:
            out["video"] = _write_video(record, renderer, joints, objects, run_dir, size)
    finally:
        renderer.close()
    return out


def _write_png(image: np.ndarray, path: Path) -> Path:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="png")
    return write_bytes_atomic(path, buffer.getvalue())


def _frames(record, renderer, joints, objects, size):
    origin = record.start_wall_ns or int(joints[0, 0])
    performed, decided, goal = _captions(record, origin)
    period = int(FRAME_PERIOD_S * 1e9)
    for t in range(max(int(joints[0, 0]), origin), int(joints[-1, 0]) + 1, period):
        image = renderer.image(_latest(joints, t), {n: _latest(r, t) for n, r in objects.items()}, size)
        yield _overlay(image, [f"t = {(t - origin) * 1e-9:6.1f} s   goal: {goal(t)}",
                               f"performed: {performed(t)}", f"decided:   {decided(t)}"])


def _write_video(record, renderer, joints, objects, run_dir: Path, size) -> Path:
    """MP4 (H.264, 10 frames per second = real time) through imageio-ffmpeg; GIF without it."""
    import imageio.v2 as imageio

    try:
        import imageio_ffmpeg  # noqa: F401  (the plug-in's binary)
        path, options = run_dir / "run.mp4", {"fps": 1.0 / FRAME_PERIOD_S, "codec": "libx264", "quality": 6,
                                              "macro_block_size": 16, "format": "FFMPEG"}
    except ImportError:
        path, options = run_dir / "run.gif", {"duration": FRAME_PERIOD_S, "format": "GIF"}
    with tempfile.NamedTemporaryFile(dir=run_dir, prefix=f".{path.name}.", suffix=path.suffix, delete=False) as tmp:
        temporary = Path(tmp.name)
    try:
        with imageio.get_writer(temporary, **options) as writer:
            for frame in _frames(record, renderer, joints, objects, size):
                writer.append_data(frame)
        temporary.chmod(0o644)
        temporary.replace(path)
    finally:
        temporary.unlink(missing_ok=True)
    return path


def plot_task_timeline(record: RunRecord, path) -> Path:
    """Goals (spans, reached or given up), gestures performed and decided, and the tool's speed over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    origin = record.start_wall_ns
    tool = np.asarray(record.tool, float).reshape(-1, 8)
    fig, (ax_goal, ax_gesture, ax_speed) = plt.subplots(3, 1, figsize=(13, 7), sharex=True,
                                                        gridspec_kw={"height_ratios": [1.2, 1.0, 1.4]})
    ops = record.operator_events
    starts = [e for e in ops if e["event"] == "goal_started"]
    ends = {e["goal"]: e for e in ops if e["event"] in ("goal_reached", "gave_up")}
    for k, e in enumerate(starts):
        end = ends.get(e["goal"])
        stop = end["t"] if end else (tool[-1, 0] - origin) * 1e-9 if len(tool) else e["t"] + 1
        colour = "tab:green" if end and end["event"] == "goal_reached" else "tab:red"
        ax_goal.broken_barh([(e["t"], max(stop - e["t"], 0.05))], (k % 2, 0.8), color=colour, alpha=0.5)
        ax_goal.text(e["t"], k % 2 + 0.4, e["goal"], fontsize=7, va="center")
    ax_goal.set_yticks([])
    ax_goal.set_ylabel("goals")
    for event in truth_events(record):
        start = (record.publish_time_ns(event.start_stamp) - origin) * 1e-9
        end = (record.publish_time_ns(event.end_stamp) - origin) * 1e-9
        ax_gesture.broken_barh([(start, max(end - start, 0.02))], (1.0, 0.8),
                               color="tab:orange" if event.kind == "dynamic" else "tab:cyan", alpha=0.7)
    for e in ops:
        if e["event"] == "gesture" and e["repeat"]:
            ax_gesture.plot([e["t"]], [1.95], "^", color="tab:red", markersize=5)
        if e["event"] == "wrong_motion":
            ax_gesture.plot([e["t"]], [1.95], "x", color="black", markersize=6)
    for d in record.decisions:
        t = (record.publish_time_ns(d.stamp_ns) - origin) * 1e-9
        ax_gesture.plot([t], [0.5], "o", color="tab:purple", markersize=3)
    ax_gesture.set_yticks([0.5, 1.4], ["decided", "performed"])
    ax_gesture.set_ylim(0.0, 2.2)
    ax_gesture.set_title("gestures (red triangle: repeat, x: wrong-way stop)", fontsize=8, loc="left")
    if len(tool) > 2:
        t = (tool[:, 0] - origin) * 1e-9
        dt = np.diff(tool[:, 0]) * 1e-9
        speed = np.divide(np.linalg.norm(np.diff(tool[:, 1:4], axis=0), axis=1), dt, out=np.zeros(len(dt)),
                          where=dt > 0)
        width = max(int(round(0.1 / max(np.median(dt), 1e-3))), 1)
        smooth = np.convolve(speed, np.ones(width) / width, mode="same")
        ax_speed.plot(t[1:], 100 * smooth, color="tab:blue", linewidth=0.8)
    ax_speed.set_ylabel("tool speed (cm/s)")
    ax_speed.set_xlabel("time since the operator started (s)")
    ax_speed.grid(alpha=0.3)
    fig.suptitle(f"task timeline: {record.source}")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return write_bytes_atomic(path, buffer.getvalue())
