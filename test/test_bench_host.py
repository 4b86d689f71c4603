"""The machine figures every benchmark prints: load average and host speed."""

import math

from handgrasp.bench.measure import host_speed
from handgrasp.bench.report import load_line, machine_load


def test_host_speed_is_a_rate():
    speed = host_speed(iterations=200_000)
    assert math.isfinite(speed) and speed > 1.0  # millions of iterations per second


def test_load_line_warns_of_other_processes():
    load = machine_load()
    assert load["cores"] >= 1
    assert "other processes" in load_line({"load_average_1min": 3.0, "cores": 2.0})
    assert "other processes" not in load_line({"load_average_1min": 0.2, "cores": 2.0})
