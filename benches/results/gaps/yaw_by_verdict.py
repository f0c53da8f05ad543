"""The turn and shift of each state of `generate` runs, by synthesis verdict.

    python yaw_by_verdict.py RUN...

For each run folder (its `states/` and `episodes/state_*/episode.json`),
prints the median absolute yaw and horizontal centroid shift of a Kabsch
fit of all particles (source onto state), for the states whose synthesised
episode succeeded and for those whose episode failed.
"""

import glob
import json
import os
import sys

import numpy as np


def fit(source, state):
    """Rotation and centroids of the least-squares rigid fit of source onto state."""
    cs, ct = source.mean(0), state.mean(0)
    u, _, vt = np.linalg.svd((source - cs).T @ (state - ct))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    return vt.T @ d @ u.T, cs, ct


def main(runs):
    for run in runs:
        source = np.load(os.path.join(run, "states", "source.npy"))
        by_verdict = {True: [], False: []}
        for path in sorted(glob.glob(os.path.join(run, "episodes", "state_*", "episode.json"))):
            with open(path) as f:
                episode = json.load(f)
            state = np.load(os.path.join(run, "states", f"state_{episode['state']:06d}.npy"))
            rotation, cs, ct = fit(source, state)
            yaw = abs(np.degrees(np.arctan2(rotation[1, 0], rotation[0, 0])))
            shift = 100 * np.linalg.norm((ct - cs)[:2])
            by_verdict[bool(episode["success"])].append((yaw, shift))
        for verdict, rows in by_verdict.items():
            if rows:
                rows = np.array(rows)
                print(
                    f"{run} {'succeeded' if verdict else 'failed'}: {len(rows)} states, "
                    f"median |yaw| {np.median(rows[:, 0]):.1f} deg "
                    f"(90th percentile {np.percentile(rows[:, 0], 90):.1f}), "
                    f"median shift {np.median(rows[:, 1]):.1f} cm"
                )


if __name__ == "__main__":
    main(sys.argv[1:])
