"""An echo policy: answers every observation with its own state repeated,
over iceoryx2 or the OpenPI websocket. For checking a connection and for
round-trip benchmarks.

    python -m deformgen_policy.echo --service deformgen/default/policy
    python -m deformgen_policy.echo --ws-port 8000
"""

import argparse
import sys

import numpy as np


def echo(horizon: int):
    """An ``act`` returning ``horizon`` copies of the observed state."""

    def act(obs):
        return np.tile(np.asarray(obs.state, dtype=np.float32), (horizon, 1))

    return act


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--service", help="serve this iceoryx2 service")
    parser.add_argument("--ws-port", type=int, help="serve the OpenPI websocket protocol here (0: any free port, printed)")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--horizon", type=int, default=10)
    args = parser.parse_args(argv)
    if (args.service is None) == (args.ws_port is None):
        parser.error("give exactly one of --service and --ws-port")
    act = echo(args.horizon)
    if args.service is not None:
        from .server import PolicyServer

        server = PolicyServer(args.service, act, max_horizon=args.horizon)
        print(f"echoing on {args.service}", flush=True)
        server.serve()
    else:
        from .openpi_server import bound_port, serve_openpi

        serve_openpi(
            act,
            args.host,
            args.ws_port,
            {"policy": "echo"},
            lambda server: print(f"echoing on ws://{args.host}:{bound_port(server)}", flush=True),
        )


if __name__ == "__main__":
    sys.exit(main())
