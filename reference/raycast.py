#!/usr/bin/env python3
"""Serial NumPy full ray caster: the pixel-exact oracle for dsh-render.

    python3 reference/raycast.py --volume FILE --scene scene.json --out ref.npy [--png ref.png]

Whole volume, one process, float64, front to back, vectorized over rays (the
only Python loop is over sample indices). The conventions are dsh's
(include/dsh/scene/camera.hpp, examples/04-volume-render/raycast.hpp):

* Volume: array (z, y, x); voxel (i, j, k) sits at world (i*sx, j*sy, k*sz);
  the volume box is [0, (nx-1)*sx] x [0, (ny-1)*sy] x [0, (nz-1)*sz].
* Camera: dsh's orbit camera around that box (azimuth about z, elevation,
  zoom, orthographic or perspective with a vertical field of view); pixel
  (x, y) is the ray through (x + 0.5, y + 0.5), row 0 at the top. Rays are
  computed with the same operations, in the same order, as the C++ code, so
  they are bit-identical.
* Samples: one global grid per ray, t_k = t_0 + k * step * min(spacing), t_0
  the ray's entry into the volume box (slab test, clamped to >= 0); a sample
  is used when its voxel coordinates u = p / spacing satisfy 0 <= u <= n - 1.
* Value: trilinear interpolation of the raw voxel values. Transfer function:
  x = (value - lo) / (hi - lo), piecewise-linear (r, g, b, a) over control
  points (clamped outside), a = opacity per one-voxel step, corrected for the
  step: a' = 1 - (1 - a)^step. Premultiplied sample (r a', g a', b a', a').
* Compositing: C += (1 - A) c, A += (1 - A) a' (front to back).

Output: H x W x 4 premultiplied RGBA, float64.

Isosurfaces (--mode isosurface --iso VALUE, or the scene's isosurface.value;
examples/04-volume-render/raycast.hpp): the first sample of the same grid
whose trilinear value is >= VALUE is the hit, shaded with a headlight and
two-sided Lambert, colour x (0.2 + 0.8 |N . L|) (N: central differences on
the voxel grid, interpolated trilinearly, divided by the spacing, normalized;
a zero gradient faces the light; colour: isosurface.colour, default 0.9
grey), at
depth z = (t - (D - r)) / (2 r) (t along the ray, D the eye's distance to the
box centre, r the box's bounding radius). No hit: colour 0, z = 1. Output:
H x W x 4 (r, g, b, z), float64, whose float32 rounding dsh-render's
composite equals exactly.

Mixed scenes (--mode mixed --iso VALUE): the translucent volume as above, and
an opaque isosurface inside it: the first sample whose value is >= VALUE adds
the surface's shaded colour (as in --mode isosurface) with opacity 1, and the
ray stops there. Output as --mode volume (premultiplied RGBA).
"""
import argparse
import json
import math
import sys

import numpy as np


class SceneError(ValueError):
    pass


def load_volume(path):
    """Returns (volume as float64 (z, y, x), spacing dict or None). NaN/Inf is an error."""
    if path.endswith(".npy"):
        vol, spacing = np.load(path), None
    elif path.endswith(".npz"):
        with np.load(path) as z:
            keys = list(z.keys())
            key = "volume" if "volume" in keys else keys[0]
            vol, spacing = z[key], None
    elif path.endswith(".nii") or path.endswith(".nii.gz"):
        import nibabel  # PyPI; only needed for NIfTI

        img = nibabel.load(path)
        data = np.asanyarray(img.dataobj)
        if data.ndim == 4 and data.shape[3] == 1:
            data = data[..., 0]
        vol = np.ascontiguousarray(np.transpose(data, (2, 1, 0)))  # NIfTI is (x, y, z)
        zooms = img.header.get_zooms()
        spacing = {"x": float(zooms[0]), "y": float(zooms[1]), "z": float(zooms[2])}
    else:
        raise SceneError("volume %s: unknown format (expected .npy, .npz, .nii or .nii.gz)" % path)
    if vol.ndim != 3:
        raise SceneError("volume %s: expected a 3-D array, got shape %s" % (path, vol.shape))
    vol = vol.astype(np.float64)
    bad = ~np.isfinite(vol)
    if bad.any():
        z, y, x = np.argwhere(bad)[0]
        raise SceneError("volume %s: voxel (z=%d, y=%d, x=%d) is %s; volumes must be finite"
                         % (path, z, y, x, vol[z, y, x]))
    return vol, spacing


def load_scene(path_or_dict):
    s = dict(path_or_dict) if isinstance(path_or_dict, dict) else json.load(open(path_or_dict))
    for key in ("image", "camera", "transfer_function"):
        if key not in s:
            raise SceneError("scene: missing %r" % key)
    s.setdefault("step", 0.5)
    s.setdefault("background", [0.0, 0.0, 0.0])
    tf = s["transfer_function"]
    pts = np.asarray(tf["points"], dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 5 or len(pts) < 1 or np.any(np.diff(pts[:, 0]) < 0):
        raise SceneError("scene: transfer_function.points must be [[x, r, g, b, a], ...] with x ascending")
    lo, hi = tf["range"]
    if not hi > lo:
        raise SceneError("scene: transfer_function.range must have hi > lo")
    return s


def orbit_camera(box_min, box_max, width, height, cam):
    """dsh::orbit_camera, operation for operation (scalar math: glibc, like C++)."""
    deg = math.pi / 180.0
    az = float(cam.get("azimuth", 0.0)) * deg
    el = float(cam.get("elevation", 0.0)) * deg
    zoom = float(cam.get("zoom", 1.0))
    kind = cam.get("projection", "orthographic")
    c = [0.5 * (box_min[i] + box_max[i]) for i in range(3)]
    e = [box_max[i] - box_min[i] for i in range(3)]
    r = 0.5 * math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    d = [math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)]
    forward = [-d[0], -d[1], -d[2]]
    up = [-(math.sin(az) * math.sin(el)), math.cos(az) * math.sin(el), math.cos(el)]
    cr = [forward[1] * up[2] - forward[2] * up[1], forward[2] * up[0] - forward[0] * up[2],
          forward[0] * up[1] - forward[1] * up[0]]
    length = math.sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2])
    right = [cr[0] / length, cr[1] / length, cr[2] / length]
    aspect = float(width) / float(height)
    if kind == "orthographic":
        distance = 2.0 * r
        hh = r / zoom
    elif kind == "perspective":
        half = 0.5 * float(cam.get("fov", 30.0)) * deg
        distance = r / math.sin(half)
        hh = math.tan(half) / zoom
    else:
        raise SceneError("scene: camera.projection must be orthographic or perspective")
    eye = [c[i] + distance * d[i] for i in range(3)]
    return dict(kind=kind, eye=eye, forward=forward, right=right, up=up, hw=hh * aspect, hh=hh)


def camera_rays(cam, width, height):
    """Origins and unit directions (H*W, 3) of the rays through the pixel centres."""
    xs = np.arange(width, dtype=np.float64) + 0.5
    ys = np.arange(height, dtype=np.float64) + 0.5
    px, py = np.meshgrid(xs, ys)
    nx = (2.0 * px.ravel() / width - 1.0)
    ny = (1.0 - 2.0 * py.ravel() / height)
    sx, sy = nx * cam["hw"], ny * cam["hh"]
    e, f, r, u = (np.asarray(cam[k], dtype=np.float64) for k in ("eye", "forward", "right", "up"))
    if cam["kind"] == "orthographic":
        o = np.stack([e[i] + sx * r[i] + sy * u[i] for i in range(3)], axis=1)
        d = np.broadcast_to(f, o.shape).copy()
    else:
        v = np.stack([f[i] + sx * r[i] + sy * u[i] for i in range(3)], axis=1)
        length = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
        d = v / length[:, None]
        o = np.broadcast_to(e, d.shape).copy()
    return o, d


def slab(o, d, lo, hi):
    """Entry (>= 0) and exit distances of rays into the box [lo, hi]; miss: exit < entry."""
    n = o.shape[0]
    tmin = np.full(n, -np.inf)
    tmax = np.full(n, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(3):
            nz = d[:, a] != 0
            t1 = (lo[a] - o[:, a]) / d[:, a]
            t2 = (hi[a] - o[:, a]) / d[:, a]
            tmin = np.where(nz, np.maximum(tmin, np.minimum(t1, t2)), tmin)
            tmax = np.where(nz, np.minimum(tmax, np.maximum(t1, t2)), tmax)
            outside = (~nz) & ((o[:, a] < lo[a]) | (o[:, a] > hi[a]))
            tmax = np.where(outside, -np.inf, tmax)
    return np.maximum(tmin, 0.0), tmax


def cell(vol, u):
    """The cells (M, 3) = (x, y, z) of voxel coordinates u inside [0, n - 1] (the last one clamped
    to n - 2) and the fractions in them."""
    nz, ny, nx = vol.shape
    idx = np.floor(u).astype(np.int64)
    for a, n in enumerate((nx, ny, nz)):
        idx[:, a] = np.minimum(idx[:, a], n - 2)
    return idx, u - idx


def interpolate(v, f):
    """Trilinear interpolation of v(dx, dy, dz) (arrays over the cells) at fractions f."""
    fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
    c00 = v(0, 0, 0) * (1 - fx) + v(1, 0, 0) * fx
    c10 = v(0, 1, 0) * (1 - fx) + v(1, 1, 0) * fx
    c01 = v(0, 0, 1) * (1 - fx) + v(1, 0, 1) * fx
    c11 = v(0, 1, 1) * (1 - fx) + v(1, 1, 1) * fx
    c0 = c00 * (1 - fy) + c10 * fy
    c1 = c01 * (1 - fy) + c11 * fy
    return c0 * (1 - fz) + c1 * fz


def trilinear(vol, u):
    """Trilinear value at voxel coordinates u (M, 3) = (x, y, z), inside [0, n - 1]."""
    idx, f = cell(vol, u)
    ix, iy, iz = idx[:, 0], idx[:, 1], idx[:, 2]
    return interpolate(lambda dx, dy, dz: vol[iz + dz, iy + dy, ix + dx], f)


def classify(tf, values, step, shade=None):
    """Premultiplied sample colours (M, 4) from the transfer function; with shade (M,), the colour
    (not the opacity) times it."""
    pts = np.asarray(tf["points"], dtype=np.float64)
    lo, hi = (float(v) for v in tf["range"])
    x = (values - lo) / (hi - lo)
    r, g, b, a = (np.interp(x, pts[:, 0], pts[:, c]) for c in range(1, 5))
    a = np.clip(a, 0.0, 1.0)
    a = 1.0 - (1.0 - a) ** step
    if shade is not None:
        r, g, b = r * shade, g * shade, b * shade
    return np.stack([r * a, g * a, b * a, a], axis=1)


def trilinear_gradient(vol, u):
    """The gradient (gx, gy, gz) at voxel coordinates u (M, 3), per voxel units: central differences
    (v[i+1] - v[i-1]) / 2 on the voxel grid (indices clamped to the volume), interpolated trilinearly."""
    idx, f = cell(vol, u)
    size = vol.shape[::-1]  # (nx, ny, nz)
    out = []
    for axis in range(3):
        def v(dx, dy, dz):
            hi = [idx[:, 0] + dx, idx[:, 1] + dy, idx[:, 2] + dz]
            lo = list(hi)
            hi[axis] = np.minimum(hi[axis] + 1, size[axis] - 1)
            lo[axis] = np.maximum(lo[axis] - 1, 0)
            return (vol[hi[2], hi[1], hi[0]] - vol[lo[2], lo[1], lo[0]]) * 0.5
        out.append(interpolate(v, f))
    return out


def lambert(vol, u, d, s):
    """Headlight, two-sided Lambert: 0.2 + 0.8 |N . L| at voxel coordinates u for unit ray directions d
    (N: trilinear_gradient in world units, normalized; a zero gradient faces the light)."""
    gx, gy, gz = trilinear_gradient(vol, u)
    wx, wy, wz = gx / s[0], gy / s[1], gz / s[2]
    length = np.sqrt(wx * wx + wy * wy + wz * wz)
    with np.errstate(divide="ignore", invalid="ignore"):
        facing = np.where(length > 0, np.abs(wx * d[:, 0] + wy * d[:, 1] + wz * d[:, 2]) / length, 1.0)
    return 0.2 + 0.8 * facing


def setup(vol, spacing, scene):
    """The ray casts' common part: image size, spacing s, voxel counts n, the volume box, the camera,
    its rays (o, d), their entries and exits (t0, t1) and the sample distance delta."""
    width, height = (int(v) for v in scene["image"])
    if min(vol.shape) < 2:
        raise SceneError("volume: every axis needs at least 2 voxels, got shape %s" % (vol.shape,))
    s = np.array([spacing["x"], spacing["y"], spacing["z"]], dtype=np.float64)
    nz, ny, nx = vol.shape
    g = dict(width=width, height=height, s=s, n=np.array([nx, ny, nz], dtype=np.float64), lo=np.zeros(3),
             hi=np.array([(nx - 1) * s[0], (ny - 1) * s[1], (nz - 1) * s[2]]))
    g["cam"] = orbit_camera(g["lo"], g["hi"], width, height, scene["camera"])
    g["o"], g["d"] = camera_rays(g["cam"], width, height)
    g["t0"], g["t1"] = slab(g["o"], g["d"], g["lo"], g["hi"])
    g["delta"] = float(scene["step"]) * float(np.min(s))
    return g


def march(g, visit):
    """Sample k = 0, 1, ... of every ray of setup() g at once: visit(active, t, u, inside) gets the
    rays still near the box, their sample distances and voxel coordinates, and which samples lie in
    the volume (0 <= u <= n - 1); it returns the rays to keep marching (a mask of active), or None
    for all."""
    o, d, t0, t1, delta, s, n = (g[k] for k in ("o", "d", "t0", "t1", "delta", "s", "n"))
    active = np.nonzero(t1 >= t0)[0]
    k = 0
    while active.size:
        t = t0[active] + k * delta
        keep = t <= t1[active] + delta  # rays still near the box (a margin: inclusion is decided below)
        active, t = active[keep], t[keep]
        if not active.size:
            break
        u = (o[active] + t[:, None] * d[active]) / s
        inside = np.all((u >= 0.0) & (u <= n - 1.0), axis=1)
        kept = visit(active, t, u, inside)
        if kept is not None:
            active = active[kept]
        k += 1


def render_isosurface(vol, spacing, scene, iso):
    """First hits of the surface value >= iso: H x W x 4 (r, g, b, z), float64."""
    g = setup(vol, spacing, scene)
    width, height, s, lo, hi, cam, o, d = (g[k] for k in ("width", "height", "s", "lo", "hi", "cam", "o", "d"))
    colour = [float(c) for c in scene.get("isosurface", {}).get("colour", [0.9, 0.9, 0.9])]
    # The depth mapping (raycast.hpp's depth_range), operation for operation.
    ex, ey, ez = (float(hi[i] - lo[i]) for i in range(3))
    r = 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez)
    cx, cy, cz = (0.5 * (float(lo[i]) + float(hi[i])) - cam["eye"][i] for i in range(3))
    near = math.sqrt(cx * cx + cy * cy + cz * cz) - r
    span = 2.0 * r
    out = np.zeros((o.shape[0], 4))
    out[:, 3] = 1.0

    def visit(active, t, u, inside):
        hit = np.zeros(active.shape, dtype=bool)
        if inside.any():
            hit[inside] = trilinear(vol, u[inside]) >= iso
        if hit.any():
            idx = active[hit]
            shade = lambert(vol, u[hit], d[idx], s)
            for c in range(3):
                out[idx, c] = colour[c] * shade
            out[idx, 3] = (t[hit] - near) / span
        return ~hit

    march(g, visit)
    return out.reshape(height, width, 4)


def render(vol, spacing, scene, early_termination=None, iso=None):
    """The whole ray cast: H x W x 4 premultiplied RGBA (float64); with scene "shading": true, each
    sample's colour lit by lambert(). With iso (a mixed scene): the first sample >= iso is an opaque
    surface, its colour isosurface.colour x lambert() with opacity 1, and the ray stops there."""
    g = setup(vol, spacing, scene)
    width, height, s, o, d = (g[k] for k in ("width", "height", "s", "o", "d"))
    shading = bool(scene.get("shading", False))
    step = float(scene["step"])
    tf = scene["transfer_function"]
    colour = np.asarray(scene.get("isosurface", {}).get("colour", [0.9, 0.9, 0.9]), dtype=np.float64)
    out = np.zeros((o.shape[0], 4))

    def visit(active, t, u, inside):
        if early_termination is not None:
            inside &= out[active, 3] < early_termination
        idx = active[inside]
        hit = np.zeros(active.shape, dtype=bool)
        if idx.size:
            ui = u[inside]
            values = trilinear(vol, ui)
            c = classify(tf, values, step, lambert(vol, ui, d[idx], s) if shading else None)
            if iso is not None:
                surface = values >= iso
                if surface.any():
                    c[surface, :3] = colour[None, :] * lambert(vol, ui[surface], d[idx[surface]], s)[:, None]
                    c[surface, 3] = 1.0
                hit[np.nonzero(inside)[0][surface]] = True
            transmit = 1.0 - out[idx, 3]
            out[idx] += transmit[:, None] * c
        return ~hit if iso is not None else None

    march(g, visit)
    return out.reshape(height, width, 4)


def to_8bit(image, background):
    """8-bit RGB of a premultiplied image over a background colour, rounded to nearest (ties to even)."""
    bg = np.asarray(background, dtype=np.float64)[:3]
    rgb = image[..., :3].astype(np.float64) + (1.0 - image[..., 3:4].astype(np.float64)) * bg
    return np.rint(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


def main():
    p = argparse.ArgumentParser(description="Serial NumPy full ray caster (dsh's oracle).")
    p.add_argument("--volume", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--out", required=True, help="H x W x 4 premultiplied RGBA float64 .npy")
    p.add_argument("--png", help="also write the 8-bit image over the scene background")
    p.add_argument("--early-termination", type=float, default=None, help="stop rays at this opacity")
    p.add_argument("--mode", choices=["volume", "isosurface", "mixed"], default="volume")
    p.add_argument("--iso", type=float, default=None, help="isosurface value (default: the scene's isosurface.value)")
    a = p.parse_args()
    try:
        vol, file_spacing = load_volume(a.volume)
        scene = load_scene(a.scene)
        spacing = scene.get("spacing") or file_spacing or {"x": 1.0, "y": 1.0, "z": 1.0}
        if a.mode in ("isosurface", "mixed"):
            iso = a.iso if a.iso is not None else scene.get("isosurface", {}).get("value")
            if iso is None:
                raise SceneError("--mode %s needs a value: --iso VALUE or the scene's isosurface.value" % a.mode)
        if a.mode == "isosurface":
            img = render_isosurface(vol, spacing, scene, float(iso))
        else:
            img = render(vol, spacing, scene, a.early_termination, float(iso) if a.mode == "mixed" else None)
    except (SceneError, OSError, KeyError) as e:
        print("raycast.py: error: %s" % e, file=sys.stderr)
        return 2
    np.save(a.out, img)
    if a.png:
        from PIL import Image  # PyPI pillow

        if a.mode == "isosurface":
            drawn = img[..., 3:4] < 1.0
            bg = np.asarray(scene["background"], dtype=np.float64)[:3]
            rgb = np.where(drawn, img[..., :3], bg)
            Image.fromarray(np.rint(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)).save(a.png)
        else:
            Image.fromarray(to_8bit(img, scene["background"])).save(a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
