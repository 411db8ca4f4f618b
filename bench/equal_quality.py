"""Equal-quality rendering time: lcdepth against Mitsuba 3 `unlit` (run by hand, not in CI).

The question: how long does each renderer take to bring an 80-frame 640×480 stack to a
Monte-Carlo RMSE of at most 0.5 DN? Both render the geometry of bench/mitsuba_parity.py (our
exact two-lens system; Mitsuba's `thinlens` camera at the entrance pupil with the exact image
scale), geometric defocus only: no PSF, no sensor, no noise, box pixel, linear radiance.

For each renderer and each sampled frame of the sweep (default: in focus at 20 cm, 10 px and
40 px blur there, the far end; as in the parity script):

1. its **own reference**: two independent renders of `--ref-spp`/2 samples each (different
   seeds); their mean is the reference, and their difference gives the reference's own
   variance σ²_ref = mean((A − B)²)/4, which is subtracted below;
2. a ladder of sample counts (`--ladder`, default 4, 16, 64, 256, 1024: squares of powers of two,
   the counts `ldsampler` takes without rounding), each rendered with a third seed
   and timed (ours: the tracing of the frame inside the process, the second of two identical
   renders, without scene loading and the EXR write; Mitsuba: `mi.render` + `dr.eval`, the
   second of two identical calls so that Dr.Jit's kernel compilation is not counted; each count up to `--pass-spp`, 1024, in one
   call, so that its samples are one low-discrepancy set, as ours are);
3. RMSE in DN = dn_per_unit · sqrt(mean((x − ref)²) − σ²_ref) over every pixel and channel,
   dn_per_unit being the default stack's 8-bit output slope (frames.json);
4. the sample count n* where the RMSE falls to `--target-dn` (interpolated in log–log between
   ladder points) and its time t(n*) (interpolated linearly in n), scaled from the window to
   the full 640×480 frame.

The stack's time is `--stack-frames` × the mean over the sampled frames of t(n*) (each frame at
its own n*), and, beside it, with one sample count for the whole stack (the largest n*). The
ratio printed is Mitsuba's time over ours; ours is run with point (bilinear) lookups, the
like-for-like set-up, and with the per-sample footprint filter, the default.

    export DRJIT_LIBLLVM_PATH=/work/llvm19/root/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
    cargo build --release -p lcdepth-render --example radiance_exr
    target/release/lcdepth scenes --out /tmp/lcscenes
    /work/venv-mitsuba/bin/python bench/equal_quality.py /tmp/lcscenes/card.gltf /tmp/eq

Writes OUT/equal_quality.json and, if matplotlib is importable, OUT/equal_quality.png (RMSE
against frame time, log–log).
"""
import argparse, json, math, os, re, subprocess, sys, time
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_parity as P  # noqa: E402

EXAMPLE = os.path.join(P.ROOT, "target", "release", "examples", "radiance_exr")


def ours_render(scene, out, spp, frames, threads, crop, seed, filt, warm=False):
    """Renders `frames` at `spp`; returns {frame: (image, render seconds)}. `warm`: each frame
    is rendered twice and the second is timed (like Mitsuba's second call)."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads), LCDEPTH_SEED=str(seed),
               LCDEPTH_FILTER=filt, LCDEPTH_CROP=",".join(str(c) for c in crop))
    if warm:
        env["LCDEPTH_WARM"] = "1"
    os.makedirs(out, exist_ok=True)
    r = subprocess.run([EXAMPLE, scene, out, str(spp)] + [str(f) for f in frames], check=True,
                       env=env, capture_output=True, text=True)
    times = {int(m.group(1)): float(m.group(2))
             for m in re.finditer(r"frame (\d+):.*render_s=([0-9.]+)", r.stdout)}
    return {f: (P.read_exr(os.path.join(out, f"{f:04d}.exr")), times[f]) for f in frames}


class Mitsuba:
    def __init__(self, info, shapes, threads, sampler, crop, pass_spp):
        import mitsuba as mi, drjit as dr
        mi.set_variant("llvm_ad_rgb")
        dr.set_thread_count(threads)
        self.mi, self.dr, self.info, self.sampler, self.crop = mi, dr, info, sampler, crop
        self.pass_spp = pass_spp
        self.scene = mi.load_dict(P.mitsuba_scene_dict(shapes))

    def render(self, frame, spp, seed, timed=False):
        """The mean of `spp` samples in passes of at most `pass_spp`; (image, seconds)."""
        mi, dr = self.mi, self.dr
        p = min(spp, self.pass_spp)
        sensor = mi.load_dict(P.mitsuba_sensor_dict(self.info, frame, self.crop, self.sampler, p))
        n = spp // p

        def run():
            acc = None
            t0 = time.perf_counter()
            for k in range(n):
                img = mi.render(self.scene, sensor=sensor, spp=p, seed=seed * 100003 + k)
                acc = img if acc is None else acc + img
                dr.eval(acc)
            return acc, time.perf_counter() - t0

        acc, t = run()
        if timed:   # the second, cached-kernel call is the one timed
            acc, t = run()
        return np.array(acc, dtype=np.float64)[..., :3] / n, t


def crossing(ladder, rmse, target):
    """(n*, extrapolated?) where the RMSE reaches `target`, log–log between ladder points."""
    for k, (n, e) in enumerate(zip(ladder, rmse)):
        if e <= target:
            if k == 0:
                return float(n), False
            n0, e0 = ladder[k - 1], rmse[k - 1]
            s = math.log(e / e0) / math.log(n / n0)
            return n0 * (target / e0) ** (1 / s), False
    n0, n1, e0, e1 = ladder[-2], ladder[-1], rmse[-2], rmse[-1]
    if not 0 < e1 < e0:
        return math.inf, True
    s = math.log(e1 / e0) / math.log(n1 / n0)
    return n1 * (target / e1) ** (1 / s), True


def time_at(ladder, times, n):
    """Frame time at n samples: linear in n between the ladder points (beyond: the last rate)."""
    for k in range(1, len(ladder)):
        if n <= ladder[k]:
            n0, n1, t0, t1 = ladder[k - 1], ladder[k], times[k - 1], times[k]
            return t0 + (t1 - t0) * (n - n0) / (n1 - n0) if n >= n0 else t0 * n / n0
    return times[-1] * n / ladder[-1]


def study(renderers, frames, a, dn, scale):
    """References, ladders and crossings of every renderer ({name: render}); the ladders'
    timed renders alternate between the renderers at every frame and sample count, so that a
    change of the machine's load falls on all of them alike."""
    refs = {}
    for name, render in renderers.items():
        for f in frames:
            ra, _ = render(f, a.ref_spp // 2, 1)
            rb, _ = render(f, a.ref_spp // 2, 2)
            refs[name, f] = (0.5 * (ra + rb), float(((ra - rb) ** 2).mean()) / 4)
    rmse = {k: [] for k in refs}
    times = {k: [] for k in refs}
    for f in frames:
        for n in a.ladder:
            for name, render in renderers.items():
                img, t = render(f, n, 3, timed=True)
                ref, var_ref = refs[name, f]
                mse = float(((img - ref) ** 2).mean())
                rmse[name, f].append(dn * math.sqrt(max(mse - var_ref, 0.0)))
                times[name, f].append(t * scale)
    results = {}
    for name in renderers:
        rows = []
        for f in frames:
            e, t, var_ref = rmse[name, f], times[name, f], refs[name, f][1]
            n_star, extra = crossing(a.ladder, e, a.target_dn)
            t_star = time_at(a.ladder, t, n_star)
            rows.append(dict(frame=f, ref_rmse_dn=dn * math.sqrt(var_ref), ladder=a.ladder,
                             rmse_dn=e, frame_s=t, n_star=n_star, extrapolated=extra,
                             frame_s_at_n_star=t_star))
            print(f"{name:28s} frame {f:2d}: reference noise {dn * math.sqrt(var_ref):.3f} DN; "
                  + " ".join(f"{n}:{x:.2f}" for n, x in zip(a.ladder, e))
                  + f" DN; n* = {n_star:.1f}{' (extrapolated)' if extra else ''}, "
                  f"{t_star:.3f} s a 640×480 frame", flush=True)
        per_frame = a.stack_frames * float(np.mean([r["frame_s_at_n_star"] for r in rows]))
        one = max(r["n_star"] for r in rows)
        one_spp = a.stack_frames * float(np.mean([time_at(a.ladder, r["frame_s"], one)
                                                   for r in rows]))
        print(f"{name:28s} {a.stack_frames} frames: {per_frame:.1f} s (each frame at its n*), "
              f"{one_spp:.1f} s (all at n* = {one:.1f})", flush=True)
        results[name] = dict(rows=rows, stack_s=per_frame, stack_s_one_spp=one_spp, one_spp=one)
    return results


def plot(results, a, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, axes = plt.subplots(1, len(results[next(iter(results))]["rows"]), figsize=(14, 3.6),
                             sharey=True, squeeze=False)
    axes = axes[0]
    for name, res in results.items():
        for ax, r in zip(axes, res["rows"]):
            ax.loglog(r["frame_s"], r["rmse_dn"], "o-", label=name, ms=3)
            ax.set_title(f"frame {r['frame']}")
            ax.axhline(a.target_dn, color="k", lw=0.6, ls=":")
            ax.set_xlabel("time per 640×480 frame (s)")
    axes[0].set_ylabel("Monte-Carlo RMSE (8-bit DN)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, nargs="*")
    ap.add_argument("--ref-depth", type=float, default=0.20)
    ap.add_argument("--crop", type=int, nargs=4, metavar=("X", "Y", "W", "H"))
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--ladder", type=int, nargs="+", default=[4, 16, 64, 256, 1024])
    ap.add_argument("--target-dn", type=float, default=0.5)
    ap.add_argument("--stack-frames", type=int, default=80)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sampler", default="ldsampler", help="Mitsuba's sampler")
    ap.add_argument("--pass-spp", type=int, default=1024,
                    help="Mitsuba's samples per render call (a call's samples form one "
                         "low-discrepancy set; passes of fewer are independent sets)")
    ap.add_argument("--skip-ours", action="store_true", help="Mitsuba only (a check)")
    a = ap.parse_args()
    square = lambda n: n > 0 and n & (n - 1) == 0 and math.isqrt(n) ** 2 == n
    if not (all(square(n) for n in a.ladder) and a.ref_spp % 128 == 0):
        sys.exit("--ladder must be squares of powers of two and --ref-spp a multiple of 128 "
                 "(Mitsuba's ldsampler rounds other counts)")
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "lcdepth-render",
                    "--example", "radiance_exr"], check=True, cwd=P.ROOT)
    os.makedirs(a.out, exist_ok=True)
    subprocess.run([EXAMPLE, a.scene, a.out, "1"], check=True, capture_output=True)
    info = json.load(open(os.path.join(a.out, "frames.json")))
    frames = a.frames or P.sweep_frames(info, a.ref_depth)
    crop = a.crop or [0, 0, info["width_px"], info["height_px"]]
    scale = info["width_px"] * info["height_px"] / (crop[2] * crop[3])
    dn = info["dn_per_unit"]
    print(f"scene {a.scene}; frames {frames}; window {crop} of {info['width_px']}×"
          f"{info['height_px']} (times × {scale:.2f}); {a.threads} threads each; reference "
          f"{a.ref_spp} spp; target {a.target_dn} DN at {dn:.2f} DN per unit radiance",
          flush=True)
    filters = () if a.skip_ours else ("point", "footprint")
    renderers = {}
    for filt in filters:
        renderers[f"lcdepth {filt}"] = (
            lambda f, n, seed, timed=False, filt=filt: ours_render(
                a.scene, os.path.join(a.out, f"ours_{filt}"), n, [f], a.threads, crop, seed,
                filt, warm=timed)[f])
    shapes, ambient = P.gltf_shapes(a.scene, os.path.join(a.out, "mitsuba_obj"))
    if any(x != 1.0 for x in ambient):
        sys.exit("the Mitsuba set-up needs the scene's ambient radiance to be 1")
    mk = f"mitsuba unlit {a.sampler}"
    renderers[mk] = Mitsuba(info, shapes, a.threads, a.sampler, crop, a.pass_spp).render
    results = study(renderers, frames, a, dn, scale)
    for filt in filters:
        o, t = results[f"lcdepth {filt}"], results[mk]
        print(f"equal quality ({a.target_dn} DN), {a.stack_frames} frames 640×480, {a.threads} "
              f"threads each: mitsuba unlit ({a.sampler}, bilinear) {t['stack_s']:.1f} s / lcdepth "
              f"{filt} lookups {o['stack_s']:.1f} s = {t['stack_s'] / o['stack_s']:.2f}× "
              f"(one spp for the stack: {t['stack_s_one_spp'] / o['stack_s_one_spp']:.2f}×)")
    json.dump(dict(frames=frames, crop=crop, dn_per_unit=dn, target_dn=a.target_dn,
                   ref_spp=a.ref_spp, threads=a.threads, results=results),
              open(os.path.join(a.out, "equal_quality.json"), "w"), indent=1)
    plot(results, a, os.path.join(a.out, "equal_quality.png"))


if __name__ == "__main__":
    main()
