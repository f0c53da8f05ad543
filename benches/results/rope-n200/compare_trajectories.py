"""How two methods' synthesised trajectories differ on the states they share.

Usage: python compare_trajectories.py EXPERIMENT [A B]   (default: dg dg-star)

Reads EXPERIMENT/data/{A,B}/trajectories (T x 8 commands: position, quaternion
x y z w, gripper) and prints, at a few frames, the median and 90th percentile
of the tool-position distance and of the rotation angle between A's and B's
commands for the same state. Needs numpy.
"""

import json
import sys
from pathlib import Path

import numpy as np


def trajectories(run: Path) -> dict:
    """Each state's trajectory in a data run, by state index."""
    folder = run / "trajectories"
    out = {}
    for line in (folder / "index.jsonl").read_text().splitlines():
        entry = json.loads(line)
        if entry.get("file"):
            out[entry["state"]] = np.load(folder / entry["file"])
    return out


def angle_deg(q1: np.ndarray, q2: np.ndarray) -> float:
    """The rotation angle between two unit quaternions, in degrees."""
    dot = min(1.0, abs(float(np.dot(q1, q2))))
    return float(np.degrees(2.0 * np.arccos(dot)))


def main() -> None:
    root = Path(sys.argv[1])
    a_name, b_name = (sys.argv[2], sys.argv[3]) if len(sys.argv) > 3 else ("dg", "dg-star")
    a = trajectories(root / "data" / a_name)
    b = trajectories(root / "data" / b_name)
    common = sorted(set(a) & set(b))
    print(f"{len(common)} states warped by both {a_name} and {b_name}")
    print("frame | position apart (cm): median, p90 | rotation apart (deg): median, p90")
    length = min(len(a[common[0]]), len(b[common[0]]))
    for frame in [0, 119, 150, 165, 180, 195, 210, 240, 300, length - 1]:
        moved = [100 * np.linalg.norm(a[s][frame, :3] - b[s][frame, :3]) for s in common]
        turned = [angle_deg(a[s][frame, 3:7], b[s][frame, 3:7]) for s in common]
        print(
            f"{frame:5d} | {np.median(moved):5.1f} {np.percentile(moved, 90):5.1f}"
            f" | {np.median(turned):5.1f} {np.percentile(turned, 90):5.1f}"
        )


if __name__ == "__main__":
    main()
