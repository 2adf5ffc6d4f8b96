"""The launcher's children: a peer started nicer than its supervisor runs every thread at that
niceness (the sim, the cameras' clock, keeps its rate when the robots saturate the host)."""

from __future__ import annotations

import os
import sys
import textwrap

from peer.launch import Child, SwarmSpec

from .procs import ROOT, child_env


def test_a_child_started_nicer_runs_every_thread_nicer(tmp_path):
    code = textwrap.dedent("""
        import json, os, signal, sys, threading
        signal.signal(signal.SIGINT, lambda *_: sys.exit(0))  # Child.stop's request
        got = {}
        t = threading.Thread(target=lambda: got.update(
            thread=os.getpriority(os.PRIO_PROCESS, threading.get_native_id())))
        t.start(); t.join()
        print(json.dumps({"event": "start", "main": os.nice(0), **got}), flush=True)
        signal.pause()
    """)
    base = os.nice(0)
    child = Child("nicer", [sys.executable, "-c", code], None, tmp_path, child_env(ROOT), nice=4)
    try:
        ev = child.wait_event("start", 30)
        assert ev is not None, child.stderr_tail()
    finally:
        assert child.stop() == 0, child.stderr_tail()
    assert (ev["main"], ev["thread"]) == (base + 4, base + 4)


def test_the_demo_starts_its_robots_nicer_than_its_sim():
    assert SwarmSpec().peer_nice > 0
