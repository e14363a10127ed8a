"""Benchmark: `flexarm reproduce --quick` as whole processes, with and without its video
(median of 3 runs each, alternating).

    flexarm bench reproduce [--json] [--readme]
"""

import statistics
import subprocess
import sys
import tempfile
import time

from flexarm_mj.bench._common import report, update_readme


def main():
    times = {"video": [], "no-video": []}
    for _ in range(3):
        for kind in times:
            out = tempfile.mkdtemp()
            cmd = [sys.executable, "-m", "flexarm_mj.apps.cli", "reproduce", "--quick", "--quiet", "--out", out]
            t0 = time.perf_counter()
            subprocess.run(cmd + (["--no-video"] if kind == "no-video" else []), check=True, capture_output=True)
            times[kind].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    report("flexarm reproduce --quick, whole process (median of 3)", [
        ("with its video", med["video"], "s"), ("--no-video", med["no-video"], "s")],
        [("video / no video", med["video"] / med["no-video"])], readme=False)
    update_readme("reproduce", f"on this machine {med['video']:.0f} s with its video and {med['no-video']:.0f} s "
                               "with `--no-video` (medians of 3, `flexarm bench reproduce`).")


if __name__ == "__main__":
    main()
