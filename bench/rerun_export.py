"""`autograsp export rerun` on the default data: seconds and the .rrd's size (issue 49: under a minute).

Runs the command as a user does (a subprocess of the CLI, Python's start and rerun's import included) on the
pipeline's tables (data/*.parquet, after `dvc repro qa`), every recording, into a temporary file; prints the
recordings, frames and labels written, wall-clock and CPU seconds, and the file's size. With a model file as
argument the detector runs on every frame too (``--model``).

Usage: python bench/rerun_export.py [models/final.pt]
"""

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(model: str | None = None) -> None:
    if not (ROOT / "data/qa.parquet").is_file():
        sys.exit("bench/rerun_export.py: run `dvc repro qa` (or `make demo`) first: it reads data/*.parquet")
    cli = Path(sys.executable).with_name("autograsp")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "labels.rrd"
        cmd = [str(cli), "export", "rerun", "--out", str(out)] + (["--model", model] if model else [])
        t0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
        wall, c1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
        if res.returncode:
            sys.exit(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stdout}{res.stderr}")
        print(res.stdout.strip())
        cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        print(
            f"export rerun{' --model ' + model if model else ''}: {wall:.1f} s wall, {cpu:.1f} s CPU, "
            f"{out.stat().st_size / 1e6:.1f} MB ({out.stat().st_size} bytes)"
        )


if __name__ == "__main__":
    main(*sys.argv[1:2])
