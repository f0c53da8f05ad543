"""Reads what `deformgen generate` wrote with the users' own tools (pyarrow,
pandas, PyAV, mcap) and checks it against the formats: LeRobot v3.0, v2.1
and MCAP with Foxglove schemas. Exits non-zero with the failed check.

    python check_datasets.py v3 ROOT
    python check_datasets.py v21 ROOT
    python check_datasets.py mcap DIR EPISODES
    python check_datasets.py keypoints ROOT MCAPDIR
    python check_datasets.py observed LOG MCAP INFO.json
    python check_datasets.py frame ROOT EPISODE FRAME CAMERA SAME.png OTHER.png
"""

import json
import sys
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

STATS = ["min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"]
CAMERAS = ["observation.images.front", "observation.images.wrist"]
ENVIRONMENT = "observation.environment_state"
SCALARS = {
    "timestamp": pa.float32(),
    "frame_index": pa.int64(),
    "episode_index": pa.int64(),
    "index": pa.int64(),
    "task_index": pa.int64(),
}


def check(condition, message):
    if not condition:
        raise SystemExit(f"check failed: {message}")


def cameras(features):
    """The camera features a dataset has: both or none."""
    present = [c for c in CAMERAS if c in features]
    check(present in ([], CAMERAS), f"cameras {present}: both or none")
    return present


def check_environment(info):
    """observation.environment_state: 3 float32 per keypoint, named after the keypoints' particles."""
    feature = info["features"][ENVIRONMENT]
    indices = info["keypoint_indices"]
    check(len(indices) > 0 and len(set(indices)) == len(indices), f"keypoint_indices {indices}")
    check(feature["dtype"] == "float32" and feature["shape"] == [3 * len(indices)], f"{ENVIRONMENT}: {feature}")
    names = [f"p{i}.{c}" for i in indices for c in "xyz"]
    check(feature["names"] == names, f"{ENVIRONMENT} names follow keypoint_indices")
    return 3 * len(indices)


def check_frames(table, fps, where, environment_dim):
    """The frame columns of formats.md, their dtypes, and timestamp = frame_index / fps."""
    schema = table.schema
    for key, dim in [("observation.state", 8), ("action", 8), (ENVIRONMENT, environment_dim)]:
        t = schema.field(key).type
        check(
            pa.types.is_fixed_size_list(t) and t.list_size == dim and t.value_type == pa.float32(),
            f"{where}: {key} is {t}, not fixed_size_list<float32>[{dim}]",
        )
    for key, dtype in SCALARS.items():
        check(schema.field(key).type == dtype, f"{where}: {key} is {schema.field(key).type}, not {dtype}")
    frame = table.column("frame_index").to_numpy()
    stamp = table.column("timestamp").to_numpy()
    check(np.array_equal(stamp, (frame / fps).astype(np.float32)), f"{where}: timestamp != frame_index / fps")
    frame_df = table.to_pandas()
    check(len(frame_df) == table.num_rows, f"{where}: pandas reads every row")
    check(frame_df["observation.state"].iloc[0].shape == (8,), f"{where}: pandas state rows of 8")


def check_stats(stats, features):
    for key, feature in features.items():
        check(key in stats, f"stats.json has no entry for {key}")
        for s in STATS:
            check(s in stats[key], f"stats.json {key} has no {s}")
        if feature["dtype"] == "video":
            for s in STATS:
                if s == "count":
                    continue
                value = np.array(stats[key][s])
                check(value.shape == (3, 1, 1), f"stats.json {key}/{s} has shape {value.shape}, not (3, 1, 1)")
                check(((value >= 0) & (value <= 1)).all(), f"stats.json {key}/{s} outside [0, 1]")


def video_frames(path):
    """(frame count, width, height, rate, pts in seconds) of an MP4 file."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        times = [float(f.pts * stream.time_base) for f in container.decode(stream)]
        return len(times), stream.width, stream.height, stream.average_rate, times


def check_video(path, frames, info, fps):
    count, width, height, rate, times = video_frames(path)
    check(count == frames, f"{path}: {count} frames decoded, {frames} expected")
    check((width, height) == (info["video.width"], info["video.height"]), f"{path}: size {width}x{height}")
    check(rate == fps, f"{path}: frame rate {rate}, not {fps}")
    steps = np.diff(times)
    check(len(steps) == 0 or np.allclose(steps, 1.0 / fps, atol=1e-6), f"{path}: not constant frame rate")


def v3(root):
    root = Path(root)
    info = json.loads((root / "meta/info.json").read_text())
    check(info["codebase_version"] == "v3.0", "codebase_version is v3.0")
    check(isinstance(info["fps"], int), "fps is an int")
    for key in ["chunks_size", "data_files_size_in_mb", "video_files_size_in_mb", "data_path", "video_path", "robot_type", "splits"]:
        check(key in info, f"info.json has {key}")
    fps, features = info["fps"], info["features"]
    cams = cameras(features)
    check((info["video_path"] is None) == (not cams), "video_path is null exactly when there are no cameras")
    environment_dim = check_environment(info)
    for cam in cams:
        video = features[cam]["info"]
        check(video["video.codec"] == "h264" and video["video.pix_fmt"] == "yuv420p", f"{cam} is h264 yuv420p")
        check(video["has_audio"] is False and video["video.is_depth_map"] is False, f"{cam} flags")
    for key, feature in features.items():
        if feature["dtype"] != "video":
            check(feature.get("fps") == fps, f"feature {key} carries fps")
    data_files = sorted(root.glob("data/chunk-*/file-*.parquet"))
    check(data_files, "data files exist")
    table = pa.concat_tables([pq.read_table(f) for f in data_files])
    check_frames(table, fps, "data", environment_dim)
    check(table.num_rows == info["total_frames"], "total_frames matches the data")
    check(np.array_equal(table.column("index").to_numpy(), np.arange(table.num_rows)), "index is global and contiguous")
    episodes = pd.read_parquet(root / "meta/episodes/chunk-000/file-000.parquet")
    check(len(episodes) == info["total_episodes"], "total_episodes matches the episodes table")
    required = ["episode_index", "tasks", "length", "data/chunk_index", "data/file_index", "dataset_from_index", "dataset_to_index", "meta/episodes/chunk_index", "meta/episodes/file_index"]
    for cam in cams:
        required += [f"videos/{cam}/{c}" for c in ["chunk_index", "file_index", "from_timestamp", "to_timestamp"]]
    for key in features:
        required += [f"stats/{key}/{s}" for s in STATS]
    for column in required:
        check(column in episodes.columns, f"episodes table has {column}")
    episode_col = table.column("episode_index").to_numpy()
    for _, e in episodes.iterrows():
        rows = np.nonzero(episode_col == e["episode_index"])[0]
        check(len(rows) == e["length"], f"episode {e['episode_index']} length")
        check(rows[0] == e["dataset_from_index"] and rows[-1] + 1 == e["dataset_to_index"], "episode row range")
        check(list(e["tasks"]) and all(isinstance(t, str) for t in e["tasks"]), "episode tasks are strings")
        for cam in cams:
            span = e[f"videos/{cam}/to_timestamp"] - e[f"videos/{cam}/from_timestamp"]
            check(abs(span - e["length"] / fps) < 1e-9, f"episode {e['episode_index']} {cam} time span")
    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    check(tasks.index.name == "task", f"tasks index is named {tasks.index.name!r}, not 'task'")
    check(all(isinstance(t, str) for t in tasks.index), "tasks index holds strings")
    check(list(tasks["task_index"]) == list(range(len(tasks))), "task_index column")
    check_stats(json.loads((root / "meta/stats.json").read_text()), features)
    for cam in cams:
        for (chunk, file), group in episodes.groupby([f"videos/{cam}/chunk_index", f"videos/{cam}/file_index"]):
            path = root / f"videos/{cam}/chunk-{chunk:03d}/file-{file:03d}.mp4"
            check_video(path, int(group["length"].sum()), features[cam]["info"], fps)
    print(f"v3.0 ok: {len(episodes)} episodes, {table.num_rows} frames, {len(cams)} cameras")


def v21(root):
    root = Path(root)
    info = json.loads((root / "meta/info.json").read_text())
    check(info["codebase_version"] == "v2.1", "codebase_version is v2.1")
    for key in ["total_chunks", "total_videos", "data_path", "video_path"]:
        check(key in info, f"info.json has {key}")
    fps = info["fps"]
    episodes = [json.loads(l) for l in (root / "meta/episodes.jsonl").read_text().splitlines()]
    stats = [json.loads(l) for l in (root / "meta/episodes_stats.jsonl").read_text().splitlines()]
    tasks = [json.loads(l) for l in (root / "meta/tasks.jsonl").read_text().splitlines()]
    check(len(episodes) == info["total_episodes"] == len(stats), "episodes and their stats")
    check(tasks and isinstance(tasks[0]["task"], str), "tasks.jsonl")
    cams = cameras(info["features"])
    check(info["total_videos"] == len(cams) * len(episodes), "total_videos counts every camera's videos")
    environment_dim = check_environment(info)
    for e, s in zip(episodes, stats):
        k = e["episode_index"]
        path = root / info["data_path"].format(episode_chunk=k // info["chunks_size"], episode_index=k)
        table = pq.read_table(path)
        check_frames(table, fps, str(path), environment_dim)
        check(table.num_rows == e["length"], f"episode {k} length")
        check_stats(s["stats"], info["features"])
        for cam in cams:
            video = root / info["video_path"].format(episode_chunk=k // info["chunks_size"], video_key=cam, episode_index=k)
            check_video(video, e["length"], info["features"][cam]["info"], fps)
    print(f"v2.1 ok: {len(episodes)} episodes")


def mcap_check(folder, episodes):
    from mcap.reader import make_reader

    files = sorted(Path(folder).glob("episode_*.mcap"))
    check(len(files) == int(episodes), f"{len(files)} MCAP files, {episodes} expected")
    expected = {
        "/particles": "foxglove.PointCloud",
        "/camera/front": "foxglove.CompressedVideo",
        "/camera/wrist": "foxglove.CompressedVideo",
        "/tf": "foxglove.FrameTransform",
        "/action": "deformgen.Vector8",
        "/observation/state": "deformgen.Vector8",
        "/observation/environment_state": "deformgen.EnvironmentState",
    }
    for path in files:
        counts = {}
        with open(path, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages():
                check(expected.get(channel.topic) == schema.name, f"{path}: topic {channel.topic} has schema {schema.name}")
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
        camera_topics = {"/camera/front", "/camera/wrist"}
        check(set(counts) in (set(expected), set(expected) - camera_topics), f"{path}: topics {sorted(counts)}")
        check(len(set(counts.values())) == 1, f"{path}: message counts differ: {counts}")
        print(f"mcap ok: {path.name}, {counts['/particles']} frames on each of {len(counts)} topics")


def particle_frames(path):
    """{frame: (N, 3) float32 particles} and {frame: environment values} of a recording."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    particles, environment = {}, {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(
            topics=["/particles", "/observation/environment_state"]
        ):
            if channel.topic == "/particles":
                decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
                check(decoded.point_stride == 12, f"{path}: point stride {decoded.point_stride}")
                particles[message.sequence] = np.frombuffer(decoded.data, dtype="<f4").reshape(-1, 3)
            else:
                value = json.loads(message.data)
                environment[value["frame"]] = np.asarray(value["value"], dtype=np.float32)
    return particles, environment


def keypoints(root, mcap_dir):
    """Every frame's observation.environment_state is the recorded particles at keypoint_indices, exactly."""
    root = Path(root)
    info = json.loads((root / "meta/info.json").read_text())
    indices = np.asarray(info["keypoint_indices"])
    table = pa.concat_tables([pq.read_table(f) for f in sorted(root.glob("data/chunk-*/file-*.parquet"))])
    environment = np.stack(table.column(ENVIRONMENT).to_numpy(zero_copy_only=False))
    episode_col = table.column("episode_index").to_numpy()
    frame_col = table.column("frame_index").to_numpy()
    for k in np.unique(episode_col):
        particles, recorded = particle_frames(Path(mcap_dir) / f"episode_{k:06d}.mcap")
        rows = np.nonzero(episode_col == k)[0]
        check(len(particles) == len(rows), f"episode {k}: {len(particles)} recorded frames, {len(rows)} rows")
        for row in rows:
            expected = particles[frame_col[row]][indices].reshape(-1)
            check(np.array_equal(environment[row], expected), f"episode {k} frame {frame_col[row]}: keypoints differ from the particles")
            check(np.array_equal(recorded[frame_col[row]], expected), f"episode {k} frame {frame_col[row]}: the recording's keypoints differ")
        moved = np.abs(environment[rows[-1]] - environment[rows[0]]).max()
        check(moved > 0.01, f"episode {k}: the keypoints move ({moved:.4f} m) over the episode")
    print(f"keypoints ok: {len(indices)} keypoints on {len(np.unique(episode_col))} episodes, {len(frame_col)} frames")


def observed(log, mcap, info_json):
    """A policy server's log of received keypoints equals the rollout's particles at keypoint_indices."""
    indices = np.asarray(json.loads(Path(info_json).read_text())["keypoint_indices"])
    particles, _ = particle_frames(mcap)
    lines = [json.loads(l) for l in Path(log).read_text().splitlines()]
    check(len(lines) > 1, f"{log}: {len(lines)} observations")
    for line in lines:
        expected = particles[line["frame"]][indices].reshape(-1)
        got = np.asarray(line["environment_state"], dtype=np.float32)
        check(np.array_equal(got, expected), f"frame {line['frame']}: the observed keypoints differ from the particles")
    print(f"observed ok: {len(lines)} observations of {len(indices)} keypoints")


def decode_at(path, seconds):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        best = None
        for f in container.decode(stream):
            t = float(f.pts * stream.time_base)
            if best is None or abs(t - seconds) < best[0]:
                best = (abs(t - seconds), f.to_ndarray(format="rgb24"))
        return best[1]


def read_png(path):
    with av.open(str(path)) as container:
        return next(container.decode(video=0)).to_ndarray(format="rgb24")


def frame(root, episode, index, camera, same_png, other_png):
    """The decoded frame at from_timestamp + timestamp is the rendered one (within the codec's error)."""
    root = Path(root)
    info = json.loads((root / "meta/info.json").read_text())
    episodes = pd.read_parquet(root / "meta/episodes/chunk-000/file-000.parquet")
    e = episodes[episodes["episode_index"] == int(episode)].iloc[0]
    key = f"observation.images.{camera}"
    chunk, file = e[f"videos/{key}/chunk_index"], e[f"videos/{key}/file_index"]
    path = root / f"videos/{key}/chunk-{chunk:03d}/file-{file:03d}.mp4"
    at = e[f"videos/{key}/from_timestamp"] + int(index) / info["fps"]
    decoded = decode_at(path, at).astype(np.float64)
    same = np.abs(decoded - read_png(same_png)).mean()
    other = np.abs(decoded - read_png(other_png)).mean()
    print(f"mean error against the rendered frame {same:.2f}, against another frame {other:.2f} (of 255)")
    check(same < 4.0, f"decoded frame differs from the rendered one by {same:.2f}")
    check(other > 2 * same, "the other frame is as close as the right one: the check cannot tell frames apart")


if __name__ == "__main__":
    command, args = sys.argv[1], sys.argv[2:]
    commands = {"v3": v3, "v21": v21, "mcap": mcap_check, "keypoints": keypoints, "observed": observed, "frame": frame}
    commands[command](*args)
