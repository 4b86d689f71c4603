"""``handgrasp eval-grasp`` and ``handgrasp bench control`` from the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def _handgrasp(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "handgrasp", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_an_object_without_mass_stops_with_a_message_and_a_summary(tmp_path) -> None:
    out = tmp_path / "report.json"
    done = _handgrasp("eval-grasp", "--object", "cube:0.07", "--mass", "0", "--plan", "fixture",
                      "--json", str(out), timeout=120)
    assert done.returncode == 1
    assert "mass must be positive" in done.stderr
    report = json.loads(out.read_text())
    assert "mass must be positive" in report["error"]
    assert "No result" in (tmp_path / "report.md").read_text()


@pytest.mark.heavy
def test_lift_report_has_the_issues_figures(tmp_path) -> None:
    out = tmp_path / "lift.json"
    done = _handgrasp("eval-grasp", "--object", "cube:0.07", "--plan", "fixture", "--tests",
                      "lift", "--json", str(out), "--snapshots", str(tmp_path / "png"))
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert report["lift_success"] is True
    assert report["realtime_factor"] > 0 and report["qp_ms"] > 0
    assert 0 < report["lp_min_friction"] < 0.8
    assert (tmp_path / "png" / "cube_0_07.png").stat().st_size > 10_000


@pytest.mark.heavy
def test_bench_control_reports_every_stage(tmp_path) -> None:
    out = tmp_path / "bench.json"
    done = _handgrasp("bench", "control", "--json", str(out))
    figures = json.loads(out.read_text())
    assert set(figures["stage_ms_cpu"]) == {"state", "dynamics", "pd", "contacts", "qp",
                                            "jacobian", "step"}
    assert figures["qp_ms"] > 0 and figures["baseline_pybullet"]["step_ms_cpu"] > 0
    assert done.returncode in (0, 1)  # 1: a speed target missed on this machine, not an error
