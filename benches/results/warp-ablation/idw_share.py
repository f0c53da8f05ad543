"""How local the K = N deformation field is: over the demonstration's
manipulation frames, the share of the inverse-distance weight (1 / (d +
1e-6), all particles of the source state) that falls on the particles
within 3 cm of the query point, at the tool centre point and at the
flange 0.172 m behind it along the tool's z.

    python idw_share.py DEMO.json SOURCE_STATE.npy

DEMO.json is a bundled demonstration (commands [x, y, z, qw, qx, qy, qz,
gripper] of the tool centre point); SOURCE_STATE.npy the run's
`states/source.npy`."""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from synthesis_failures import grasp_frame  # noqa: E402

TOOL_OFFSET_M = 0.172
NEAR_M = 0.03


def tool_z(q):
    """The tool's z axis in the world for the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def main():
    commands = np.array(json.load(open(sys.argv[1]))["commands"])
    source = np.load(sys.argv[2])
    for name, offset in (("tool centre point", 0.0), ("flange", TOOL_OFFSET_M)):
        shares = []
        for pose in commands[grasp_frame(commands) :]:
            query = pose[:3] - offset * tool_z(pose[3:7])
            d = np.linalg.norm(source - query, axis=1)
            w = 1.0 / (d + 1e-6)
            shares.append(w[d < NEAR_M].sum() / w.sum())
        print(
            f"{name}: weight share within {NEAR_M * 100:.0f} cm over "
            f"{len(shares)} manipulation frames: median {np.median(shares):.3f}, "
            f"at the grasp {shares[0]:.3f}, largest {max(shares):.3f}"
        )


if __name__ == "__main__":
    main()
