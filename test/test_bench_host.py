"""The machine figures every benchmark prints: load average and host speed."""

import math
from types import SimpleNamespace

from handgrasp.bench import measure, report
from handgrasp.bench.measure import host_speed
from handgrasp.bench.report import load_line, machine_load


def test_host_speed_is_iterations_per_second_of_the_loop(monkeypatch):
    speed = host_speed(iterations=200_000)  # on this machine: any finite rate
    assert math.isfinite(speed) and speed > 0
    clock = iter([10.0, 10.5])  # the timed loop takes 0.5 s on this clock
    monkeypatch.setattr(measure, "time", SimpleNamespace(perf_counter=lambda: next(clock)))
    assert host_speed(iterations=200_000) == 0.4  # millions of iterations per second


def test_machine_load_reports_the_load_average_and_cores(monkeypatch):
    monkeypatch.setattr(report.os, "getloadavg", lambda: (1.25, 0.5, 0.25))
    monkeypatch.setattr(report.os, "cpu_count", lambda: 6)
    assert machine_load() == {"load_average_1min": 1.25, "cores": 6.0}
    monkeypatch.setattr(report.os, "cpu_count", lambda: None)  # unknown: counted as one
    assert machine_load()["cores"] == 1.0


def test_load_line_warns_of_other_processes():
    assert "other processes" in load_line({"load_average_1min": 3.0, "cores": 2.0})
    assert "other processes" not in load_line({"load_average_1min": 0.2, "cores": 2.0})
