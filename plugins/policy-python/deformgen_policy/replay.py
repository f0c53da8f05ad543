"""A replay policy: plays back the actions of a LeRobot dataset (v3.0 or
v2.1), episode by episode, whatever it observes.

    python -m deformgen_policy.replay DATASET --service deformgen/default/policy
    python -m deformgen_policy.replay DATASET --ws-port 8000

Evaluation episode e replays dataset episode e modulo the dataset's
episodes; at frame f it answers the actions f .. f + horizon - 1, and ends
the episode after the last.
"""

import argparse
import glob
import os
import sys

import numpy as np


def load_actions(dataset: str):
    """Every episode's actions, in episode order, as (length, 8) float32 arrays."""
    import pyarrow.parquet as pq

    files = sorted(glob.glob(os.path.join(dataset, "data", "**", "*.parquet"), recursive=True))
    if not files:
        raise SystemExit(f"{dataset}: no data/**/*.parquet; give a LeRobot dataset folder")
    episodes = {}
    for path in files:
        table = pq.read_table(path, columns=["episode_index", "frame_index", "action"])
        index = table.column("episode_index").to_numpy()
        frame = table.column("frame_index").to_numpy()
        action = np.asarray(table.column("action").to_pylist(), dtype=np.float32)
        for e in np.unique(index):
            rows = index == e
            order = np.argsort(frame[rows])
            episodes[int(e)] = action[rows][order]
    return [episodes[e] for e in sorted(episodes)]


class Replay:
    """The policy: ``act(obs)`` gives the recorded actions from the observed frame on."""

    def __init__(self, episodes, horizon: int):
        self.episodes = episodes
        self.horizon = horizon

    def __call__(self, obs):
        actions = self.episodes[obs.episode % len(self.episodes)]
        if obs.frame >= len(actions):
            return None
        return actions[obs.frame : obs.frame + self.horizon]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", help="a LeRobot dataset folder")
    parser.add_argument("--service", help="serve this iceoryx2 service")
    parser.add_argument("--ws-port", type=int, help="serve the OpenPI websocket protocol here (0: any free port, printed)")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--horizon", type=int, default=50, help="actions per answer")
    args = parser.parse_args(argv)
    if (args.service is None) == (args.ws_port is None):
        parser.error("give exactly one of --service and --ws-port")
    policy = Replay(load_actions(args.dataset), args.horizon)
    lengths = [len(a) for a in policy.episodes]
    if args.service is not None:
        from .server import PolicyServer

        server = PolicyServer(args.service, policy, max_horizon=args.horizon)
        print(f"replaying {len(lengths)} episodes on {args.service}", flush=True)
        server.serve()
    else:
        from .openpi_server import bound_port, serve_openpi

        def ready(server):
            print(f"replaying {len(lengths)} episodes on ws://{args.host}:{bound_port(server)}", flush=True)

        serve_openpi(policy, args.host, args.ws_port, {"policy": "replay", "episodes": lengths}, ready)


if __name__ == "__main__":
    sys.exit(main())
