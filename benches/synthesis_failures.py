"""Why synthesis failed: where the perturbation moved each state and where
the warped trajectory put the object, against the episode's verdict.

    python benches/synthesis_failures.py RUN [RUN...]

RUN is a `generate` output folder (or a `bench generate` run inside one).
For every state with an episode it reads the state, the source state, the
state's warped trajectory and the demonstration, and measures, in the table
plane (cm):

- grasp: the mean displacement of the particles that lay within 3 cm of the
  demonstration's grasp point in the source state;
- centroid: the object's centroid shift;
- placement: where the warped trajectory opens the gripper after its grasp,
  against where the demonstration opens it;
- turn: the object's rotation about the vertical against the source
  (degrees, counter-clockwise positive), from a least-squares fit in the
  table plane.

It prints, per run, the median absolute value of each (x and y apart) over
the successes and over the failures, the successes by the grasp's x and y displacement in 3 cm bins and by the
turn in 30 degree bins, and the failures one line each.
"""

import json
import sys
from pathlib import Path

import numpy as np

NEAR_GRASP_M = 0.03


def grasp_frame(commands):
    """The end of the longest run of frames whose gripper command rises by
    more than 0.01 a frame (the released code's rule)."""
    rising = np.diff(commands[:, 7]) > 0.01
    best, end, run = 0, 0, 0
    for i, r in enumerate(rising):
        run = run + 1 if r else 0
        if run > best:
            best, end = run, i + 1
    return end


def turn_deg(source, state):
    """The rotation about z that best takes `source` onto `state` (xy only)."""
    a = source[:, :2] - source[:, :2].mean(0)
    b = state[:, :2] - state[:, :2].mean(0)
    h = a.T @ b
    return float(np.degrees(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])))


def opening_frame(commands, after):
    """The first frame after `after` whose gripper command falls under 0.5."""
    later = np.nonzero(commands[after:, 7] < 0.5)[0]
    return after + int(later[0]) if len(later) else len(commands) - 1


def outcomes(run):
    verdicts = {}
    for episode in (run / "episodes").glob("*/episode.json"):
        record = json.loads(episode.read_text())
        verdicts[record["state"]] = bool(record["success"])
    return verdicts


def trajectories(run):
    records = {}
    for line in (run / "trajectories/index.jsonl").read_text().splitlines():
        record = json.loads(line)
        records[record["state"]] = record
    return records


def state_file(run, index):
    for folder in ("states", "hard/states"):
        path = run / folder / f"state_{index:06d}.npy"
        if path.exists():
            return path
    return None


def measure(run):
    verdicts = outcomes(run)
    warped = trajectories(run)
    source = np.load(run / "states/source.npy")[:, :3]
    rows = []
    demo_commands = None
    for index in sorted(verdicts):
        path = state_file(run, index)
        record = warped.get(index)
        if path is None or record is None:
            continue
        if demo_commands is None:
            demo = json.loads(Path(record["demo"]).read_text())
            demo_commands = np.asarray(demo["commands"], dtype=float)
            grasp = grasp_frame(demo_commands)
            near = (
                np.linalg.norm(source[:, :2] - demo_commands[grasp, :2], axis=1)
                < NEAR_GRASP_M
            )
            demo_open = demo_commands[opening_frame(demo_commands, grasp), :2]
        state = np.load(path)[:, :3]
        trajectory = np.load(run / "trajectories" / record["file"])
        manipulation = record["phases"]["manipulation"]
        placed = trajectory[opening_frame(trajectory, manipulation), :2]
        rows.append(
            (
                verdicts[index],
                *((state - source)[near, :2].mean(0) * 100),
                *((state[:, :2].mean(0) - source[:, :2].mean(0)) * 100),
                *((placed - demo_open) * 100),
                turn_deg(source, state),
                index,
            )
        )
    return np.array(rows, dtype=float)


def report(run):
    rows = measure(run)
    if len(rows) == 0:
        print(f"{run}: no states with episodes")
        return
    ok = rows[:, 0] == 1
    print(f"{run}: {int(ok.sum())} of {len(rows)} succeeded")
    names = ["grasp x", "grasp y", "centroid x", "centroid y", "placement x", "placement y", "turn"]
    print("| median |value| (cm; turn: degrees) | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for label, mask in (("successes", ok), ("failures", ~ok)):
        if mask.any():
            medians = np.median(np.abs(rows[mask, 1:8]), axis=0)
            print(f"| {label} | " + " | ".join(f"{m:.1f}" for m in medians) + " |")
    for name, column, edges in (
        ("grasp x (cm)", 1, np.arange(-18, 19, 3)),
        ("grasp y (cm)", 2, np.arange(-18, 19, 3)),
        ("turn (degrees)", 7, np.arange(-180, 181, 30)),
    ):
        print(f"| {name} | states | successes |")
        print("|---|---|---|")
        bins = np.digitize(rows[:, column], edges)
        for b in np.unique(bins):
            mask = bins == b
            low = f"{edges[b - 1]:+d}" if b > 0 else "below"
            high = f"{edges[b]:+d}" if b < len(edges) else "above"
            print(f"| {low} to {high} | {int(mask.sum())} | {int(ok[mask].sum())} |")
    for row in rows[~ok]:
        print(f"  state {int(row[8])}: " + ", ".join(f"{n} {v:+.1f}" for n, v in zip(names, row[1:8])))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for arg in sys.argv[1:]:
        report(Path(arg))
