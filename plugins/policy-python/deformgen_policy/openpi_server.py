"""Serve an ``act(obs)`` function over the OpenPI websocket protocol.

The server sends one msgpack metadata message when a client connects,
then answers each msgpack observation with ``{"actions": (H, 8) array,
"server_timing": {...}}``, using openpi-client's msgpack helpers. A
failing ``act`` sends its traceback as a text frame and closes, as OpenPI's
own server does. ``GET /healthz`` answers 200.
"""

import http
import time
import traceback

import numpy as np
from openpi_client import msgpack_numpy
from websockets.sync.server import serve

from .server import Observation

IMAGE_KEY = "observation/image"
WRIST_IMAGE_KEY = "observation/wrist_image"
STATE_KEY = "observation/state"
ENVIRONMENT_KEY = "observation/environment_state"
PROMPT_KEY = "prompt"


def observation_from_openpi(obs: dict) -> Observation:
    """The :class:`Observation` of an OpenPI observation dict as deformgen sends it."""
    return Observation(
        episode=int(obs.get("episode", 0)),
        frame=int(obs.get("frame", 0)),
        sim_time=int(obs.get("frame", 0)) / 30.0,
        task=str(obs.get(PROMPT_KEY, "")),
        state=np.asarray(obs[STATE_KEY], dtype=np.float32),
        front=np.asarray(obs[IMAGE_KEY]) if IMAGE_KEY in obs else None,
        wrist=np.asarray(obs[WRIST_IMAGE_KEY]) if WRIST_IMAGE_KEY in obs else None,
        environment_state=np.asarray(obs.get(ENVIRONMENT_KEY, ()), dtype=np.float32),
    )


def _health(connection, request):
    if request.path == "/healthz":
        return connection.respond(http.HTTPStatus.OK, "OK\n")
    return None


def bound_port(server):
    """The TCP port ``server`` listens on: the one the system chose when asked for port 0."""
    return server.socket.getsockname()[1]


def serve_openpi(act, host="127.0.0.1", port=8000, metadata=None, ready=None):
    """Serves ``act`` (taking an :class:`Observation`) until interrupted."""
    packer = msgpack_numpy.Packer()

    def handler(websocket):
        websocket.send(packer.pack(metadata or {}))
        for message in websocket:
            started = time.monotonic()
            try:
                obs = observation_from_openpi(msgpack_numpy.unpackb(message))
                actions = act(obs)
                if actions is None:
                    actions = np.zeros((0, 8), dtype=np.float32)
                reply = {
                    "actions": np.ascontiguousarray(actions, dtype=np.float32),
                    "server_timing": {"infer_ms": 1000 * (time.monotonic() - started)},
                }
                websocket.send(packer.pack(reply))
            except Exception:
                websocket.send(traceback.format_exc())
                websocket.close()
                return

    with serve(
        handler, host, port, compression=None, max_size=None, process_request=_health
    ) as server:
        if ready is not None:
            ready(server)
        server.serve_forever()
