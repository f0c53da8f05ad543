"""A bridge from a deformgen host's shared memory to an OpenPI policy server.

    python -m deformgen_policy.openpi_bridge --service deformgen/default/policy --server ws://HOST:8000

Each observation is sent with openpi-client's ``WebsocketClientPolicy`` as
``observation/image``, ``observation/wrist_image`` (when the host sends
images), ``observation/state``, ``observation/environment_state`` and
``prompt``, and the server's ``actions`` are passed back. (The host can
also speak to an OpenPI server directly with ``--policy ws://HOST:PORT``;
the bridge is for hosts on other machines or policies that expect
openpi-client's own framing.)
"""

import argparse
import sys

import numpy as np

from .openpi_server import ENVIRONMENT_KEY, IMAGE_KEY, PROMPT_KEY, STATE_KEY, WRIST_IMAGE_KEY
from .server import PolicyServer


def bridge(client):
    """An ``act`` that asks ``client`` (an openpi-client policy)."""

    def act(obs):
        request = {
            STATE_KEY: np.array(obs.state),
            ENVIRONMENT_KEY: np.array(obs.environment_state),
            PROMPT_KEY: obs.task,
            "episode": obs.episode,
            "frame": obs.frame,
        }
        if obs.front is not None:
            request[IMAGE_KEY] = np.array(obs.front)
            request[WRIST_IMAGE_KEY] = np.array(obs.wrist)
        reply = client.infer(request)
        actions = np.asarray(reply["actions"], dtype=np.float32)
        return None if actions.shape[0] == 0 else actions

    return act


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--service", required=True, help="the iceoryx2 service to serve")
    parser.add_argument("--server", required=True, help="the OpenPI server, ws://HOST:PORT")
    args = parser.parse_args(argv)
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    client = WebsocketClientPolicy(args.server)
    # Said once the service exists, so that a client started on this line finds it.
    server = PolicyServer(args.service, bridge(client))
    print(f"bridging {args.service} to {args.server}", flush=True)
    server.serve()


if __name__ == "__main__":
    sys.exit(main())
