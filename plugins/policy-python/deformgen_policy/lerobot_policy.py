"""Serve a LeRobot policy checkpoint (ACT, Diffusion, SmolVLA, ...) to a
deformgen host over iceoryx2. Needs ``lerobot`` (0.4) and torch.

    python -m deformgen_policy.lerobot_policy CHECKPOINT --service deformgen/default/policy

CHECKPOINT is a folder written by ``lerobot-train`` (its
``pretrained_model``) on a deformgen dataset. The policy's input batch is
built from the checkpoint's own ``input_features``, whatever subset of
these it was trained on:

- ``observation.state``: the arm's state (8 values);
- ``observation.environment_state``: the object keypoints (3 x K values),
  which every observation carries;
- ``observation.images.front`` and ``observation.images.wrist``: the
  cameras, which observations carry only when ``eval`` renders them
  (``--cameras both``, its default) at the size the checkpoint was
  trained on (``--size WxH``).

A feature the checkpoint needs but the observation lacks, or has in
another shape, is refused on the first observation with an error naming
the feature and the ``eval`` flag that provides it; the host fails the
episode with that message. A feature deformgen never provides is refused
when the checkpoint is loaded.

Each observation goes through the checkpoint's own pre-processor
(normalisation), the policy predicts an action chunk, and the
post-processor un-normalises it.
"""

import argparse
import sys

import numpy as np

STATE = "observation.state"
ENVIRONMENT = "observation.environment_state"
IMAGE_PREFIX = "observation.images."
CAMERAS = ("front", "wrist")


class UnsupportedFeature(ValueError):
    """The checkpoint needs an input deformgen observations never hold."""


class MissingFeature(ValueError):
    """The checkpoint needs an input this observation lacks or holds in
    another shape; the message names the ``eval`` flag that provides it."""


def feature_reader(key: str, shape):
    """A function from an observation to the (unbatched) numpy array of
    feature ``key`` of ``shape``, or raises UnsupportedFeature."""
    shape = tuple(int(n) for n in shape)
    if key == STATE:
        return lambda obs: vector(obs.state, key, shape, "the arm's state has 8 values in every deformgen dataset")
    if key == ENVIRONMENT:
        hint = "evaluate the task file the dataset was generated with (its [observation] keypoints)"
        return lambda obs: vector(obs.environment_state, key, shape, hint)
    if key.startswith(IMAGE_PREFIX) and key[len(IMAGE_PREFIX) :] in CAMERAS:
        camera = key[len(IMAGE_PREFIX) :]
        return lambda obs: image(getattr(obs, camera), key, shape)
    known = ", ".join([STATE, ENVIRONMENT] + [IMAGE_PREFIX + c for c in CAMERAS])
    raise UnsupportedFeature(f"the checkpoint needs input {key}, which deformgen observations never hold (they hold {known})")


def vector(values, key: str, shape, hint: str) -> np.ndarray:
    """``values`` as float32 of ``shape``, or MissingFeature saying ``hint``."""
    array = np.asarray(values, dtype=np.float32)
    if array.shape != shape:
        raise MissingFeature(f"the checkpoint needs {key} of shape {shape}, the observation has {array.shape}: {hint}")
    return np.array(array)


def image(pixels, key: str, shape) -> np.ndarray:
    """An (H, W, 3) uint8 camera image as (3, H, W) float32 in [0, 1], the
    checkpoint's ``shape``, or MissingFeature naming the ``eval`` flag."""
    if pixels is None:
        raise MissingFeature(f"the checkpoint needs {key}, the observation has no cameras: evaluate with eval --cameras both")
    height, width = pixels.shape[:2]
    if (3, height, width) != shape:
        raise MissingFeature(
            f"the checkpoint needs {key} of shape {shape}, the observation's is (3, {height}, {width}): evaluate with eval --size {shape[2]}x{shape[1]}"
        )
    return np.transpose(np.asarray(pixels, dtype=np.float32) / 255.0, (2, 0, 1))


class LeRobotPolicy:
    """``act(obs)`` for a LeRobot checkpoint."""

    def __init__(self, checkpoint: str, device: str = "cpu", horizon=None):
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        self.torch = torch
        self.device = torch.device(device)
        config = PreTrainedConfig.from_pretrained(checkpoint)
        config.device = device
        self.readers = {key: feature_reader(key, feature.shape) for key, feature in config.input_features.items()}
        policy_class = get_policy_class(config.type)
        self.policy = policy_class.from_pretrained(checkpoint, config=config).to(self.device).eval()
        self.pre, self.post = make_pre_post_processors(
            self.policy.config,
            checkpoint,
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        self.horizon = horizon
        self.episode = None

    def batch(self, obs):
        """The policy's input batch of one observation: each of the
        checkpoint's input features, batched, and the task's text."""
        batch = {key: self.torch.from_numpy(read(obs))[None] for key, read in self.readers.items()}
        batch["task"] = [obs.task]
        return batch

    def __call__(self, obs):
        torch = self.torch
        if obs.episode != self.episode or obs.frame == 0:
            self.policy.reset()
            self.episode = obs.episode
        with torch.inference_mode():
            batch = self.pre(self.batch(obs))
            if hasattr(self.policy, "predict_action_chunk"):
                chunk = self.policy.predict_action_chunk(batch)[0]
            else:
                chunk = self.policy.select_action(batch)
            actions = self.post(chunk).to("cpu").numpy().astype(np.float32)
        actions = actions.reshape(-1, actions.shape[-1])
        if self.horizon is not None:
            actions = actions[: self.horizon]
        return unit_quaternions(actions)


def unit_quaternions(actions: np.ndarray) -> np.ndarray:
    """Actions with their quaternions (columns 3..7) normalised and the
    gripper clipped to [0, 1]: a learned policy's outputs are close to
    valid, and the host refuses anything that is not exactly."""
    out = np.array(actions, dtype=np.float32)
    q = out[:, 3:7]
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    out[:, 3:7] = q / np.where(norm > 0, norm, 1.0)
    out[:, 7] = np.clip(out[:, 7], 0.0, 1.0)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="a LeRobot pretrained_model folder (or hub id)")
    parser.add_argument("--service", required=True, help="the iceoryx2 service to serve")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--horizon", type=int, help="actions per answer (default: the policy's chunk)")
    args = parser.parse_args(argv)
    from .server import PolicyServer

    try:
        policy = LeRobotPolicy(args.checkpoint, args.device, args.horizon)
    except UnsupportedFeature as e:
        print(f"cannot serve {args.checkpoint}: {e}", file=sys.stderr)
        return 2
    inputs = ", ".join(policy.readers)
    # Said once the service exists, so that a client started on this line finds it.
    server = PolicyServer(args.service, policy, max_horizon=256)
    print(f"serving {args.checkpoint} (inputs {inputs}) on {args.service}", flush=True)
    server.serve()


if __name__ == "__main__":
    sys.exit(main())
