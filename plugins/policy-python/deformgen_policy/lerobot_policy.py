"""Serve a LeRobot policy checkpoint (ACT, Diffusion, SmolVLA, ...) to a
deformgen host over iceoryx2. Needs ``lerobot`` (0.4) and torch.

    python -m deformgen_policy.lerobot_policy CHECKPOINT --service deformgen/default/policy

CHECKPOINT is a folder written by ``lerobot-train`` (its
``pretrained_model``) on a deformgen dataset, so the policy's inputs are
``observation.state``, ``observation.images.front`` and
``observation.images.wrist``. Each observation goes through the
checkpoint's own pre-processor (normalisation), the policy predicts an
action chunk, and the post-processor un-normalises it.
"""

import argparse
import sys

import numpy as np

STATE = "observation.state"
CAMERAS = {"front": "observation.images.front", "wrist": "observation.images.wrist"}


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
        """The policy's input batch of one observation (images to (1, 3, H, W) in [0, 1])."""
        torch = self.torch
        batch = {
            STATE: torch.from_numpy(np.array(obs.state, dtype=np.float32))[None],
            "task": [obs.task],
        }
        for name, key in CAMERAS.items():
            image = np.array(getattr(obs, name), dtype=np.float32) / 255.0
            batch[key] = torch.from_numpy(image).permute(2, 0, 1)[None]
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

    policy = LeRobotPolicy(args.checkpoint, args.device, args.horizon)
    print(f"serving {args.checkpoint} on {args.service}", flush=True)
    PolicyServer(args.service, policy, max_horizon=256).serve()


if __name__ == "__main__":
    sys.exit(main())
