#!/usr/bin/python3
"""An example external detector for cropsim (datasets/README.md "External detectors").

Usage: detect_stems.py DIR

DIR is a cropsim dataset folder holding only frames (manifest.json, frames/NNN/depth_m.tiff or
depth.png, rgb.png). The detector writes DIR/perceived_scene.json: the stems and fruits it found,
in the world frame W, in the perceived-scene JSON that `cropsim perceive` writes.

What it does, with numpy and scipy only (Debian's python3-numpy, python3-scipy, python3-pil):
  1. back-projects every 2nd pixel's depth into W through the intrinsics and X_WC;
  2. classes the points by colour (HSV): red-orange-yellow and saturated = fruit, green = plant
     (stems and leaves), the rest is background;
  3. fruits: connected components of fruit points on a 1 cm voxel grid; a sphere fitted to each
     by linear least squares (|p|^2 = 2 c.p + k), kept when its radius is fruit-like;
  4. stems: green points projected onto the floor (x, y); a vertical stem piles up in one small
     cell over many heights, a leaf does not. The cell seen over the most 2 cm height slices
     seeds a stem; the points near it give a tilted axis x, y = a + b z by least squares, then
     a circle fit across the axis gives its centre and radius (re-fitted on inliers, 3 rounds);
     the points of that stem are removed and the next cell is tried;
  5. each fruit is tied to the stem whose axis passes nearest it at the fruit's height.
It is deterministic (no random sampling) and much simpler than cropsim's own pipeline.
"""
import json
import os
import sys

import numpy as np
from PIL import Image
from scipy import ndimage

STRIDE = 2  # use every 2nd pixel in u and v
MAX_RANGE_M = 1.6
FRUIT_RADIUS_M = (0.02, 0.07)
STEM_RADIUS_M = (0.002, 0.012)


def load_frames(folder):
    with open(os.path.join(folder, "manifest.json")) as f:
        manifest = json.load(f)
    if manifest.get("format") != "cropsim-dataset":
        sys.exit(f"{folder}/manifest.json: not a cropsim dataset")
    scale = manifest.get("depth_scale_m", 0.001)
    frames = []
    for entry in manifest["frames"]:
        k = entry.get("intrinsics", manifest.get("intrinsics"))
        if "depth_m" in entry:
            depth = np.asarray(Image.open(os.path.join(folder, entry["depth_m"])), dtype=np.float64)
        else:
            raw = np.asarray(Image.open(os.path.join(folder, entry["depth"])), dtype=np.float64)
            depth = raw * scale
        if "rgb" in entry:
            rgb = np.asarray(Image.open(os.path.join(folder, entry["rgb"])).convert("RGB"))
        else:
            rgb = np.zeros(depth.shape + (3,), dtype=np.uint8)
        frames.append((np.array(entry["X_WC"], dtype=np.float64), k, depth, rgb))
    return frames


def back_project(X_WC, k, depth, rgb):
    """Points in W and their colours, every STRIDE-th pixel with a return in range."""
    v, u = np.mgrid[0 : depth.shape[0] : STRIDE, 0 : depth.shape[1] : STRIDE]
    z = depth[v, u]
    ok = np.isfinite(z) & (z > 0) & (z < MAX_RANGE_M)
    u, v, z = u[ok], v[ok], z[ok]
    p_C = np.stack([(u - k["cx"]) / k["fx"] * z, (v - k["cy"]) / k["fy"] * z, z], axis=1)
    p_W = p_C @ X_WC[:3, :3].T + X_WC[:3, 3]
    return p_W, rgb[v, u].astype(np.float64) / 255.0


def colour_classes(c):
    """0 background, 1 fruit, 2 plant green, from hue and saturation."""
    mx, mn = c.max(axis=1), c.min(axis=1)
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-9), 0)
    d = np.maximum(mx - mn, 1e-9)
    r, g, b = c[:, 0], c[:, 1], c[:, 2]
    hue = np.where(
        mx == r, (60 * (g - b) / d) % 360, np.where(mx == g, 60 * (b - r) / d + 120, 60 * (r - g) / d + 240)
    )
    cls = np.zeros(len(c), dtype=np.int8)
    cls[((hue < 55) | (hue > 330)) & (sat > 0.45) & (mx > 0.25)] = 1
    cls[(hue > 65) & (hue < 170) & (sat > 0.2) & (mx > 0.15)] = 2
    return cls


def fit_sphere(p):
    a = np.hstack([2 * p, np.ones((len(p), 1))])
    b = (p**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = sol[:3]
    r2 = sol[3] + centre @ centre
    return centre, float(np.sqrt(r2)) if r2 > 0 else 0.0


def find_fruits(p):
    if len(p) < 30:
        return []
    lo = p.min(axis=0)
    idx = np.floor((p - lo) / 0.01).astype(int)
    grid = np.zeros(idx.max(axis=0) + 1, dtype=bool)
    grid[tuple(idx.T)] = True
    labels, n = ndimage.label(grid, structure=np.ones((3, 3, 3)))
    point_label = labels[tuple(idx.T)]
    fruits = []
    for k in range(1, n + 1):
        q = p[point_label == k]
        if len(q) < 40:
            continue
        centre, r = fit_sphere(q)
        for _ in range(2):  # refit on the points near the sphere
            near = np.abs(np.linalg.norm(q - centre, axis=1) - r) < 0.01
            if near.sum() < 20:
                break
            centre, r = fit_sphere(q[near])
        if FRUIT_RADIUS_M[0] <= r <= FRUIT_RADIUS_M[1]:
            fruits.append((centre, r, len(q)))
    return fruits


def fit_circle(xy):
    """Kasa fit: centre and radius of a circle through points in the plane."""
    a = np.hstack([2 * xy, np.ones((len(xy), 1))])
    b = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    r2 = sol[2] + sol[:2] @ sol[:2]
    return sol[:2], float(np.sqrt(r2)) if r2 > 0 else 0.0


def fit_stem(p, seed_xy, toward_camera_xy):
    """A tilted axis x, y = a + b (z - z0) and a radius, from green points near seed_xy."""
    near = np.linalg.norm(p[:, :2] - seed_xy, axis=1) < 0.015
    z0 = float(np.median(p[near, 2])) if near.any() else 0.0
    for radius in (0.015, 0.01, 0.008):
        q = p[near]
        if len(q) < 30 or np.ptp(q[:, 2]) < 0.08:
            return None
        a = np.stack([np.ones(len(q)), q[:, 2] - z0], axis=1)
        line, *_ = np.linalg.lstsq(a, q[:, :2], rcond=None)  # rows: offset, slope
        flat = q[:, :2] - np.outer(q[:, 2] - z0, line[1])  # de-tilted to z0
        centre, r = fit_circle(flat)
        if not STEM_RADIUS_M[0] <= r <= STEM_RADIUS_M[1]:
            # An arc too short to fit: the centroid, pushed back by a default radius.
            r = 0.005
            centre = flat.mean(axis=0) - toward_camera_xy * r * np.pi / 4
        axis_at = centre + np.outer(p[:, 2] - z0, line[1])
        near = np.abs(np.linalg.norm(p[:, :2] - axis_at, axis=1) - r) < max(radius - r, 0.003)
    q = p[near]
    direction = np.array([line[1][0], line[1][1], 1.0])
    return {
        "point": np.array([centre[0], centre[1], z0]),
        "direction": direction / np.linalg.norm(direction),
        "radius": r,
        "z_range": (float(q[:, 2].min()), float(q[:, 2].max())),
        "inliers": int(len(q)),
        "members": near,
    }


def find_stems(p, camera_xy):
    stems = []
    remaining = p
    for _ in range(6):
        if len(remaining) < 30:
            break
        cell = 0.005
        ij = np.floor(remaining[:, :2] / cell).astype(np.int64)
        zk = np.floor(remaining[:, 2] / 0.02).astype(np.int64)
        # Distinct (cell, height slice) pairs: how many slices each cell is seen in.
        keys = np.unique(np.stack([ij[:, 0], ij[:, 1], zk], axis=1), axis=0)
        cells, counts = np.unique(keys[:, :2], axis=0, return_counts=True)
        # Neighbouring cells share a stem 5-15 mm thick: sum the 3 x 3 neighbourhood.
        lo = cells.min(axis=0)
        grid = np.zeros(cells.max(axis=0) - lo + 1)
        grid[tuple((cells - lo).T)] = counts
        summed = ndimage.uniform_filter(grid, size=3, mode="constant") * 9
        wide = ndimage.uniform_filter(grid, size=11, mode="constant") * 121
        # A stem is an isolated peak; a leaf hanging upright is a line of high cells: the
        # share of the 11 x 11 neighbourhood's count in the 3 x 3 centre tells them apart.
        score = summed * (summed / np.maximum(wide, 1)) ** 2
        best = np.unravel_index(np.argmax(score), score.shape)
        if summed[best] < 8:  # seen over fewer than ~16 cm of height
            break
        seed = (np.array(best) + lo + 0.5) * cell
        toward = camera_xy - seed
        toward = toward / max(np.linalg.norm(toward), 1e-9)
        stem = fit_stem(remaining, seed, toward)
        taken = np.linalg.norm(remaining[:, :2] - seed, axis=1) < 0.03
        if stem is not None:
            stems.append(stem)
            taken |= stem["members"]
        remaining = remaining[~taken]
    return stems


def axis_at(stem, z):
    d = stem["direction"]
    return stem["point"] + (z - stem["point"][2]) / d[2] * d


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: detect_stems.py DIR (a cropsim frames folder)")
    folder = sys.argv[1]
    frames = load_frames(folder)
    points, colours = [], []
    for X_WC, k, depth, rgb in frames:
        p, c = back_project(X_WC, k, depth, rgb)
        points.append(p)
        colours.append(c)
    p = np.concatenate(points) if points else np.zeros((0, 3))
    c = np.concatenate(colours) if colours else np.zeros((0, 3))
    cls = colour_classes(c)
    camera_xy = np.mean([f[0][:2, 3] for f in frames], axis=0) if frames else np.zeros(2)
    fruits = find_fruits(p[cls == 1])
    stems = find_stems(p[cls == 2], camera_xy)
    out_stems = [
        {
            "status": "found",
            "point_m": s["point"].tolist(),
            "direction": s["direction"].tolist(),
            "radius_m": s["radius"],
            "z_range_m": list(s["z_range"]),
            "inliers": s["inliers"],
            "pieces": [],
        }
        for s in stems
    ]
    out_fruits = []
    for centre, r, n in fruits:
        d = [float(np.linalg.norm((axis_at(s, centre[2]) - centre)[:2])) for s in stems]
        order = np.argsort(d)
        stem = int(order[0]) if d and d[order[0]] < 0.25 else -1
        confidence = 1.0
        if stem >= 0 and len(d) > 1 and d[order[1]] < 0.25:
            confidence = d[order[1]] / (d[order[0]] + d[order[1]])
        out_fruits.append(
            {
                "status": "found",
                "center_m": centre.tolist(),
                "radius_m": r,
                "inliers": n,
                "stem": stem,
                "association_confidence": confidence,
            }
        )
    status = (
        "ok" if stems and fruits else "no_stem" if fruits else "no_fruit" if stems else "nothing_found"
    )
    scene = {
        "schema_version": 1,
        "status": status,
        "frame": "W",
        "frames": len(frames),
        "points_valid": int(len(p)),
        "stems": out_stems,
        "fruits": out_fruits,
    }
    with open(os.path.join(folder, "perceived_scene.json"), "w") as f:
        json.dump(scene, f, indent=1)
    print(f"detect_stems.py: {len(stems)} stems, {len(fruits)} fruits from {len(frames)} frames")


if __name__ == "__main__":
    main()
