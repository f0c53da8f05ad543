"""A NumPy renderer of 3D Gaussian splats, written from the equations of
3D Gaussian splatting (Kerbl et al. 2023) and the constants of its
reference rasteriser, in float64, to check deformgen's renderer against an
implementation that shares none of its code.

    python splat_reference.py SCENE.ply CAMERA.json WIDTH HEIGHT OUT.npy

SCENE.ply is a binary little-endian 3DGS PLY; CAMERA.json holds fx, fy, cx,
cy (pixels) and world_to_camera (4 x 4, row-major, OpenCV axes). OUT.npy gets
a HEIGHT x WIDTH x 3 float64 image over a black background.

The method, step by step:
- activation: opacity = sigmoid(logit), scale = exp(log scale), the
  quaternion (w first) normalised;
- culling: view-space depth at most 0.2 is dropped;
- covariance: Sigma = R S S^T R^T, carried to the image by J W with J the
  Jacobian of the pinhole map at the centre (x/z and y/z clamped to 1.3
  half-images), plus 0.3 on the diagonal;
- extent: three times the square root of the larger eigenvalue
  (mid + sqrt(max(0.1, mid^2 - det))), rounded up; the Gaussian is drawn on
  every pixel of the 16 x 16 tiles that square touches;
- order: by view-space depth, nearest first (ties by index);
- per pixel: power = -0.5 (a dx^2 + c dy^2) - b dx dy with (a, b, c) the
  inverse covariance; skipped if positive; alpha = min(0.99, o e^power),
  skipped under 1/255; a pixel whose transmittance would fall under 1e-4
  stops before it; else colour += c alpha T and T *= 1 - alpha;
- colour: the real SH expansion up to degree 3 in the direction from the
  camera centre to the mean, plus 0.5, clamped at 0.
"""

import json
import sys

import numpy as np

TILE = 16
SH_C0 = 0.28209479177387814
SH_C1 = 0.4886025119029199
SH_C2 = [1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
         -1.0925484305920792, 0.5462742152960396]
SH_C3 = [-0.5900435899266435, 2.890611442640554, -0.4570457994644658,
         0.3731763325901154, -0.4570457994644658, 1.445305721320277,
         -0.5900435899266435]


def read_ply(path):
    """The vertex properties of a binary little-endian PLY, by name."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in header, "binary little-endian only"
    count, names, in_vertex = 0, [], False
    for line in header:
        words = line.split()
        if words[:1] == ["element"]:
            in_vertex = words[1] == "vertex"
            if in_vertex:
                count = int(words[2])
        elif words[:1] == ["property"] and in_vertex:
            assert words[1] == "float", line
            names.append(words[2])
    rows = np.frombuffer(data, dtype="<f4", count=count * len(names), offset=end)
    rows = rows.reshape(count, len(names)).astype(np.float64)
    return {name: rows[:, i] for i, name in enumerate(names)}


def sh_basis(d, degree):
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    out = [np.full_like(x, SH_C0)]
    if degree > 0:
        out += [-SH_C1 * y, SH_C1 * z, -SH_C1 * x]
    if degree > 1:
        xx, yy, zz, xy, yz, xz = x * x, y * y, z * z, x * y, y * z, x * z
        out += [SH_C2[0] * xy, SH_C2[1] * yz, SH_C2[2] * (2 * zz - xx - yy),
                SH_C2[3] * xz, SH_C2[4] * (xx - yy)]
    if degree > 2:
        out += [SH_C3[0] * y * (3 * xx - yy), SH_C3[1] * xy * z,
                SH_C3[2] * y * (4 * zz - xx - yy),
                SH_C3[3] * z * (2 * zz - 3 * xx - 3 * yy),
                SH_C3[4] * x * (4 * zz - xx - yy), SH_C3[5] * z * (xx - yy),
                SH_C3[6] * x * (xx - 3 * yy)]
    return np.stack(out, axis=1)


def quaternion_matrix(q):
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def render(props, camera, width, height):
    mean = np.stack([props["x"], props["y"], props["z"]], 1)
    n = len(mean)
    rest = sorted((k for k in props if k.startswith("f_rest_")), key=lambda k: int(k[7:]))
    coeffs = len(rest) // 3 + 1
    degree = int(round(np.sqrt(coeffs))) - 1
    sh = np.zeros((n, coeffs, 3))
    for c in range(3):
        sh[:, 0, c] = props[f"f_dc_{c}"]
        for k in range(1, coeffs):
            sh[:, k, c] = props[rest[c * (coeffs - 1) + k - 1]]
    opacity = 1 / (1 + np.exp(-props["opacity"]))
    scale = np.exp(np.stack([props[f"scale_{i}"] for i in range(3)], 1))
    q = np.stack([props[f"rot_{i}"] for i in range(4)], 1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)

    view = np.array(camera["world_to_camera"], dtype=np.float64)
    rot, trans = view[:3, :3], view[:3, 3]
    fx, fy, cx, cy = (float(camera[k]) for k in ("fx", "fy", "cx", "cy"))
    t = mean @ rot.T + trans
    keep = t[:, 2] > 0.2

    m = quaternion_matrix(q) * scale[:, None, :]
    sigma = m @ np.transpose(m, (0, 2, 1))
    z = t[:, 2]
    lim_x = ((-0.5 - 0.15 * width - cx) / fx, (width - 0.5 + 0.15 * width - cx) / fx)
    lim_y = ((-0.5 - 0.15 * height - cy) / fy, (height - 0.5 + 0.15 * height - cy) / fy)
    tx = np.clip(t[:, 0] / z, *lim_x) * z
    ty = np.clip(t[:, 1] / z, *lim_y) * z
    jac = np.zeros((n, 2, 3))
    jac[:, 0, 0] = fx / z
    jac[:, 0, 2] = -fx * tx / (z * z)
    jac[:, 1, 1] = fy / z
    jac[:, 1, 2] = -fy * ty / (z * z)
    tm = jac @ rot
    cov = tm @ sigma @ np.transpose(tm, (0, 2, 1))
    a = cov[:, 0, 0] + 0.3
    b = cov[:, 0, 1]
    c = cov[:, 1, 1] + 0.3
    det = a * c - b * b
    keep &= det != 0
    mid = 0.5 * (a + c)
    radius = np.ceil(3 * np.sqrt(mid + np.sqrt(np.maximum(0.1, mid * mid - det))))
    u = fx * t[:, 0] / z + cx
    v = fy * t[:, 1] / z + cy
    grid_x, grid_y = -(-width // TILE), -(-height // TILE)
    x0 = np.clip(np.floor((u - radius) / TILE), 0, grid_x).astype(int)
    x1 = np.clip(np.floor((u + radius + TILE - 1) / TILE), 0, grid_x).astype(int)
    y0 = np.clip(np.floor((v - radius) / TILE), 0, grid_y).astype(int)
    y1 = np.clip(np.floor((v + radius + TILE - 1) / TILE), 0, grid_y).astype(int)
    keep &= (x1 > x0) & (y1 > y0)

    centre = -rot.T @ trans
    direction = mean - centre
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    colour = np.maximum(np.einsum("nk,nkc->nc", sh_basis(direction, degree), sh) + 0.5, 0)

    image = np.zeros((height, width, 3))
    transmittance = np.ones((height, width))
    done = np.zeros((height, width), dtype=bool)
    order = sorted(np.flatnonzero(keep), key=lambda i: (z[i], i))
    for i in order:
        ys = slice(y0[i] * TILE, min(y1[i] * TILE, height))
        xs = slice(x0[i] * TILE, min(x1[i] * TILE, width))
        py, px = np.mgrid[ys, xs].astype(np.float64)
        dx, dy = u[i] - px, v[i] - py
        inv = 1 / det[i]
        ca, cb, cc = c[i] * inv, -b[i] * inv, a[i] * inv
        power = -0.5 * (ca * dx * dx + cc * dy * dy) - cb * dx * dy
        alpha = np.minimum(0.99, opacity[i] * np.exp(np.minimum(power, 0)))
        t_now = transmittance[ys, xs]
        live = ~done[ys, xs] & (power <= 0) & (alpha >= 1 / 255)
        after = t_now * (1 - alpha)
        stop = live & (after < 1e-4)
        add = live & ~stop
        weight = np.where(add, alpha * t_now, 0)
        image[ys, xs] += weight[..., None] * colour[i]
        transmittance[ys, xs] = np.where(add, after, t_now)
        done[ys, xs] |= stop
    return image


def main():
    scene, camera_path, width, height, out = sys.argv[1:6]
    with open(camera_path) as f:
        camera = json.load(f)
    image = render(read_ply(scene), camera, int(width), int(height))
    np.save(out, image)


if __name__ == "__main__":
    main()
