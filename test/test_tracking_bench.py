"""The tracker benchmark runs and reports the Table II.1 components and fps."""

from __future__ import annotations

from hand_tracking.tracking.bench import format_table, run_tracker_benchmark


def test_benchmark_reports_every_component():
    result = run_tracker_benchmark(frames=3, candidates=2, iterations=2)
    assert set(result["per_iteration_ms"]) == {"render", "correspondences_jacobian", "solve", "total"}
    assert set(result["fps"]) == {"1x2", "2x2"} and all(v > 0 for v in result["fps"].values())
    assert result["per_frame_ms"]["2x2"]["preprocess"] > 0
    assert result["baseline"]["kdtree_ms"] > 0 and result["baseline"]["window_search_ms"] > 0
    assert result["tracker"]["fps"] > 0 and result["tracker"]["tracked"] == 1.0
    table = format_table(result)
    assert "correspondences_jacobian" in table and "fps 2x2" in table
    assert "HandTracker.track end to end" in table
