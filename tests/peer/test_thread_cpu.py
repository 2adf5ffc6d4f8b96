"""The peers' CPU by thread (peer/thread_cpu.py): which thread is which, and the arithmetic
of CPU per robot-frame."""

from __future__ import annotations

import os
import threading
import time

import pytest

from peer.thread_cpu import (
    THREAD_CLASSES,
    per_robot_frame_ms,
    stat_cpu_s,
    thread_class,
    thread_cpu_s,
)


@pytest.mark.parametrize(("tid", "comm", "cls"), [
    (100, "python", "loop"),  # the main thread: tid == pid
    (101, "rx-0", "zenoh_rx"), (102, "rx-1", "zenoh_rx"), (103, "tx-0", "zenoh_tx"),
    (104, "net-0", "zenoh_other"), (105, "acc-0", "zenoh_other"), (106, "app-0", "zenoh_other"),
    (107, "python", "callbacks"), (108, "swarm", "callbacks"),
    (109, "rx-a", "callbacks"), (110, "tx", "callbacks"), (111, "rxtx-0", "callbacks"),
])
def test_threads_are_classed_by_their_name_and_the_main_one_is_the_loop(tid, comm, cls):
    assert thread_class(100, tid, comm) == cls


def _burn(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_this_process_shows_its_main_and_other_threads_cpu():
    before = thread_cpu_s(os.getpid())
    assert before is not None and set(before) == set(THREAD_CLASSES)
    burnt, done = threading.Event(), threading.Event()

    def work() -> None:
        _burn(0.3)
        burnt.set()
        done.wait(10)

    worker = threading.Thread(target=work)  # an unnamed thread, as zenoh-python's are
    worker.start()
    try:
        assert burnt.wait(10)
        _burn(0.3)
        after = thread_cpu_s(os.getpid())
    finally:
        done.set()
        worker.join()
    assert after["loop"] - before["loop"] >= 0.2
    assert after["callbacks"] - before["callbacks"] >= 0.2


def test_a_process_that_is_not_there_gives_none(tmp_path):
    assert thread_cpu_s(12345, proc=tmp_path) is None


def test_cpu_per_robot_frame_sums_the_processes_in_both_samples():
    zero = dict.fromkeys(THREAD_CLASSES, 0.0)
    before = {1: dict(zero), 2: dict(zero), 3: dict(zero)}
    after = {1: {**zero, "loop": 1.0, "zenoh_rx": 0.5}, 2: {**zero, "loop": 1.0},
             4: {**zero, "loop": 9.0}}  # 3 ended, 4 started: neither counts
    per = per_robot_frame_ms(before, after, robot_frames=100)
    assert per == {"loop": 20.0, "callbacks": 0.0, "zenoh_rx": 5.0, "zenoh_tx": 0.0,
                   "zenoh_other": 0.0, "total": 25.0}
    assert per_robot_frame_ms(before, after, robot_frames=0) is None
    assert per_robot_frame_ms({}, after, robot_frames=10) is None


def test_a_stat_file_gives_the_name_and_cpu_even_with_parentheses_in_the_name(tmp_path):
    tick = os.sysconf("SC_CLK_TCK")
    stat = tmp_path / "stat"
    # pid (comm) state ppid ... utime (field 14) stime (field 15) ...
    stat.write_text(f"42 (rx-0 (odd) x) S 1 2 3 4 5 6 7 8 9 10 {3 * tick} {tick} 0 0 20 0\n")
    assert stat_cpu_s(stat) == ("rx-0 (odd) x", 4.0)
    assert stat_cpu_s(tmp_path / "gone") is None
