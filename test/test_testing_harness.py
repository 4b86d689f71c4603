"""The launch_testing-style harness: a graph file as processes, probed from the test."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.dds


def test_graph_runs_until_ready_then_delivers_and_exits_cleanly(launch_graph, probe) -> None:
    probe.subscribe("/greetings", "std_msgs/msg/String")
    graph = launch_graph("talker_listener", topic="/greetings", rate=20)
    probe.wait_for_publishers("/greetings", timeout=15)  # ReadyToTest
    messages = probe.wait_for_messages("/greetings", 5, timeout=10)
    assert all(m.data.startswith("hello: ") for m in messages)
    counts = [int(m.data.removeprefix("hello: ")) for m in messages]
    assert counts == list(range(counts[0], counts[0] + len(counts)))  # reliable: none lost
    probe.spin_until(lambda: any("I heard" in ln for ln in graph.output_lines("listener")), 10,
                     "the listener to hear the talker")
    assert graph.stop(timeout=15) == 0
    assert graph.returncodes == {"talker": [0], "listener": [0]}
