"""Writes an untrained LeRobot ACT checkpoint for a deformgen dataset: the
dataset's features and statistics, random weights (no download).

    python make_act_checkpoint.py DATASET OUT
"""

import sys

from lerobot.configs.types import FeatureType
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.datasets.utils import dataset_to_policy_features
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors


def main():
    dataset, out = sys.argv[1], sys.argv[2]
    meta = LeRobotDatasetMetadata("deformgen/rope", root=dataset)
    features = dataset_to_policy_features(meta.features)
    outputs = {k: f for k, f in features.items() if f.type is FeatureType.ACTION}
    inputs = {k: f for k, f in features.items() if k not in outputs}
    config = ACTConfig(
        input_features=inputs,
        output_features=outputs,
        chunk_size=10,
        n_action_steps=10,
        device="cpu",
        pretrained_backbone_weights=None,
    )
    policy = ACTPolicy(config)
    pre, post = make_pre_post_processors(config, dataset_stats=meta.stats)
    policy.save_pretrained(out)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
