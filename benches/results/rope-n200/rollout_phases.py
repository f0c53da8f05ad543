"""Where closed-loop rope rollouts go wrong, from an `eval --mcap` folder.

For each episode: the frame the policy closes the gripper and the frame it
opens it again, and the longest run of frames after the grasp in which it
holds the rope closed and low (tool under 3 cm) without getting anywhere
(under 5 mm of net travel over the next 30 frames, however much it
jitters in between). The demonstrations hold such a pause for about 32
frames while the gripper closes; a policy that cannot tell how long it
has waited stays there.

    python rollout_phases.py [--demos SPLIT_DIR] EVAL_DIR [EVAL_DIR...]

(EVAL_DIR from `deformgen eval ... --mcap --out EVAL_DIR`.) With
`--demos`, a `generate` split (for example `runs/X/data/suite-dg/test`)
whose `trajectories/traj_K.npy` is the synthesised demonstration of the
evaluated `state_K.npy`, each episode also gets the frame its
demonstration closes the gripper, the tool's distance at the policy's
closing from the demonstration's grasp position (horizontal and
vertical, mm), and how far the tool rises after that (cm).
"""

import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader


def topic(path, name):
    with open(path, "rb") as f:
        return np.array(
            [json.loads(m.data)["value"] for _, _, m in make_reader(f).iter_messages(topics=[name])]
        )


WINDOW = 30


def longest_pause(states, after):
    """Frames in the longest run of closed, low frames going nowhere after `after`."""
    travel = np.linalg.norm(states[WINDOW:, :3] - states[:-WINDOW, :3], axis=1)
    low_closed = (states[:-WINDOW, 7] > 0.5) & (states[:-WINDOW, 2] < 0.03)
    paused = low_closed & (travel < 5e-3)
    best = run = 0
    for f in range(after, len(paused)):
        run = run + 1 if paused[f] else 0
        best = max(best, run)
    return best


def grasp_gap(states, close, demo):
    """The demonstration's closing frame, the tool's horizontal and vertical
    distance from its grasp position (mm), and its rise after closing (cm)."""
    demo_close = int(np.argmax(demo[:, 7] > 0.5))
    gap = states[close, :3] - demo[demo_close, :3]
    lift = (states[close:, 2].max() - states[close, 2]) * 100
    return f" {demo_close:10d} {np.linalg.norm(gap[:2]) * 1000:11.1f} {gap[2] * 1000:10.1f} {lift:7.1f}"


def summarise(folder, demos=None):
    folder = Path(folder)
    rows = [json.loads(line) for line in open(folder / "episodes.jsonl")]
    print(f"{folder}: {sum(r['success'] for r in rows)} of {len(rows)} succeeded")
    extra = " demo_close grasp_xy_mm grasp_z_mm lift_cm" if demos else ""
    print("episode state success close open pause path_m" + extra)
    for r in sorted(rows, key=lambda r: r["episode"]):
        mcap = folder / "rollouts" / f"episode_{r['episode']:06d}.mcap"
        states = topic(mcap, "/observation/state")
        actions = topic(mcap, "/action")
        closed = actions[:, 7] > 0.5
        close = int(np.argmax(closed)) if closed.any() else -1
        reopened = np.flatnonzero(~closed[close:]) if close >= 0 else []
        open_at = close + int(reopened[0]) if len(reopened) else -1
        pause = longest_pause(states, max(close, 0))
        path = np.linalg.norm(np.diff(states[:, :3], axis=0), axis=1).sum()
        line = f"{r['episode']:7d} {r['state']:5d} {str(r['success']):7s} {close:5d} {open_at:4d} {pause:5d} {path:6.2f}"
        if demos and close >= 0:
            demo = np.load(Path(demos) / "trajectories" / f"traj_{r['state']:06d}.npy")
            line += grasp_gap(states, close, demo)
        print(line)


if __name__ == "__main__":
    args = sys.argv[1:]
    demos = None
    if args[:1] == ["--demos"]:
        demos, args = args[1], args[2:]
    for folder in args:
        summarise(folder, demos)
