"""``swarm eval association``: who is who, measured against the simulator's truth.

Every robot runs what a peer runs, in process and without loss: its tracker and fleet ids
(:class:`swarm.tracking.RobotIdentity`) on the anonymous frames of a world with pose noise,
the other robots' track reports of the previous frame, its perception
(:class:`swarm.runtime.RobotPerception`) keyed by the fleet ids, and the consensus of every
robot's vote on each id. ``fleet_ids`` in each row says which naming ran (``--naming``).
The truth (which worker each detection is) is read only to score:

- ``idf1``, ``mota``, ``id_switches``: py-motmetrics over every robot-frame. Ground truth: the
  workers a robot detects in a frame; hypotheses: the fleet ids it gives those detections; a
  hypothesis matches the worker whose detection it names (distance 0, no other pair). All
  robots share one accumulator, so an id is judged fleet-wide: a worker called 5 by one robot
  and 9 by another costs IDF1.
- ``agreement``: share of (frame, worker) pairs seen by at least two robots in which every
  robot that sees the worker uses the same fleet id.
- ``consensus``: share of (robot, frame, worker) with the robot seeing the worker in which the
  consensus of the votes under the robot's id for it names the worker's true station.
- ``consensus_oracle``: the same episodes with the simulator's ids and exact poses
  (``ids="oracle"``, no pose noise): what perfect association would give.
- ``naming``: where the names go wrong (:mod:`sim_bridge.association_errors`): the IDF1 the
  trackers allow (``idf1_tracks``) and the share of detections named by a second id of their
  worker or by another worker's id, disputed or fleet-wide.
- ``position_ceiling``: what position alone allows in the same episodes
  (:mod:`sim_bridge.identity_ceiling`): the IDF1 of an ideal tracker that knows every
  worker's exact position and names workers who stood together by a coin flip when they
  part, per resolution in metres ({"0.2": ..., "0.3": ..., "0.5": ...}).
"""

from __future__ import annotations

import logging
import os
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from typing import Any

import numpy as np

from sim_bridge.association_errors import Event, naming_report
from sim_bridge.episodes import EpisodeSpec
from sim_bridge.humans import DT_S
from sim_bridge.identity_ceiling import position_ceiling
from sim_bridge.mot_score import MotEvents, mot_metrics
from swarm.bundle import ModelBank
from swarm.consensus import SimpleVote, consensus
from swarm.detector_spec import detector_kind
from swarm.runtime import RobotPerception
from swarm.seeds import association_seeds
from swarm.tracking import RobotIdentity
from swarm.tracking.measure import PLACEMENTS
from swarm.tracking.naming import NAMINGS

log = logging.getLogger(__name__)

FRAME_MS = DT_S * 1000.0  # the world's frame period
MAX_REPORT_DELAY_MS = 10_000.0

# Resolutions (m) of the position-only bound in each row: about what one camera's floor
# placement gives (0.5), what fusing the robots' views might (0.3), perfect fusion (0.2).
CEILING_RESOLUTIONS_M = (0.2, 0.3, 0.5)


@dataclass(frozen=True)
class AssociationEvalConfig:
    scenarios: tuple[int, ...] = (3,)
    episodes: int = 10
    humans: int = 3
    robots: int = 4
    seconds: float = 60.0
    seed: int = 1000
    same_clothes: bool = False
    # Localisation error of the association run (m, degrees); the oracle run has none.
    pose_noise_m: float = 0.10
    pose_noise_deg: float = 2.0
    # The others' track reports reach each robot this late, in whole frames of 100 ms (a
    # loaded host, a slow link; docs/association.md, "Late reports"); 0: by the next frame.
    report_delay_ms: float = 0.0
    workers: int = 1
    # How the robots name workers fleet-wide (swarm.tracking.naming.NAMINGS): the replica
    # fleet tracker, or the naming rules (ablation).
    naming: str = "replica"

    def __post_init__(self) -> None:
        if self.naming not in NAMINGS:
            raise ValueError(f"naming must be one of {NAMINGS}, got {self.naming!r}")
        if self.episodes < 1 or self.humans < 1 or self.robots < 1 or self.seconds <= 0:
            raise ValueError("episodes, humans, robots and seconds must be positive")
        if self.pose_noise_m < 0 or self.pose_noise_deg < 0 or self.workers < 1:
            raise ValueError("pose noise must be >= 0 and workers >= 1")
        if not 0 <= self.report_delay_ms <= MAX_REPORT_DELAY_MS:
            raise ValueError(f"report delay must be within 0..{MAX_REPORT_DELAY_MS:g} ms, got "
                             f"{self.report_delay_ms:g}")

    @property
    def report_delay_frames(self) -> int:
        return round(self.report_delay_ms / FRAME_MS)

    def spec(self, scenario: int, oracle: bool) -> EpisodeSpec:
        return EpisodeSpec(scenario=scenario, robots=self.robots, humans=self.humans,
                           seconds=self.seconds, ids="oracle" if oracle else "anonymous",
                           pose_noise_m=0.0 if oracle else self.pose_noise_m,
                           pose_noise_deg=0.0 if oracle else self.pose_noise_deg,
                           same_clothes=self.same_clothes)


@dataclass
class EpisodeScore:
    """Counts of one episode run; ``mot`` rows are (frame id, true ids, hyp ids, pairs)."""

    agree: int = 0
    agree_total: int = 0
    cons_hits: int = 0
    cons_total: int = 0
    mot: MotEvents = field(default_factory=list)
    minted: int = 0
    merged: int = 0
    # Every named detection, for sim_bridge.association_errors (identify runs only).
    events: list[Event] = field(default_factory=list)
    # The workers' true floor positions (frames, workers, 2), for the position-only bound
    # (identify runs only).
    paths: np.ndarray | None = None


def run_episode(bank: ModelBank, spec: EpisodeSpec, seed: int, identify: bool,
                report_delay_frames: int = 0, naming: str = "replica") -> EpisodeScore:
    """One episode, every robot in process; ``identify``: tracker + fleet ids (by
    ``naming``), else the frames' own ids (oracle). Frame k's track reports reach the others
    before their frame k + 1 + ``report_delay_frames``."""
    world = spec.world()
    wf = world.reset(seed=seed)
    robots = list(world.robot_ids)
    R = len(robots)
    place = PLACEMENTS[detector_kind(spec.detector)]
    ident = {r: RobotIdentity(r, naming=naming, placement=place) for r in robots} \
        if identify else {}
    perc = {r: RobotPerception(bank, r) for r in robots}
    c = bank.config
    score = EpisodeScore()
    n_frames = round(spec.seconds * 10.0)
    in_flight: deque[tuple[list[Any], dict[str, int]]] = deque()
    paths = []
    for k in range(n_frames):
        if k > 0:
            wf = world.step()
        if identify:
            paths.append([h.xy for h in wf.humans])
        labels = {int(h.id): int(h.label) for h in wf.humans}
        obs_by: dict[str, Any] = {}
        truth_of: dict[str, dict[int, int]] = {}  # robot -> fleet id -> true worker
        reports = []
        for i, (r, obs) in enumerate(zip(robots, wf.observations, strict=True)):
            det_truth = wf.det_truth[i]
            if identify:
                idf = ident[r].process(obs)
                perc[r].rename(idf.renames)
                reports.extend(idf.reports)
                obs_by[r] = idf.obs
                truth_of[r] = {h: int(det_truth[row]) for h, row in idf.rows.items()}
                track_of = {t.row: t.id for t in ident[r].tracker.tracks if t.row >= 0}
                score.events.extend((k, i, truth_of[r][h], h, track_of[row])
                                    for h, row in idf.rows.items() if truth_of[r][h] >= 0)
            else:
                obs_by[r] = obs
                rows = np.flatnonzero(obs.classes == 0)
                truth_of[r] = {int(obs.tracks[j]): int(det_truth[j]) for j in rows}
        if identify:
            # No loss: every report reaches every robot, for its next frame or that much later.
            in_flight.append((reports, {r: k for r in robots}))
            if len(in_flight) > report_delay_frames:
                arrived, heard = in_flight.popleft()
                for r in robots:
                    ident[r].receive(arrived, heard)
        embs: dict[int, dict[str, np.ndarray]] = {}
        for r in robots:
            for h, hf in perc[r].embed(obs_by[r]).items():
                embs.setdefault(h, {})[r] = hf.embedding
        votes: dict[int, dict[str, SimpleVote]] = {}
        for h in sorted(embs):
            for r in robots:
                v = perc[r].decide(h, k, {j: e for j, e in embs[h].items() if j != r})
                if v is not None:
                    votes.setdefault(h, {})[r] = SimpleVote(v.pred, v.conf, v.vis)
        for r in robots:
            for h, w in truth_of[r].items():
                if h not in votes or w not in labels:
                    continue
                score.cons_total += 1
                pred = consensus(list(votes[h].values()), c.w_v, c.w_c).pred
                score.cons_hits += int(pred == labels[w])
        # Agreement and the MOT events, fleet-wide.
        names: dict[int, set[int]] = {}
        for r in robots:
            for h, w in truth_of[r].items():
                if w >= 0:
                    names.setdefault(w, set()).add(h)
        seen_by = {w: sum(w in truth_of[r].values() for r in robots) for w in names}
        for w, hs in names.items():
            if seen_by[w] >= 2:
                score.agree_total += 1
                score.agree += int(len(hs) == 1)
        for i, r in enumerate(robots):
            pairs = [(w, h) for h, w in truth_of[r].items() if w >= 0]
            score.mot.append((k * R + i, [w for w, _ in pairs], [h for _, h in pairs]))
    if identify:
        score.paths = np.asarray(paths, dtype=np.float64)
        score.minted = sum(ident[r].fleet.minted for r in robots)
        score.merged = sum(ident[r].fleet.merged for r in robots)
    return score


def _job(args: tuple[ModelBank, EpisodeSpec, int, bool, int, str]) -> EpisodeScore:
    return run_episode(*args)


def evaluate_association(bank: ModelBank, cfg: AssociationEvalConfig) -> list[dict[str, Any]]:
    """One row per scenario (see the module docstring)."""
    rows = []
    for sc in cfg.scenarios:
        seeds = association_seeds(cfg.seed, sc, cfg.episodes)
        delay = cfg.report_delay_frames
        jobs = [(bank, cfg.spec(sc, oracle=False), s, True, delay, cfg.naming)
                for s in seeds] + \
               [(bank, cfg.spec(sc, oracle=True), s, False, 0, cfg.naming) for s in seeds]
        if cfg.workers > 1:
            with ProcessPoolExecutor(min(cfg.workers, os.cpu_count() or 1),
                                     mp_context=get_context("spawn")) as ex:
                results = list(ex.map(_job, jobs))
        else:
            results = [_job(j) for j in jobs]
        assoc, oracle = results[:len(seeds)], results[len(seeds):]
        row: dict[str, Any] = {"scenario": sc, "episodes": cfg.episodes, "humans": cfg.humans,
                               "robots": cfg.robots, "same_clothes": cfg.same_clothes,
                               "fleet_ids": cfg.naming}
        row.update(mot_metrics([s.mot for s in assoc]))
        row["agreement"] = _ratio(sum(s.agree for s in assoc), sum(s.agree_total for s in assoc))
        row["consensus"] = _ratio(sum(s.cons_hits for s in assoc),
                                  sum(s.cons_total for s in assoc))
        row["consensus_oracle"] = _ratio(sum(s.cons_hits for s in oracle),
                                         sum(s.cons_total for s in oracle))
        row["ids_minted"] = sum(s.minted for s in assoc)
        row["ids_merged"] = sum(s.merged for s in assoc)
        # Where the names go wrong (docs/association.md, "Where the names are lost").
        row["naming"] = naming_report([s.events for s in assoc], cfg.robots)
        # What position alone allows in these episodes (docs/association.md, "What position
        # can carry"): the ideal tracker's IDF1 per resolution.
        row["position_ceiling"] = position_ceiling([s.paths for s in assoc],
                                                   CEILING_RESOLUTIONS_M, seed=cfg.seed)
        row["config"] = asdict(cfg)
        rows.append(row)
    return rows


def _ratio(a: int, b: int) -> float:
    return a / b if b else float("nan")
