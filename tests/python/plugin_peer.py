"""Plugin processes for the host's tests, on the Python SDK.

    python plugin_peer.py MODE NAME RUN [VERSION]

MODE:
  lift       a perturbation that lifts the state by 2 mm (then the host settles it)
  bad-count  a perturbation answering one particle short
  wrong-kind a perturbation answering with a warped trajectory
  identity-warp  a warp answering the trajectory unchanged
  fails-first  a warp that refuses its first call and answers the others unchanged
  nan-warp   a warp answering NaN positions
  raise      a warp that raises
  wrong-layout  a service with a request header of the wrong size, never answering

Prints a line with "serving" once it serves.
"""

import ctypes
import itertools
import sys
import threading

import numpy as np

from deformgen_policy import payloads
from deformgen_policy.plugin_server import (
    PerturbServer,
    PluginError,
    WarpServer,
    plugin_service,
)


def lift(inp):
    out = np.array(inp.positions, dtype=np.float32)
    out[:, 2] += 0.002
    return out


class BadCount(PerturbServer):
    def _call(self, header, address):
        return payloads.ResponseKind.EDITED, np.zeros((header.particles - 1, 3), dtype=np.float32)


class WrongKind(PerturbServer):
    def _call(self, header, address):
        return payloads.ResponseKind.WARPED, np.zeros((3, 8), dtype=np.float32)


def identity_warp(inp):
    return np.array(inp.trajectory, dtype=np.float32)


def fails_first():
    calls = itertools.count(1)

    def warp(inp):
        if next(calls) == 1:
            raise PluginError("refused on purpose")
        return identity_warp(inp)

    return warp


def nan_warp(inp):
    out = np.array(inp.trajectory, dtype=np.float32)
    out[len(out) // 2, 0] = np.nan
    return out


def raising(inp):
    raise RuntimeError("this warp always fails")


def wrong_layout(name, run):
    import iceoryx2 as iox2

    class Short(ctypes.Structure):
        _fields_ = [("kind", ctypes.c_uint32)]

        @staticmethod
        def type_name():
            return "deformgen::PluginRequestHeader.v1"

    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    factory = (
        node.service_builder(iox2.ServiceName.new(plugin_service(run, name)))
        .request_response(iox2.Slice[ctypes.c_float], iox2.Slice[ctypes.c_float])
        .request_header(Short)
        .response_header(payloads.PluginResponseHeader)
        .open_or_create()
    )
    server = factory.server_builder().create()
    print("serving a wrong layout", flush=True)
    # It never answers: it holds the service until the test kills it.
    threading.Event().wait()
    del server


def main():
    mode, name, run = sys.argv[1], sys.argv[2], sys.argv[3]
    version = sys.argv[4] if len(sys.argv) > 4 else "0.1.0"
    if mode == "wrong-layout":
        wrong_layout(name, run)
        return
    servers = {
        "lift": lambda: PerturbServer(name, lift, plugin_name="lift", version=version, run=run),
        "bad-count": lambda: BadCount(name, lift, plugin_name="bad-count", run=run),
        "wrong-kind": lambda: WrongKind(name, lift, plugin_name="wrong-kind", run=run),
        "identity-warp": lambda: WarpServer(
            name, identity_warp, plugin_name="identity-warp", version=version, run=run
        ),
        "fails-first": lambda: WarpServer(name, fails_first(), plugin_name="fails-first", run=run),
        "nan-warp": lambda: WarpServer(name, nan_warp, plugin_name="nan-warp", run=run),
        "raise": lambda: WarpServer(name, raising, plugin_name="raise", run=run),
    }
    server = servers[mode]()
    ended = server.serve(on_ready=lambda: print(f"serving {mode} {version}", flush=True))
    print(f"ended: {ended}", flush=True)


if __name__ == "__main__":
    main()
