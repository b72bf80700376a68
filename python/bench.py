"""Benchmarks of the Python package against the command line, in one run on one machine
(issue 17): a Python loop of `render` against `swarmcam bench --case still_start`, `render_many`
of 16 poses against 16 `render` calls, and `Dataset` iteration against
`swarmcam dataset --jobs 1`. Prints a table (or JSON with --json); BENCHMARKS.md keeps the
results.

    python python/bench.py --swarmcam target/release/swarmcam [--frames 300]
"""

import argparse
import json
import math
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# This script's folder holds the package's sources, not the built module: import the installed one.
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]
import swarmcam  # noqa: E402

# swarmcam bench's `still_start` case (its `still` before issue 19): the first rover's start
# pose, turning 0.01 rad a frame.
START = (1.308, 0.0, 180.0)


def still_pose(i):
    return (START[0], START[1], START[2] + math.degrees(0.01 * i))


def cli_still(binary, frames):
    out = subprocess.run(
        [binary, "bench", "--case", "still_start", "--json", "--frames", str(frames)],
        capture_output=True, text=True, check=True,
    ).stdout
    case = next(c for c in json.loads(out)["cases"] if c["name"] == "still_start")
    return case["frames_per_s"]


def python_still(r, frames):
    for i in range(10):
        r.render(pose=still_pose(i))
    t = time.perf_counter()
    for i in range(frames):
        r.render(pose=still_pose(i))
    return frames / (time.perf_counter() - t)


def many_vs_single(r, rounds):
    """Views a second of render_many(16 poses) and of 16 render calls collected in a list (each
    way ends holding the 16 frames a caller asked for), alternated round by round so that
    neither gains from going second; medians over the rounds."""
    poses = [still_pose(7 * k) for k in range(16)]
    r.render_many(poses)
    many, single = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        frames = [r.render(pose=p, seed=k) for k, p in enumerate(poses)]
        single.append(16 / (time.perf_counter() - t))
        del frames
        t = time.perf_counter()
        frames = r.render_many(poses)
        many.append(16 / (time.perf_counter() - t))
        del frames
    return statistics.median(many), statistics.median(single)


def datasets(binary, count):
    out = tempfile.mkdtemp(prefix="swarmcam-bench-")
    try:
        t = time.perf_counter()
        subprocess.run([binary, "dataset", "--out", f"{out}/d", "--count", str(count), "--seed", "0",
                        "--jobs", "1", "--quiet"], check=True)
        cli = count / (time.perf_counter() - t)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    ds = swarmcam.Dataset(seed=0, count=count)
    t = time.perf_counter()
    for i in range(len(ds)):
        ds[i]
    return ds, count / (time.perf_counter() - t), cli


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--swarmcam", default="swarmcam", help="the command-line binary")
    ap.add_argument("--frames", type=int, default=300, help="frames of the still cases")
    ap.add_argument("--dataset-frames", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3, help="alternations of the still case")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    r = swarmcam.Renderer()
    # The still case, alternated between the CLI and Python a few times (a shared machine's load
    # comes and goes): medians.
    cli_runs, py_runs = [], []
    for _ in range(a.repeats):
        cli_runs.append(cli_still(a.swarmcam, a.frames))
        py_runs.append(python_still(r, a.frames))
    cli, py = statistics.median(cli_runs), statistics.median(py_runs)
    many, single = many_vs_single(r, max(1, a.frames // 16))
    _, ds_py, ds_cli = datasets(a.swarmcam, a.dataset_frames)
    rows = {
        "adapter": r.adapter,
        "still_cli_frames_per_s": cli,
        "still_python_frames_per_s": py,
        "python_over_cli": py / cli,
        "still_cli_runs": cli_runs,
        "still_python_runs": py_runs,
        "render_many16_views_per_s": many,
        "render16_views_per_s": single,
        "dataset_python_frames_per_s": ds_py,
        "dataset_cli_jobs1_frames_per_s": ds_cli,
    }
    if a.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"adapter: {r.adapter}")
    print(f"still: swarmcam bench {cli:.1f} frames/s, Python render loop {py:.1f} ({100 * py / cli:.0f} %)")
    print(f"16 views: render_many {many:.1f} views/s, 16 render calls {single:.1f}")
    print(f"dataset: Python Dataset {ds_py:.1f} frames/s, swarmcam dataset --jobs 1 {ds_cli:.1f}")


if __name__ == "__main__":
    main()
