"""The identity and localisation options shared by ``swarm sim``, ``swarm demo`` and
``swarm dataset`` (docs/world.md, "Identity and pose").

``--ids anonymous|oracle``: person detections carry frame-local ids (the default) or the
simulator's true worker id; ``--pose-noise M,DEG``: stationary std of the drifting error of the
pose each robot reports (metres per axis, degrees of yaw; ``0,0`` or ``0``: exact);
``--same-clothes``: every worker wears the same colour.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

IDS = ("anonymous", "oracle")
DEFAULT_POSE_NOISE = (0.10, 2.0)


def parse_pose_noise(text: str) -> tuple[float, float]:
    """``"M,DEG"`` (or a lone ``"0"``) -> (metres, degrees), both finite and >= 0."""
    parts = [p.strip() for p in str(text).split(",")]
    if parts == ["0"]:
        return (0.0, 0.0)
    try:
        if len(parts) != 2:
            raise ValueError
        m, deg = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected M,DEG (metres and degrees, e.g. 0.10,2), got {text!r}") from None
    if not (math.isfinite(m) and math.isfinite(deg)) or m < 0 or deg < 0:
        raise argparse.ArgumentTypeError(
            f"pose noise must be finite and >= 0, got {text!r}")
    return (m, deg)


@dataclass(frozen=True)
class WorldOptions:
    ids: str = "anonymous"
    pose_noise_m: float = DEFAULT_POSE_NOISE[0]
    pose_noise_deg: float = DEFAULT_POSE_NOISE[1]
    same_clothes: bool = False

    def kwargs(self) -> dict[str, object]:
        """As BridgeConfig / EpisodeSpec keyword arguments."""
        return {"ids": self.ids, "pose_noise_m": self.pose_noise_m,
                "pose_noise_deg": self.pose_noise_deg, "same_clothes": self.same_clothes}

    def argv(self) -> list[str]:
        """The same options as command-line arguments (to pass on to a child process)."""
        out = ["--ids", self.ids, "--pose-noise", f"{self.pose_noise_m:g},{self.pose_noise_deg:g}"]
        return out + (["--same-clothes"] if self.same_clothes else [])


def add_world_args(p: argparse.ArgumentParser, default_ids: str = "anonymous",
                   ids_help: str = "") -> None:
    p.add_argument("--ids", choices=IDS, default=default_ids,
                   help="anonymous: person detections carry frame-local ids only; oracle: the "
                        f"simulator's true worker id (default {default_ids}){ids_help}")
    p.add_argument("--pose-noise", type=parse_pose_noise, default=DEFAULT_POSE_NOISE,
                   metavar="M,DEG",
                   help="std of the drifting error of each robot's reported pose: metres per "
                        "axis, degrees of yaw (default 0.10,2; 0 = exact pose)")
    p.add_argument("--same-clothes", action="store_true",
                   help="every worker wears the same clothing colour")


def world_options(args: argparse.Namespace) -> WorldOptions:
    m, deg = args.pose_noise
    return WorldOptions(ids=args.ids, pose_noise_m=m, pose_noise_deg=deg,
                        same_clothes=bool(args.same_clothes))
