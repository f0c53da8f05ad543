"""A policy server that misbehaves on purpose, for the host's fault tests.

    python fault_policy.py SERVICE MODE [N]
    python fault_policy.py ws:PORT MODE [N]

It answers with a valid action (hold the observed state) until request N,
then, by MODE: `die` kills its own process, `hang` stops answering,
`nan`, `length` and `quaternion` answer an invalid chunk, `raise` raises in
act. `wrong-layout` offers the service with a request header of the wrong
size and never answers. With `ws:PORT` it serves the OpenPI websocket
protocol instead (port 0: any free one), and prints its address.
"""

import ctypes
import os
import signal
import sys
import time

import numpy as np

from deformgen_policy import PolicyServer
from deformgen_policy import payloads


def main():
    service, mode = sys.argv[1], sys.argv[2]
    after = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    if mode == "wrong-layout":
        serve_wrong_layout(service)
        return
    seen = {"n": 0}

    def act(obs):
        seen["n"] += 1
        hold = np.array(obs.state, dtype=np.float32)
        if seen["n"] <= after:
            return np.tile(hold, (5, 1))
        if mode == "die":
            os.kill(os.getpid(), signal.SIGKILL)
        if mode == "hang":
            time.sleep(3600)
        if mode == "nan":
            bad = np.tile(hold, (5, 1))
            bad[2, 1] = np.nan
            return bad
        if mode == "length":
            return np.tile(hold[:7], (5, 1))
        if mode == "quaternion":
            bad = np.tile(hold, (5, 1))
            bad[:, 3:7] *= 2.0
            return bad
        if mode == "raise":
            raise RuntimeError("the model is not loaded")
        raise SystemExit(f"unknown mode {mode}")

    if service.startswith("ws:"):
        from deformgen_policy.openpi_server import bound_port, serve_openpi

        port = int(service[3:])
        serve_openpi(act, "127.0.0.1", port, {}, lambda server: print(f"ready on ws://127.0.0.1:{bound_port(server)}", flush=True))
        return
    server = PolicyServer(service, act)
    print("ready", flush=True)
    server.serve()


class ShortRequestHeader(ctypes.Structure):
    """The request header with a task field of the wrong size."""

    _fields_ = [f for f in payloads.PolicyRequestHeader._fields_ if f[0] != "task"] + [
        ("task", ctypes.c_uint8 * 128)
    ]

    @staticmethod
    def type_name():
        return payloads.PolicyRequestHeader.type_name()


def serve_wrong_layout(service):
    import iceoryx2 as iox2

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    port_factory = (
        node.service_builder(iox2.ServiceName.new(service))
        .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_float])
        .request_header(ShortRequestHeader)
        .response_header(payloads.PolicyResponseHeader)
        .open_or_create()
    )
    server = port_factory.server_builder().create()
    print("ready", flush=True)
    while server is not None:
        time.sleep(0.1)


if __name__ == "__main__":
    main()
