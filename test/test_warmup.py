"""handgrasp warmup: runs every node's kernels once (what `make demo` does before the graph)."""

from __future__ import annotations

import subprocess
import sys

from handgrasp.warmup import STAGES


def test_warmup_runs_every_stage() -> None:
    done = subprocess.run([sys.executable, "-m", "handgrasp", "warmup"], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    ready = [line for line in done.stdout.splitlines() if line.endswith(" s)")]
    assert [line.split(": ", 1)[1].rsplit(" ready", 1)[0] for line in ready] == list(STAGES)
