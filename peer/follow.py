"""Which own frames to believe: the robot follows one frame source.

A robot's frames arrive on ``swarm/<fleet>/sim/<robot>/frame`` from its camera and detector
(the sim bridge, or a user's own node). Anyone on the network can publish there; a forged
frame with index 0 must not make the robot wipe its history as a "new episode", nor a huge
index make every real frame look stale. So the robot follows one source:

* A source is the Zenoh id in the sample's source info, when the publisher sets one (the sim
  bridge does: docs/wire.md); else the stream is anonymous.
* Frames from the followed source are believed: the index going forward is the next frame,
  going back to 0 (or more than ``stale_frames`` back) is an episode restart.
* A frame from another source is ignored: counted ``frame_jump`` when its index jumps back
  or more than ``future_frames`` forward, else ``source``.
* An anonymous stream (no source info) cannot be told from a forger by identity: a jump is
  believed only once ``confirm`` consecutive frames continue it (a real restart goes on, a
  forged frame stands alone); until then each is counted ``frame_jump``.
* When the followed source has been quiet for ``idle_s``, the next frame's source is
  followed (a restarted sim has a new Zenoh id).

The source id is a hint, not authentication: fleet certificates are what keep strangers out.
"""

from __future__ import annotations

from dataclasses import dataclass

TAKE = "take"  # the next frame of the followed stream
RESTART = "restart"  # a believed episode restart (index went back)
REPLAY = "replay"  # the newest frame again
STALE = "stale"  # a little behind the newest one
JUMP = "frame_jump"  # an index jump not believed
SOURCE = "source"  # from another source, no jump


@dataclass
class FrameFollower:
    stale_frames: int = 20
    future_frames: int = 50
    confirm: int = 3
    idle_s: float = 1.0
    source: str | None = None  # followed source id; None: anonymous (or nothing followed yet)
    last: int | None = None  # newest frame index taken
    t_last: float | None = None  # when a frame of the followed source last came (monotonic)
    _cand: tuple[int, int] | None = None  # anonymous jump being confirmed: (index, count)

    def judge(self, frame: int, source: str | None, now: float) -> str:
        """The verdict on own frame ``frame`` from ``source``; TAKE and RESTART move on."""
        if self.last is None or self.t_last is None or now - self.t_last > self.idle_s:
            restart = self.last is not None and frame <= self.last
            return self._follow(frame, source, now, RESTART if restart else TAKE)
        jump = frame < self.last or frame > self.last + self.future_frames
        if source != self.source:
            return JUMP if jump else SOURCE
        if frame == self.last:
            self.t_last = now
            return REPLAY
        back = frame < self.last
        cand = self._cand
        going_on = source is None and cand is not None and frame == cand[0] + 1
        restart = back and (frame == 0 or frame < self.last - self.stale_frames or going_on)
        if back and not restart:
            return STALE
        if source is not None or not jump:
            return self._follow(frame, source, now, RESTART if back else TAKE)
        # Anonymous jump: believed once the new sequence goes on.
        count = cand[1] + 1 if going_on and cand is not None else 1
        if count >= self.confirm:
            return self._follow(frame, source, now, RESTART if back else TAKE)
        self._cand = (frame, count)
        return JUMP

    def _follow(self, frame: int, source: str | None, now: float, verdict: str) -> str:
        self.source = source
        self.last = frame
        self.t_last = now
        self._cand = None
        return verdict
