"""Watch a deformgen host's particle stream.

    python -m deformgen_policy.watch --run default [--frames N] [--jsonl]

Prints one line per frame (job, frame, particles, centroid); with
``--frames N`` it exits after N frames.
"""

import argparse
import ctypes
import json
import sys
import time

import iceoryx2 as iox2
import numpy as np

from .payloads import ParticleFrameHeader

BUFFER = 512


def subscribe(run: str):
    """A subscriber of ``deformgen/<run>/particles``."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = (
        iox2.NodeBuilder.new()
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    service = (
        node.service_builder(iox2.ServiceName.new(f"deformgen/{run}/particles"))
        .publish_subscribe(iox2.Slice[ctypes.c_float])
        .user_header(ParticleFrameHeader)
        .open()
    )
    return node, service.subscriber_builder().buffer_size(BUFFER).create()


def frames(subscriber, idle_sleep=0.0005):
    """Yields (header, positions) per frame; positions is an (N, 3) copy."""
    while True:
        sample = subscriber.receive()
        if sample is None:
            time.sleep(idle_sleep)
            continue
        header = sample.user_header().contents
        n = header.particle_count
        # Sizes from the header: the 0.10 Slice length counts bytes.
        view = (ctypes.c_float * (3 * n)).from_address(sample.payload().data_ptr)
        positions = np.frombuffer(view, dtype=np.float32).reshape(n, 3).copy()
        record = (header.job, header.frame, header.sim_time, n)
        del view
        sample.delete()
        yield record, positions


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", default="default")
    parser.add_argument("--frames", type=int, help="exit after this many frames")
    args = parser.parse_args(argv)
    _node, subscriber = subscribe(args.run)
    print(json.dumps({"ready": True}), flush=True)
    seen = 0
    for (job, frame, sim_time, n), positions in frames(subscriber):
        centroid = positions.mean(axis=0).tolist() if n else [0.0, 0.0, 0.0]
        print(
            json.dumps({"job": job, "frame": frame, "sim_time": sim_time, "particles": n, "centroid": centroid}),
            flush=True,
        )
        seen += 1
        if args.frames is not None and seen >= args.frames:
            break


if __name__ == "__main__":
    sys.exit(main())
