"""Depth rendering: skinning + z-buffer render of one frame, and a whole synthetic frame.

Skinning and z-buffer rendering of one 320x240 frame, and a whole synthetic
camera frame (skin, render, compose with the background, sensor noise).

The baseline in the same run is trimesh ray casting of the same mesh. Targets: skinning + render
<= 1 ms median; the render faster than the baseline; a synthetic frame within the 60 fps budget
(p90 <= 16.7 ms), so the ``depth_source`` node sustains 60 fps.
"""

from __future__ import annotations

import argparse
import io
import time


from handgrasp.bench.report import BenchResult, latency_summary, verdict

RENDER_TARGET_MS = 1.0
#: the render's median against the ray-cast baseline's: the z-buffer must beat it
SPEEDUP_TARGET = 1.0
FRAME_BUDGET_MS = 1000.0 / 60.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=300, help="frames timed per step")


def _synthetic_frame_ms(repeats: int) -> dict[str, float]:
    from hand_tracking.synth.depth_camera import SyntheticDepthCamera

    camera = SyntheticDepthCamera("asl_poses", subject_seed=1, noise=1.0)
    camera.frame(0)  # warm-up: numba kernels
    times = []
    for k in range(repeats):
        start = time.perf_counter()
        camera.frame(k % len(camera))
        times.append((time.perf_counter() - start) * 1e3)
    return latency_summary(times)


def run(args: argparse.Namespace) -> BenchResult:
    from hand_tracking.render.bench import print_table, run_render_benchmark

    result = run_render_benchmark(repeats=args.repeats)
    frame = _synthetic_frame_ms(args.repeats)
    out = io.StringIO()
    print_table(result, file=out)
    measured = result["skin_and_render_ms"] or result["render_ms"]
    render_ok = measured["median"] <= RENDER_TARGET_MS
    speedup_ok = result["speedup"] > SPEEDUP_TARGET
    frame_ok = frame["p90_ms"] <= FRAME_BUDGET_MS
    out.write(f"{'skinning + render median <= 1 ms':<58} {measured['median']:>10.3f}"
              f" {'':>10} {verdict(render_ok):>6}\n")
    out.write(f"{f'render speed-up over the baseline > {SPEEDUP_TARGET:g}x':<58} "
              f"{result['speedup']:>10.1f} {'':>10} {verdict(speedup_ok):>6}\n")
    out.write(f"{'synthetic camera frame (with noise) p50 / p90 ms':<58} {frame['p50_ms']:>10.3f}"
              f" {frame['p90_ms']:>10.3f} {verdict(frame_ok):>6}\n")
    out.write(f"{'  -> sustainable frame rate at p90, fps':<58} "
              f"{1000.0 / frame['p90_ms']:>10.1f}\n")
    figures = {**result, "synthetic_frame_ms": frame,
               "targets": {"skin_and_render_median_ms": RENDER_TARGET_MS,
                           "speedup": SPEEDUP_TARGET, "synthetic_frame_p90_ms": FRAME_BUDGET_MS}}
    return BenchResult(out.getvalue().rstrip(), figures,
                       bool(render_ok and speedup_ok and frame_ok))
