#!/usr/bin/env bash
# Bounded memory (issue 8, point 5): renders a long low-resolution synthetic sequence and runs
#   1. `bodyslam infer` pose-only (depth.backend none, --no-map),
#   2. `bodyslam infer` with the map (depth from the sequence, TSDF fusion + mesh),
#   3. `bodyslam train` on a tiny CycleVO for thousands of steps,
# sampling each process's resident memory (VmRSS of /proc/PID/status) every INTERVAL s (0.1) with
# its progress (frames or steps done, read from its progress bar through a pseudo-terminal). Prints
# peak RSS, the slope of RSS per frame/step (least-squares line over the second half of the run,
# when start-up allocations are over, up to the last frame/step: what comes after it, the final
# mesh or checkpoint, is reported apart as the end phase's peak) and writes OUT/memory.json and
# OUT/<run>_rss.csv.
# For the infer runs it also prints what the loop held at the end (timing.json's "memory": TSDF
# blocks and MB, frames kept for re-integration, loop edges and candidates, the most frames held
# waiting for the scale) and the log's state lines (every 1000 frames).
#
#   scripts/memory_check.sh                       5000 frames at 64x48, 3000 training steps
#   FRAMES=2000 STEPS=1000 scripts/memory_check.sh
#   RENDER=1000 scripts/memory_check.sh           render 1000 frames, play them forth and back
#   BODYSLAM=build-rel/bodyslam OUT=runs/memory scripts/memory_check.sh
#   RUNS="train" scripts/memory_check.sh          only some of infer_pose infer_map train
#   INFER_MAP_SET="scale.method=orb" scripts/memory_check.sh   --set overrides of the mapped run
#   INFER_CONFIG=old/infer.yaml BODYSLAM=old/bodyslam scripts/memory_check.sh   another config
# The mapped run measures scale with dense RGB-D odometry (INFER_MAP_SET default
# "scale.method=rgbd"): at 64x48 ORB finds no usable features, so with configs/infer.yaml's orb no
# scale measurement ever comes and the map is built in the pose network's units (hundreds of
# thousands of TSDF blocks: a wrong map, capped by map.max_memory_mb, not a bounded one).
# RENDER < FRAMES (default: RENDER = FRAMES) renders RENDER frames and builds the FRAMES-frame
# sequence from them as hard links in ping-pong order (0..R-1, R-2..1, 0.., groundtruth rows and
# timestamps to match), for machines where rendering thousands of frames takes too long: the
# camera then sweeps the same tube back and forth (revisits: a map that stops growing).
# Needs a built `bodyslam` (default: build/bodyslam) and /usr/bin/python3 (standard library only).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BODYSLAM="${BODYSLAM:-$ROOT/build/bodyslam}"
OUT="${OUT:-$ROOT/runs/memory}"
FRAMES="${FRAMES:-5000}"
RENDER="${RENDER:-$FRAMES}"
WIDTH="${WIDTH:-64}"
HEIGHT="${HEIGHT:-48}"
STEPS="${STEPS:-3000}"
THREADS="${THREADS:-1}"
export INTERVAL="${INTERVAL:-0.1}"
[ -x "$BODYSLAM" ] || { echo "no bodyslam binary at $BODYSLAM (set BODYSLAM=...)" >&2; exit 1; }
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"  # absolute: train_tiny.yaml's data path resolves against its folder
RENDERED="$OUT/seq_${RENDER}_${WIDTH}x${HEIGHT}"
if [ ! -f "$RENDERED/intrinsics.yaml" ]; then
  echo "== rendering $RENDER frames at ${WIDTH}x${HEIGHT} -> $RENDERED"
  SECONDS=0
  "$BODYSLAM" synth --out "$RENDERED" --frames "$RENDER" --width "$WIDTH" --height "$HEIGHT" \
    --seed 1 > "$OUT/synth.log" 2>&1
  echo "   rendered in ${SECONDS} s ($(/usr/bin/python3 -c "print(round($SECONDS / $RENDER, 3))") s/frame)"
fi
SEQ="$RENDERED"
if [ "$RENDER" -lt "$FRAMES" ]; then
  SEQ="$OUT/seq_${FRAMES}_pingpong_of_${RENDER}_${WIDTH}x${HEIGHT}"
  if [ ! -f "$SEQ/intrinsics.yaml" ]; then
    echo "== $FRAMES frames in ping-pong order from $RENDERED -> $SEQ"
    /usr/bin/python3 - "$RENDERED" "$SEQ" "$FRAMES" <<'PY'
import os, re, shutil, sys
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
shutil.rmtree(dst, ignore_errors=True)
rgb = sorted(os.listdir(f"{src}/rgb"))
r = len(rgb)
period = 2 * r - 2
order = [(i % period) if (i % period) < r else period - (i % period) for i in range(n)]
gt = [l for l in open(f"{src}/groundtruth.txt") if l.strip() and not l.startswith("#")]
dt = float(gt[1].split()[0]) - float(gt[0].split()[0])
for sub in ("rgb", "depth"):
    if not os.path.isdir(f"{src}/{sub}"):
        continue
    os.makedirs(f"{dst}/{sub}")
    names = sorted(os.listdir(f"{src}/{sub}"))
    for i, k in enumerate(order):
        os.link(f"{src}/{sub}/{names[k]}", f"{dst}/{sub}/{i:06d}.png")
with open(f"{dst}/groundtruth.txt", "w") as f:
    for i, k in enumerate(order):
        f.write(f"{i * dt:.6f} " + " ".join(gt[k].split()[1:]) + "\n")
intr = open(f"{src}/intrinsics.yaml").read()
intr = re.sub(r"(?m)^num_frames:.*$", f"num_frames: {n}", intr)
open(f"{dst}/intrinsics.yaml", "w").write(intr)
PY
  fi
fi

cat > "$OUT/train_tiny.yaml" <<EOF
# configs/cyclevo_tiny.yaml's network on the rendered sequence, no validation, no sample images.
data:
  train: [$SEQ]
  crop: 32
  step: 1
  workers: 1
model:
  encoder_widths: [8, 16, 32]
  residual_blocks: 2
  pose_conv_width: 32
  pose_hidden: 32
  discriminator:
    base_width: 8
    n_layers: 2
train:
  batch_size: 4
  steps: $STEPS
  seed: 0
  pool_size: 10
  sample_every: 0
  checkpoint_every: 500
  val_every: 0
  best_metric: loss
runtime:
  threads: $THREADS
EOF
RUNS="${RUNS:-infer_pose infer_map train}"
for run in $RUNS; do rm -rf "${OUT:?}/$run"; done

/usr/bin/python3 - "$BODYSLAM" "$OUT" "$SEQ" "${INFER_CONFIG:-$ROOT/configs/infer.yaml}" "$THREADS" \
  "$RUNS" <<'PY'
import json, os, pty, re, select, subprocess, sys, time

exe, out, seq, infer_cfg, threads, selected = sys.argv[1:7]
runs = {
    "infer_pose": [exe, "infer", "--config", infer_cfg, "--sequence", seq, "--out", f"{out}/infer_pose",
                   "--set", "depth.backend=none", "--no-map", "--set", f"runtime.threads={threads}",
                   "--set", "output.write_depth=false"],
    "infer_map": [exe, "infer", "--config", infer_cfg, "--sequence", seq, "--out", f"{out}/infer_map",
                  "--set", "depth.backend=sequence", "--set", "map.enabled=true",
                  "--set", f"runtime.threads={threads}", "--set", "output.write_depth=false"]
                 + [a for kv in os.environ.get("INFER_MAP_SET", "scale.method=rgbd").split()
                    for a in ("--set", kv)],
    "train": [exe, "train", "--config", f"{out}/train_tiny.yaml", "--out", f"{out}/train"],
}
runs = {k: v for k, v in runs.items() if k in selected.split()}
progress_re = re.compile(rb"(\d+)/(\d+) [0-9.]+ it/s")

def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except FileNotFoundError:
        return None
    return None

def fit(xs, ys):
    n = len(xs)
    if n < 2:
        return float("nan")
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else float("nan")

results = {}
for name, cmd in runs.items():
    master, slave = pty.openpty()
    log = open(f"{out}/{name}.log", "wb")
    t0 = time.time()
    p = subprocess.Popen(cmd, stdout=log, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    samples, done, total, tail = [], 0, 0, b""
    csv = open(f"{out}/{name}_rss.csv", "w", buffering=1)  # streamed: readable while it runs
    csv.write("seconds,done,rss_kb\n")
    while True:
        r, _, _ = select.select([master], [], [], float(os.environ["INTERVAL"]))
        if r:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                chunk = b""
            log.write(chunk)
            tail = (tail + chunk)[-4096:]
            m = list(progress_re.finditer(tail))
            if m:
                done, total = int(m[-1].group(1)), int(m[-1].group(2))
        kb = rss_kb(p.pid)
        if p.poll() is not None:
            break
        if kb is not None:
            samples.append((time.time() - t0, done, kb))
            csv.write(f"{samples[-1][0]:.3f},{done},{kb}\n")
    try:  # drain the rest of the progress output
        while True:
            r, _, _ = select.select([master], [], [], 0.1)
            if not r:
                break
            chunk = os.read(master, 65536)
            if not chunk:
                break
            log.write(chunk)
    except OSError:
        pass
    os.close(master)
    log.close()
    seconds = time.time() - t0
    csv.close()
    unit = "step" if name == "train" else "frame"
    moving = [s for s in samples if s[1] > 0]
    # The slope is fitted while frames/steps still run (done < total): the end phase after the
    # last one (infer: mesh + point cloud extraction and PLY writing; train: final checkpoint)
    # allocates at a fixed count and would tilt the line; it is reported on its own.
    running = [s for s in moving if not total or s[1] < total]
    half = [s for s in running if s[1] >= (moving[-1][1] / 2 if moving else 0)]
    slope = fit([s[1] for s in half], [s[2] for s in half])
    peak = max((s[2] for s in samples), default=0)
    end = [s for s in moving if total and s[1] >= total]
    results[name] = {
        "exit_code": p.returncode, "seconds": round(seconds, 1), unit + "s": done, "total": total,
        "samples": len(samples), "peak_rss_mb": round(peak / 1024, 1),
        "rss_at_half_mb": round(half[0][2] / 1024, 1) if half else None,
        f"rss_at_last_{unit}_mb": round(end[0][2] / 1024, 1) if end else None,
        "end_phase_peak_rss_mb": round(max(s[2] for s in end) / 1024, 1) if end else None,
        "rss_at_end_mb": round(samples[-1][2] / 1024, 1) if samples else None,
        f"slope_kb_per_{unit}": round(slope, 3),
        f"slope_mb_per_1000_{unit}s": round(slope * 1000 / 1024, 2),
        "slope_samples": len(half),
    }
    print(f"== {name}: exit {p.returncode}, {done}/{total} {unit}s in {seconds:.0f} s, "
          f"peak RSS {peak / 1024:.1f} MB, second-half slope {slope:.3f} kB/{unit} "
          f"({slope * 1000 / 1024:.2f} MB per 1000 {unit}s, {len(half)} samples), "
          f"{len(samples)} samples", flush=True)
    if end:
        print(f"   at the last {unit}: {end[0][2] / 1024:.1f} MB; after it (end phase) peak "
              f"{max(s[2] for s in end) / 1024:.1f} MB", flush=True)
    timing = f"{out}/{name}/timing.json"
    if name.startswith("infer") and os.path.exists(timing):
        held = json.load(open(timing)).get("memory")
        if held:
            results[name]["held_at_end"] = held
            print("   held at the end: " + ", ".join(f"{k} {v:.1f}" if isinstance(v, float)
                                                     else f"{k} {v}" for k, v in held.items()))
        state = []  # (frame, TSDF MB) of the state lines logged every 1000 frames
        for line in open(f"{out}/{name}/log.txt", errors="replace"):
            if "frames kept for re-integration" in line or "no scale measurement" in line:
                print("   " + line.rstrip())
            m = re.search(r"/(\d+)\.[a-z]+: .* map \d+ blocks \(([0-9.]+) MB\)", line)
            if m:
                state.append((int(m.group(1)) + 1, float(m.group(2))))
        later = [s for s in state if s[0] > total / 2]
        if len(later) >= 2:
            tsdf_slope = fit([s[0] for s in later], [s[1] for s in later]) * 1000
            results[name]["tsdf_slope_mb_per_1000_frames"] = round(tsdf_slope, 2)
            print(f"   TSDF growth over frames {later[0][0]}..{later[-1][0]} (state lines): "
                  f"{tsdf_slope:.2f} MB per 1000 frames")
    if p.returncode != 0:
        print(open(f"{out}/{name}.log", "rb").read()[-2000:].decode(errors="replace"))
summary = {"runs": {}}
if os.path.exists(f"{out}/memory.json"):  # runs measured by an earlier RUNS=... call stay
    summary = json.load(open(f"{out}/memory.json"))
summary["sequence"] = seq
summary["runs"].update(results)
with open(f"{out}/memory.json", "w") as f:
    json.dump(summary, f, indent=2)
print(f"wrote {out}/memory.json")
PY
