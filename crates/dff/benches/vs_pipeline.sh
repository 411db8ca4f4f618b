#!/usr/bin/env bash
# Benchmark (never run by the tests): `lcdepth solve` against the one-pass OpenCV-contrib
# baseline `dff_ref_pipeline.py` as whole processes, on the same rendered 80-frame stack, in
# alternating runs (ours, theirs, ours, theirs, …), at 2 threads each and at 1 thread each.
#
#   LCDEPTH_BENCH_VENV=/path/to/venv crates/dff/benches/vs_pipeline.sh [STACK_DIR]
#
# LCDEPTH_BENCH_VENV  a venv with `pip install numpy==2.4.6 opencv-contrib-python-headless==5.1.0.95`
#                     (absent: the benchmark is skipped with a message)
# LCDEPTH_BENCH_REF   the baseline script (default ../shared/bench/dff_ref_pipeline.py)
# LCDEPTH_BENCH_RUNS  rounds per thread count (default 7; the median is reported)
#
# Prints per command and thread count the median wall and CPU (user + system) time, the ratios
# against the targets (≥ 5× wall at 2 threads, ≥ 4× at 1 thread) and each command's peak RSS
# (target for ours: ≤ 64 MiB), and the load average at the end. Ours runs twice per round:
# with the baseline's outputs (the like-for-like ratio, the one the targets are for) and with
# all of its outputs (the ratio of the default command, also printed).
# LCDEPTH_BIN         the lcdepth binary (default target/release/lcdepth, built if missing)
# STACK_DIR           a stack folder with stack.json (default target/bench-dff/card80, rendered
#                     with `lcdepth render scenes/card.gltf` if missing)
#
# Work on each side. Baseline: per frame decode the PNG as gray (OpenCV's IMREAD_GRAYSCALE),
# MLAP with T1 = 20, T2 = 230, 3×3 mean, guided filter r = 10, ε = 1e-3 with the frame as
# guide, running WTA and AIF; writes depth (npy) and the AIF (png). Ours, like for like:
# `lcdepth solve STACK --no-refine --outputs depth.npy,aif.png` (the paper pipeline: the same
# stages on the Rec. 601 luma of the RGB frames, with the AIF kept in RGB; the same two files
# plus solve.json). Ours, everything: `lcdepth solve STACK --no-refine`, which also folds the
# WTA of the raw FM and the confidence's state per frame and writes depth EXR/NPY/PNG, index and
# confidence NPY, AIF and confidence PNG. `--pipeline paper` adds no sub-frame interpolation;
# its refinement is what `--no-refine` switches off.
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
cd "$root"
if [[ -z "${LCDEPTH_BENCH_VENV:-}" || ! -x "${LCDEPTH_BENCH_VENV}/bin/python" ]]; then
    echo "vs_pipeline: skipped: set LCDEPTH_BENCH_VENV to a venv with numpy==2.4.6 and opencv-contrib-python-headless==5.1.0.95"
    exit 0
fi
py="${LCDEPTH_BENCH_VENV}/bin/python"
ref="${LCDEPTH_BENCH_REF:-$root/../shared/bench/dff_ref_pipeline.py}"
[[ -f "$ref" ]] || { echo "vs_pipeline: skipped: $ref not found (set LCDEPTH_BENCH_REF)"; exit 0; }
bin="${LCDEPTH_BIN:-$root/target/release/lcdepth}"
[[ -x "$bin" ]] || cargo build --release -p lcdepth-cli
stack="${1:-$root/target/bench-dff/card80}"
if [[ ! -f "$stack/stack.json" ]]; then
    "$bin" render "$root/scenes/card.gltf" --out "$stack"
fi
exec "$py" - "$bin" "$ref" "$stack" "${LCDEPTH_BENCH_RUNS:-7}" <<'PY'
import json, os, shutil, subprocess, sys, tempfile, time
bin_, ref, stack, runs = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
meta = json.load(open(os.path.join(stack, "stack.json")))
work = tempfile.mkdtemp(prefix="lcdepth-vs-pipeline-")
focus = os.path.join(work, "focus.csv")
with open(focus, "w") as f:
    f.writelines("%.17g\n" % fr["focus_distance_m"] for fr in meta["frames"])
frames_dir = os.path.dirname(os.path.join(stack, meta["frames"][0]["file"]))

def timed(cmd):
    """Wall time, user + system CPU time and peak RSS (MiB) of this one process."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{cmd[0]} failed with exit code {proc.returncode}")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0

def ours(threads, lean):
    out = os.path.join(work, "ours")
    shutil.rmtree(out, ignore_errors=True)
    extra = ["--outputs", "depth.npy,aif.png"] if lean else []
    return [bin_, "solve", stack, "--out", out, "--no-refine", "--threads", str(threads)] + extra

def theirs(threads):
    return [sys.executable, ref, frames_dir, focus, os.path.join(work, "ref.npy"),
            "--threads", str(threads)]

med = lambda v: sorted(v)[len(v) // 2]
# The targets: wall-time ratio per thread count, and our peak RSS on 80 × 640×480 frames.
TARGET = {2: 5.0, 1: 4.0}
RSS_TARGET_MIB = 64
rss = {}
print(f"{len(meta['frames'])} frames {meta['width']}×{meta['height']} from {stack}; "
      f"{runs} alternating rounds per thread count, whole processes")
timed(ours(2, True)); timed(ours(2, False)); timed(theirs(2))  # warm the page cache and the imports
for threads in (2, 1):
    a, full, b = [], [], []
    for _ in range(runs):
        a.append(timed(ours(threads, True)))
        b.append(timed(theirs(threads)))
        full.append(timed(ours(threads, False)))
    for name, s in ((f"lcdepth solve --no-refine --outputs depth.npy,aif.png --threads {threads}", a),
                    (f"lcdepth solve --no-refine --threads {threads}", full),
                    (f"dff_ref_pipeline.py --threads {threads}", b)):
        print(f"  {name:<66} wall median {med([x[0] for x in s]):6.3f} s  CPU median "
              f"{med([x[1] for x in s]):6.3f} s  runs [{', '.join('%.3f' % x[0] for x in s)}]")
    target = TARGET[threads]
    for what, s in (("like for like (the baseline's outputs)", a), ("all outputs", full)):
        ratio = med([x[0] for x in b]) / med([x[0] for x in s])
        cpu = med([x[1] for x in b]) / med([x[1] for x in s])
        print(f"  ratio at {threads} thread{'s' if threads > 1 else ''}, {what}: {ratio:.2f}× wall, "
              f"{cpu:.2f}× CPU  (target ≥ {target}× wall: {'met' if ratio >= target else 'NOT met'})")
    rss[threads] = (max(x[2] for x in a), max(x[2] for x in full), max(x[2] for x in b))
for threads, (lean_rss, full_rss, theirs_rss) in rss.items():
    print(f"  peak RSS at {threads} thread{'s' if threads > 1 else ''}: lcdepth {lean_rss:.1f} MiB like for like, "
          f"{full_rss:.1f} MiB all outputs (target ≤ {RSS_TARGET_MIB} MiB: "
          f"{'met' if max(lean_rss, full_rss) <= RSS_TARGET_MIB else 'NOT met'}), baseline {theirs_rss:.1f} MiB")
print("load average:", open("/proc/loadavg").read().strip())
shutil.rmtree(work, ignore_errors=True)
PY
