"""The sim's wait for the robots' frame subscriptions before frame 0 (Zenoh matching status)."""

from __future__ import annotations

import threading
from types import SimpleNamespace

from sim_bridge.bridge import wait_for_routes


class Pub:
    """A publisher whose subscriber shows up after ``after`` looks at its status."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.looks = 0

    @property
    def matching_status(self) -> SimpleNamespace:
        self.looks += 1
        return SimpleNamespace(matching=self.looks > self.after)


def test_waits_until_every_robot_has_a_route():
    pubs = [Pub(0), Pub(3)]
    assert wait_for_routes(pubs, 5.0, threading.Event())
    assert pubs[1].looks == 4  # asked again until its subscriber came, not once


def test_gives_up_after_its_bound_and_on_stop():
    assert not wait_for_routes([Pub(10**9)], 0.05, threading.Event())
    stop = threading.Event()
    stop.set()
    assert not wait_for_routes([Pub(10**9)], 60.0, stop)  # at once, not after 60 s


def test_objects_without_a_status_count_as_routed():
    assert wait_for_routes([object()], 0.0, threading.Event())
