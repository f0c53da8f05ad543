"""The turn and shift of each state of `generate` runs, by synthesis verdict.

    python turn_by_verdict.py RUN COVERAGE [RUN COVERAGE]...

RUN is a `generate` folder (its `episodes/state_*/episode.json` give the
verdicts); COVERAGE the `coverage.json` that `deformgen analyze --states
RUN/states` wrote (each state's rigid fit onto the source). Prints, for
the states whose synthesised episode succeeded and for those that failed,
the median fitted rotation and centroid translation.
"""

import glob
import json
import os
import sys

import numpy as np


def verdicts(run):
    """State index -> whether its synthesised episode succeeded."""
    out = {}
    for path in glob.glob(os.path.join(run, "episodes", "state_*", "episode.json")):
        with open(path) as f:
            episode = json.load(f)
        out[episode["state"]] = bool(episode["success"])
    return out


def main(args):
    for run, coverage in zip(args[::2], args[1::2]):
        with open(coverage) as f:
            splits = {s["index"]: s["split"] for s in json.load(f)["states"]}
        by_verdict = {True: [], False: []}
        for state, success in verdicts(run).items():
            split = splits[state]
            by_verdict[success].append((split["rotation_deg"], 100 * split["translation"]))
        for success, rows in by_verdict.items():
            if rows:
                rows = np.array(rows)
                print(
                    f"{os.path.basename(run)} {'succeeded' if success else 'failed'}: "
                    f"{len(rows)} states, median rotation {np.median(rows[:, 0]):.1f} deg "
                    f"(90th percentile {np.percentile(rows[:, 0], 90):.1f}), "
                    f"median translation {np.median(rows[:, 1]):.1f} cm"
                )


if __name__ == "__main__":
    main(sys.argv[1:])
