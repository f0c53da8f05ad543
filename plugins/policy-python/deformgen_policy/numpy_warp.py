"""DG*'s local rigid transfer in numpy, served as a plugin process.

    python -m deformgen_policy.numpy_warp --as NAME [--run RUN]

The same method as the bundled ``local-rigid`` plugin: a Kabsch fit of the
K source particles nearest the anchor frame's query point (the tool centre
point, or the flange 0.172 m behind it) onto their targets; its turn about
world z and its xy shift, scaled by the decay's alpha, move every frame,
about the fitted particles' centroid (``pivot = "centroid"``) or about the
world origin (``pivot = "origin"``, the released code). Preset
``released`` takes the origin pivot and the flange query.
"""

import argparse
import math

import numpy as np

from .plugin_server import PluginError, WarpServer

TOOL_OFFSET = 0.172
DEFAULT_K = 5
VERSION = "0.1.0"


def _quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _quat_rotate(q, v):
    w, x, y, z = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return r @ v


def _pose(command):
    c = np.asarray(command, dtype=np.float64)
    if not np.all(np.isfinite(c)):
        raise PluginError(f"trajectory pose {list(command)} is not finite")
    q = c[3:7]
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise PluginError(f"trajectory quaternion {list(q)} is not unit")
    return c[:3], q / np.linalg.norm(q)


def _alpha(decay, t, frames):
    kind = decay.get("kind", "none")
    if kind == "none":
        return 1.0
    if kind == "linear":
        return 1.0 if frames < 2 else 1.0 - t / (frames - 1)
    if kind == "exponential":
        return math.exp(-decay["rate"] * t)
    raise PluginError(f"unknown decay kind {kind!r}")


def _kabsch(src, dst):
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    h = (dst - cd).T @ (src - cs)
    u, s, vt = np.linalg.svd(h)
    if s[0] <= 0 or s[1] < 1e-9 * s[0]:
        return np.eye(3), cd - cs
    if np.linalg.det(u @ vt) < 0:
        u[:, 2] = -u[:, 2]
    r = u @ vt
    return r, cd - r @ cs


def local_rigid(inp):
    """The warped trajectory ((F, 8) float32) of ``inp``, a WarpInput."""
    params = inp.params
    options = dict(params.get("method") or {})
    released = params.get("preset", "default") == "released"
    anchor_frame = options.get("anchor_frame", 0)
    tool_offset = options.get("tool_offset", TOOL_OFFSET)
    query = options.get("query") or ("flange" if released else "tcp")
    pivot = options.get("pivot") or ("origin" if released else "centroid")
    source = inp.source.astype(np.float64)
    target = inp.target.astype(np.float64)
    if source.shape != target.shape or len(source) == 0:
        raise PluginError(f"the states differ in shape: {source.shape} and {target.shape}")
    if anchor_frame >= len(inp.trajectory):
        raise PluginError(f"anchor_frame {anchor_frame} is past the trajectory's {len(inp.trajectory)} frames")
    position, rotation = _pose(inp.trajectory[anchor_frame])
    point = position if query == "tcp" else position - _quat_rotate(rotation, np.array([0.0, 0.0, tool_offset]))
    k = min(max(params.get("k") or DEFAULT_K, 1), len(source))
    near = np.argsort(np.linalg.norm(source - point, axis=1), kind="stable")[:k]
    src = source[near]
    dst = src + (target[near] - source[near])
    r, translation = _kabsch(src, dst)
    yaw = math.atan2(r[1, 0], r[0, 0])
    if pivot == "centroid":
        centre = src.mean(axis=0)
        moved = dst.mean(axis=0)
        shift = np.array([moved[0] - centre[0], moved[1] - centre[1], 0.0])
    else:
        centre = np.zeros(3)
        shift = np.array([translation[0], translation[1], 0.0])
    frames = len(inp.trajectory)
    out = np.empty((frames, 8), dtype=np.float32)
    for t, command in enumerate(inp.trajectory):
        p, q = _pose(command)
        a = _alpha(params.get("decay") or {"kind": "none"}, t, frames)
        turn = np.array([math.cos(a * yaw / 2), 0.0, 0.0, math.sin(a * yaw / 2)])
        warped_q = _quat_mul(turn, q)
        if np.dot(warped_q, q) < 0:
            warped_q = -warped_q
        warped_p = _quat_rotate(turn, p - centre) + centre + shift * a
        out[t, :3] = warped_p
        out[t, 3:7] = warped_q
        out[t, 7] = command[7]
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--as", dest="name", default="numpy-local-rigid", help="the name the host reaches it by (iox2:NAME)")
    parser.add_argument("--run", default="default", help="the host run it serves")
    parser.add_argument("--plugin-name", default="local-rigid", help="the plugin name it reports (the host reads the task's [warping.methods.<name>] by it)")
    parser.add_argument("--version", default=VERSION, help="the version it reports")
    args = parser.parse_args()
    server = WarpServer(args.name, local_rigid, plugin_name=args.plugin_name, version=args.version, run=args.run)

    def ready():
        print(f"serving {args.plugin_name} {args.version} (warp) as iox2:{args.name} on {server.service}", flush=True)

    if server.serve(on_ready=ready) == "retired":
        print(f"retired: a newer process serves iox2:{args.name}", flush=True)


if __name__ == "__main__":
    main()
