"""Runs the Ray launcher's `generate` on a two-node cluster simulated on
this machine (Ray's own cluster utilities: a head and a worker node, one
CPU each), and prints where each shard ran as JSON.

    python ray_two_nodes.py -- <launcher generate arguments after --address>
"""

import json
import os
import sys

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

from ray.cluster_utils import Cluster  # noqa: E402

from deformgen_policy import ray as launcher  # noqa: E402


def main(argv):
    cut = argv.index("--")
    rest = argv[cut + 1 :]
    memory = 80 * 1024 * 1024
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "include_dashboard": False, "object_store_memory": memory},
    )
    try:
        cluster.add_node(num_cpus=1, object_store_memory=memory)
        cluster.wait_for_nodes()
        code = launcher.main(["generate", "--address", cluster.address, *rest])
    finally:
        cluster.shutdown()
    if code != 0:
        return code
    out = rest[rest.index("--out") + 1]
    with open(out + ".shards/ray-run.json") as f:
        report = json.load(f)
    print(json.dumps({"nodes": sorted({s["node"] for s in report["shards"]}), "shards": len(report["shards"])}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
