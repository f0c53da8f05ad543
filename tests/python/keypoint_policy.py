"""A policy server that holds the arm and logs the object keypoints it is sent.

    python keypoint_policy.py SERVICE|ws:PORT LOG KEYPOINTS images|none

Each observation must carry KEYPOINTS keypoints (3 finite float32 each)
and images exactly when asked for (`images`: both cameras, `none`: no
camera); otherwise `act` raises, which fails the episode. Every
observation's frame and keypoints (and its front image's bytes, when it
has images) go to LOG as a JSON line, to be checked against the rollout's
recorded particles.
"""

import json
import sys

import numpy as np

from deformgen_policy import PolicyServer


def main():
    service, log, keypoints, images = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    out = open(log, "w")

    def act(obs):
        environment = np.asarray(obs.environment_state)
        if environment.shape != (3 * keypoints,) or environment.dtype != np.float32:
            raise ValueError(f"environment_state {environment.shape} {environment.dtype}, not ({3 * keypoints},) float32")
        if not np.isfinite(environment).all():
            raise ValueError("environment_state is not finite")
        has_images = obs.front is not None and obs.wrist is not None
        if has_images != (images == "images"):
            raise ValueError(f"images sent: {has_images}, asked for: {images}")
        line = {"episode": obs.episode, "frame": obs.frame, "environment_state": environment.tolist()}
        if has_images:
            line["front"] = np.asarray(obs.front, dtype=np.uint8).reshape(-1).tolist()
        out.write(json.dumps(line) + "\n")
        out.flush()
        return np.tile(np.array(obs.state, dtype=np.float32), (5, 1))

    if service.startswith("ws:"):
        from deformgen_policy.openpi_server import bound_port, serve_openpi

        serve_openpi(act, "127.0.0.1", int(service[3:]), {}, lambda server: print(f"ready on ws://127.0.0.1:{bound_port(server)}", flush=True))
        return
    server = PolicyServer(service, act)
    print("ready", flush=True)
    server.serve()


if __name__ == "__main__":
    main()
