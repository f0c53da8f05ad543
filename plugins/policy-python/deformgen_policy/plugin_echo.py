"""Plugin processes that do nothing, to time the transport.

    python -m deformgen_policy.plugin_echo warp|perturb --as NAME [--run RUN]

``warp`` answers every call with the trajectory it was given; ``perturb``
with the state it was given. Prints ``serving ...`` once it serves.
"""

import argparse

import numpy as np

from .plugin_server import PerturbServer, WarpServer


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kind", choices=["warp", "perturb"])
    parser.add_argument("--as", dest="name", default="echo", help="the name the host reaches it by (iox2:NAME)")
    parser.add_argument("--run", default="default", help="the host run it serves")
    args = parser.parse_args()
    if args.kind == "warp":
        server = WarpServer(args.name, lambda inp: inp.trajectory, plugin_name="echo-warp", run=args.run)
    else:
        server = PerturbServer(args.name, lambda inp: np.array(inp.positions), plugin_name="echo-perturb", run=args.run)
    server.serve(on_ready=lambda: print(f"serving echo-{args.kind} as iox2:{args.name}", flush=True))


if __name__ == "__main__":
    main()
