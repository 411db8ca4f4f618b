"""Image parity of lcdepth's defocused frames with Mitsuba 3 (run by hand, not in CI).

Renders the same frames of a glTF scene with both renderers and compares the linear radiance:
PSNR per frame (peak = radiance 1, a white unlit surface), error statistics, a binned RMSE map
and error images.

Ours: `cargo run --release -p lcdepth-render --example radiance_exr` (PSF, sensor and noise
off; a polariser, so every sample sees the LC power; a 1 ns exposure without rolling shutter,
so each frame has one focus; bilinear point lookups; box pixel; linear radiance as EXR).

Mitsuba (`llvm_ad_rgb`): the exact system's object-space geometry, from our frames.json:
a `thinlens` camera at the entrance pupil (the LC lens plane, the stop, `lc_to_main_m` in front
of the main lens), aperture radius = the stop radius, `focus_distance` = the exact in-focus depth
from the main lens minus `lc_to_main_m`, horizontal field of view 2·atan(W/2·pitch / image
scale) with the chief-ray image scale (m/rad) of the system; the textures as area emitters with
bilinear lookups (the `unlit` set-up: radiance = base colour × ambient, which is what our
diffuse shading under a uniform, unoccluded ambient dome gives); box pixel filter; `ldsampler`.
Mitsuba's own Monte-Carlo noise is estimated from two independent halves of its samples.

    python3 -m venv /work/venv-mitsuba && /work/venv-mitsuba/bin/pip install mitsuba==3.9.1 numpy OpenEXR pillow
    # llvm_ad_rgb aborts in code generation with Debian 12's libLLVM 15 on this CPU; LLVM 19:
    mkdir -p /work/llvm19 && cd /work/llvm19 && apt-get download libllvm19 && dpkg -x libllvm19_*.deb root && cd -
    export DRJIT_LIBLLVM_PATH=/work/llvm19/root/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
    target/release/lcdepth scenes --out /tmp/lcscenes
    /work/venv-mitsuba/bin/python bench/mitsuba_parity.py /tmp/lcscenes/card.gltf /tmp/parity --spp 1024

Frames: the one in focus at `--ref-depth` (default 0.20 m), the ones nearest 10 px and 40 px
blur diameter there, and the last frame of the sweep (or `--frames`). `--crop X Y W H` compares
a window of the full field (both sides render the full-field geometry; Mitsuba only the
window's pixels). `--threads` sets both renderers' thread counts.
"""
import argparse, json, math, os, struct, subprocess, sys, time
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ours(scene, out, spp, frames, threads, crop=None):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    if crop:
        env["LCDEPTH_CROP"] = ",".join(str(c) for c in crop)
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "lcdepth-render", "--example",
           "radiance_exr", "--", scene, out, str(spp)] + [str(f) for f in frames]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, env=env)
    return time.perf_counter() - t0


def read_exr(path):
    import OpenEXR
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64)
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], -1)


# --- glTF → OBJ (world-space triangles, UVs, base colour) --------------------------------
def node_matrix(n):
    if "matrix" in n:
        return np.array(n["matrix"], dtype=np.float64).reshape(4, 4).T
    t = np.array(n.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = n.get("rotation", [0, 0, 0, 1])
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.array(n.get("scale", [1, 1, 1]), dtype=np.float64)
    m[:3, 3] = t
    return m


def accessor(g, blob, i):
    a = g["accessors"][i]
    v = g["bufferViews"][a["bufferView"]]
    comp = {5126: np.float32, 5123: np.uint16, 5125: np.uint32, 5121: np.uint8}[a["componentType"]]
    n = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    stride = v.get("byteStride", 0) or n * np.dtype(comp).itemsize
    raw = np.frombuffer(blob, dtype=np.uint8, count=stride * (a["count"] - 1) + n * np.dtype(comp).itemsize, offset=off)
    rows = [np.frombuffer(raw[k * stride:k * stride + n * np.dtype(comp).itemsize].tobytes(), dtype=comp)
            for k in range(a["count"])]
    return np.array(rows)


def gltf_shapes(path, workdir):
    """(obj path, texture path or None, base colour factor) per primitive."""
    g = json.load(open(path))
    base = os.path.dirname(os.path.abspath(path))
    blob = open(os.path.join(base, g["buffers"][0]["uri"]), "rb").read()
    scene = g["scenes"][g.get("scene", 0)]
    shapes = []
    os.makedirs(workdir, exist_ok=True)

    def visit(ni, parent):
        n = g["nodes"][ni]
        m = parent @ node_matrix(n)
        if "mesh" in n:
            for pi, prim in enumerate(g["meshes"][n["mesh"]]["primitives"]):
                pos = accessor(g, blob, prim["attributes"]["POSITION"]).astype(np.float64)
                pos = (m[:3, :3] @ pos.T).T + m[:3, 3]
                uv = accessor(g, blob, prim["attributes"]["TEXCOORD_0"]).astype(np.float64) \
                    if "TEXCOORD_0" in prim["attributes"] else np.zeros((len(pos), 2))
                idx = accessor(g, blob, prim["indices"]).reshape(-1, 3) if "indices" in prim \
                    else np.arange(len(pos)).reshape(-1, 3)
                mat = g["materials"][prim.get("material", 0)]["pbrMetallicRoughness"]
                tex = None
                if "baseColorTexture" in mat:
                    img = g["textures"][mat["baseColorTexture"]["index"]]["source"]
                    tex = os.path.join(base, g["images"][img]["uri"])
                factor = mat.get("baseColorFactor", [1, 1, 1, 1])[:3]
                obj = os.path.join(workdir, f"node{ni}_prim{pi}.obj")
                with open(obj, "w") as f:
                    for p in pos:
                        f.write("v %.12g %.12g %.12g\n" % tuple(p))
                    for u, v in uv:   # OBJ's v runs up; glTF's (0, 0) is the image's top-left
                        f.write("vt %.12g %.12g\n" % (u, 1.0 - v))
                    for a, b, c in idx:
                        # Area emitters emit on the front side: wind every triangle to face the
                        # camera (at the origin).
                        nrm = np.cross(pos[b] - pos[a], pos[c] - pos[a])
                        if nrm @ (-pos[a]) < 0:
                            b, c = c, b
                        f.write("f %d/%d %d/%d %d/%d\n" % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1))
                shapes.append((obj, tex, factor))
        for c in n.get("children", []):
            visit(c, m)

    for ni in scene["nodes"]:
        visit(ni, np.eye(4))
    amb = scene.get("extras", {}).get("lcdepth", {}).get("ambient_radiance", 1.0)
    return shapes, np.broadcast_to(np.array(amb, dtype=np.float64), (3,))


def mitsuba_scene_dict(shapes, ambient=(1.0, 1.0, 1.0)):
    """The `unlit` scene: every shape an area emitter of its texture (bilinear) or colour."""
    sc = {"type": "scene", "integrator": {"type": "path", "max_depth": 1}}
    for i, (obj, tex, factor) in enumerate(shapes):
        if tex:
            if not (all(f == 1 for f in factor) and all(x == 1.0 for x in ambient)):
                sys.exit("textured materials with an ambient other than 1 are not supported")
            rad = {"type": "bitmap", "filename": tex, "filter_type": "bilinear", "wrap_mode": "repeat"}
        else:
            rad = {"type": "rgb", "value": [float(f * x) for f, x in zip(factor, ambient)]}
        sc[f"shape{i}"] = {"type": "obj", "filename": obj, "face_normals": True,
                           "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
                           "emitter": {"type": "area", "radiance": rad}}
    return sc


def hfov_deg(info):
    """Horizontal field of view from the exact chief-ray image scale."""
    w = info["width_px"]
    return math.degrees(2 * math.atan(w / 2 * info["pixel_pitch_m"] / info["image_scale_m_per_rad"]))


def mitsuba_sensor_dict(info, frame, crop, sampler, spp):
    """A `thinlens` camera at the entrance pupil, focused where frame `frame` of ours is."""
    import mitsuba as mi
    d = info["lc_to_main_m"]
    film = {"type": "hdrfilm", "width": info["width_px"], "height": info["height_px"],
            "rfilter": {"type": "box"}, "pixel_format": "rgb", "crop_offset_x": crop[0],
            "crop_offset_y": crop[1], "crop_width": crop[2], "crop_height": crop[3]}
    return {
        "type": "thinlens", "fov": hfov_deg(info), "fov_axis": "x", "near_clip": 1e-4,
        "far_clip": 100.0, "aperture_radius": info["stop_radius_m"],
        "focus_distance": info["frames"][frame]["focus_m"] - d,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, -d], target=[0, 0, -d - 1], up=[0, 1, 0]),
        "film": film, "sampler": {"type": sampler, "sample_count": spp}}


def sweep_frames(info, ref_depth):
    """In focus at `ref_depth`, nearest 10 px and 40 px blur there, and the sweep's last frame."""
    depths = [0.10, 0.15, 0.20, 0.25, 0.30]
    col = depths.index(ref_depth)
    blur = np.array([f["blur_px_at"][col] for f in info["frames"]])
    return sorted({int(blur.argmin()), int(np.abs(blur - 10).argmin()),
                   int(np.abs(blur - 40).argmin()), len(blur) - 1})


def mitsuba_frames(info, frames, shapes, ambient, spp, pass_spp, crop, threads):
    import mitsuba as mi, drjit as dr
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(threads)
    scene = mi.load_dict(mitsuba_scene_dict(shapes, ambient))
    results = {}
    for fr in frames:
        sensor = mi.load_dict(mitsuba_sensor_dict(info, fr, crop, "ldsampler", pass_spp))
        halves = [None, None]
        t0 = time.perf_counter()
        n = spp // pass_spp
        for k in range(n):
            img = mi.render(scene, sensor=sensor, spp=pass_spp, seed=1 + k)
            j = k % 2
            halves[j] = img if halves[j] is None else halves[j] + img
            dr.eval(halves[j])
        a, b = (np.array(x, dtype=np.float64)[..., :3] / (n // 2) for x in halves)
        results[fr] = (0.5 * (a + b), a, b, time.perf_counter() - t0)
    return results, hfov_deg(info)


def psnr(mse):
    return float("inf") if mse == 0 else 10 * math.log10(1.0 / mse)


def save_error_png(diff, path, full_scale):
    from PIL import Image
    v = np.clip(np.abs(diff).mean(-1) / full_scale, 0, 1)
    Image.fromarray((v * 255 + 0.5).astype(np.uint8)).save(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--pass-spp", type=int, default=16, help="Mitsuba samples per render call")
    ap.add_argument("--frames", type=int, nargs="*")
    ap.add_argument("--ref-depth", type=float, default=0.20)
    ap.add_argument("--crop", type=int, nargs=4, metavar=("X", "Y", "W", "H"))
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    a = ap.parse_args()
    if a.pass_spp not in (1, 4, 16, 64, 256, 1024) or a.spp % (2 * a.pass_spp):
        sys.exit("--pass-spp must be a square power of two (ldsampler) and divide --spp / 2")
    os.makedirs(a.out, exist_ok=True)
    ours(a.scene, a.out, a.spp, [], a.threads)   # frames.json only
    info = json.load(open(os.path.join(a.out, "frames.json")))
    depths = [0.10, 0.15, 0.20, 0.25, 0.30]
    blur = np.array([f["blur_px_at"][depths.index(a.ref_depth)] for f in info["frames"]])
    frames = a.frames or sweep_frames(info, a.ref_depth)
    crop = a.crop or [0, 0, info["width_px"], info["height_px"]]
    t_ours = ours(a.scene, a.out, a.spp, frames, a.threads, crop)
    shapes, ambient = gltf_shapes(a.scene, os.path.join(a.out, "mitsuba_obj"))
    mit, hfov = mitsuba_frames(info, frames, shapes, ambient, a.spp, a.pass_spp, crop, a.threads)
    x, y, w, h = crop
    print(f"scene {a.scene}, {a.spp} spp both sides, {a.threads} threads, window x {x}..{x + w} "
          f"y {y}..{y + h} of {info['width_px']}×{info['height_px']}, thinlens at z = "
          f"-{info['lc_to_main_m'] * 1e3:.2f} mm, r = {info['stop_radius_m'] * 1e3:.3f} mm, "
          f"hfov {hfov:.5f}° (image scale {info['image_scale_m_per_rad'] * 1e3:.3f} mm/rad)")
    print(f"ours: {t_ours:.1f} s for {len(frames)} frames (with the build check)")
    rows = []
    for fr in frames:
        o = read_exr(os.path.join(a.out, f"{fr:04d}.exr"))   # the window
        m, ma, mb, tm = mit[fr]
        diff = o - m
        mse = float((diff ** 2).mean())
        # Mitsuba's own noise at the full count: the halves differ by 2σ²_half = 4σ²_full.
        m_noise = float(((ma - mb) ** 2).mean()) / 4
        ad = np.abs(diff).mean(-1)
        bh, bw = h // 6, w // 8
        grid = np.sqrt((diff[:6 * bh, :8 * bw] ** 2).mean(-1).reshape(6, bh, 8, bw).mean((1, 3)))
        rec = info["frames"][fr]
        r = dict(frame=fr, p_lc_dpt=rec["p_lc_dpt"], focus_m=rec["focus_m"],
                 blur_px_at_ref=float(blur[fr]), psnr_db=psnr(mse), rmse=math.sqrt(mse),
                 psnr_mitsuba_noise_db=psnr(m_noise), mean_ours=float(o.mean()),
                 mean_mitsuba=float(m.mean()), mean_abs_err=float(ad.mean()),
                 p99_abs_err=float(np.percentile(ad, 99)), max_abs_err=float(ad.max()),
                 mitsuba_s=tm, rmse_grid_8x6=grid.round(5).tolist())
        rows.append(r)
        save_error_png(diff, os.path.join(a.out, f"error_{fr:04d}.png"), 0.1)
        print(f"frame {fr:2d}: P_LC {rec['p_lc_dpt']:+.3f} m⁻¹, focus {rec['focus_m'] * 100:6.2f} cm, "
              f"blur at {a.ref_depth * 100:.0f} cm {blur[fr]:6.1f} px: PSNR {r['psnr_db']:.2f} dB "
              f"(Mitsuba's own noise alone: {r['psnr_mitsuba_noise_db']:.2f} dB), mean {r['mean_ours']:.5f} "
              f"vs {r['mean_mitsuba']:.5f}, |err| mean {r['mean_abs_err']:.5f} p99 {r['p99_abs_err']:.4f} "
              f"max {r['max_abs_err']:.4f}; Mitsuba {tm:.1f} s")
        print("  RMSE map (8×6 blocks):")
        for line in grid:
            print("   " + " ".join(f"{v:.4f}" for v in line))
    json.dump(dict(hfov_deg=hfov, crop=crop, spp=a.spp, rows=rows),
              open(os.path.join(a.out, "parity.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
