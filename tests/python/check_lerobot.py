"""Loads a deformgen v3.0 dataset with LeRobot's own reader and checks the
frames it returns (needs `lerobot` 0.4.4, which pulls torch).

    python check_lerobot.py ROOT
"""

import json
import sys
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDataset


def main(root):
    info = json.loads((Path(root) / "meta/info.json").read_text())
    cameras = [c for c in ["front", "wrist"] if f"observation.images.{c}" in info["features"]]
    height, width = info["features"]["observation.images.front"]["shape"][:2] if cameras else (0, 0)
    environment = info["features"]["observation.environment_state"]["shape"]
    # PyAV decodes without a system FFmpeg (torchcodec, the default, needs one).
    dataset = LeRobotDataset("deformgen/check", root=root, video_backend="pyav")
    assert dataset.num_episodes == info["total_episodes"], dataset.num_episodes
    assert len(dataset) == info["total_frames"], len(dataset)
    for index in [0, len(dataset) // 2, len(dataset) - 1]:
        item = dataset[index]
        assert tuple(item["observation.state"].shape) == (8,), item["observation.state"].shape
        assert tuple(item["action"].shape) == (8,), item["action"].shape
        shape = tuple(item["observation.environment_state"].shape)
        assert shape == tuple(environment), shape
        for camera in cameras:
            image = item[f"observation.images.{camera}"]
            assert tuple(image.shape) == (3, height, width), image.shape
            assert 0.0 <= float(image.min()) and float(image.max()) <= 1.0
        assert isinstance(item["task"], str) and item["task"], item["task"]
    print(
        f"LeRobotDataset ok: {dataset.num_episodes} episodes, {len(dataset)} frames, "
        f"{len(cameras)} cameras 3x{height}x{width}, environment state {environment}"
    )


if __name__ == "__main__":
    main(sys.argv[1])
