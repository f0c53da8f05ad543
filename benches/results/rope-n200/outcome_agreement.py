"""Whether the rows of an experiment fail on the same states.

For every row evaluated on a suite (`DIR/evals/<row>/<suite>/episodes.jsonl`),
its success on each state; then how many rows succeed on each state, and
the phi coefficient (the correlation of two success vectors) between
every two rows. Rows that succeed or fail on every state have no phi.

    python outcome_agreement.py EXPERIMENT_DIR [SUITE]   (SUITE: dg-test)
"""

import json
import sys
from pathlib import Path

import numpy as np


def outcomes(path):
    return {json.loads(line)["state"]: json.loads(line)["success"] for line in open(path)}


def main(root, suite):
    rows = {}
    for path in sorted(Path(root, "evals").glob(f"*/{suite}/episodes.jsonl")):
        rows[path.parent.parent.name] = outcomes(path)
    states = sorted(set.intersection(*(set(r) for r in rows.values())))
    names = list(rows)
    success = np.array([[rows[n][s] for s in states] for n in names], dtype=float)
    print(f"{len(names)} rows on the {len(states)} states of {suite} they all have")
    per_state = success.sum(0).astype(int)
    print("states by how many rows succeed on them:", np.bincount(per_state, minlength=len(names) + 1).tolist())
    varied = success.std(1) > 0
    phi = np.full((len(names), len(names)), np.nan)
    phi[np.ix_(varied, varied)] = np.corrcoef(success[varied])
    width = max(len(n) for n in names)
    print(" " * width, " ".join(f"{k:>5d}" for k in range(len(names))))
    for k, name in enumerate(names):
        cells = " ".join("    -" if np.isnan(v) else f"{v:5.2f}" for v in phi[k])
        print(f"{name:>{width}} {cells}  ({k}: {int(success[k].sum())} of {len(states)})")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "dg-test")
