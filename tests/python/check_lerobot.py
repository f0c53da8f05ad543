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
    height, width, _ = info["features"]["observation.images.front"]["shape"]
    # PyAV decodes without a system FFmpeg (torchcodec, the default, needs one).
    dataset = LeRobotDataset("deformgen/check", root=root, video_backend="pyav")
    assert dataset.num_episodes == info["total_episodes"], dataset.num_episodes
    assert len(dataset) == info["total_frames"], len(dataset)
    for index in [0, len(dataset) // 2, len(dataset) - 1]:
        item = dataset[index]
        assert tuple(item["observation.state"].shape) == (8,), item["observation.state"].shape
        assert tuple(item["action"].shape) == (8,), item["action"].shape
        for camera in ["front", "wrist"]:
            image = item[f"observation.images.{camera}"]
            assert tuple(image.shape) == (3, height, width), image.shape
            assert 0.0 <= float(image.min()) and float(image.max()) <= 1.0
        assert isinstance(item["task"], str) and item["task"], item["task"]
    print(f"LeRobotDataset ok: {dataset.num_episodes} episodes, {len(dataset)} frames, images 3x{height}x{width}")


if __name__ == "__main__":
    main(sys.argv[1])
