"""The camera options shared by ``swarm sim``, ``swarm demo`` and ``swarm eval`` (docs/camera.md).

``--detector geometric|pixels|onnx:MODEL.onnx[,CLASSES.json]`` picks what turns the world into
detections (docs/detectors.md); ``--blur K``, ``--noise S`` damage the rendered images (image
detectors only) and ``--degrade-robots r1 ...``
limits the damage to those robots' cameras (default: every robot).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from swarm.detector_spec import SPEC_HELP, parse_detector


@dataclass(frozen=True)
class CameraOptions:
    detector: str = "geometric"
    blur_kernel_px: int = 0
    noise_std_8bit: float = 0.0
    degrade_robots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        spec = parse_detector(self.detector)
        damaged = bool(self.blur_kernel_px or self.noise_std_8bit)
        if not spec.needs_images and (damaged or self.degrade_robots):
            raise ValueError("--blur, --noise and --degrade-robots damage camera images: "
                             "use --detector pixels or onnx:...")
        # Same checks as the damage itself (odd kernel, noise within 0..255).
        from sim_bridge.degrade import DegradeConfig

        DegradeConfig(blur_kernel_px=self.blur_kernel_px, noise_std_8bit=self.noise_std_8bit)

    def argv(self) -> list[str]:
        """The same options as command-line arguments (to pass on to a child process)."""
        out = ["--detector", self.detector]
        if self.blur_kernel_px:
            out += ["--blur", str(self.blur_kernel_px)]
        if self.noise_std_8bit:
            out += ["--noise", f"{self.noise_std_8bit:g}"]
        if self.degrade_robots:
            out += ["--degrade-robots", *self.degrade_robots]
        return out


def add_camera_args(p: argparse.ArgumentParser, degrade: bool = True) -> None:
    p.add_argument("--detector", default="geometric", metavar="DETECTOR",
                   help=f"{SPEC_HELP}. geometric: detections from the world (default); pixels: "
                        "rendered camera images, detection from the image alone "
                        "(docs/camera.md); onnx: your YOLO export on those images")
    if not degrade:
        return
    p.add_argument("--blur", type=int, default=0, metavar="K",
                   help="with an image detector: Gaussian blur kernel, odd px (0 = none)")
    p.add_argument("--noise", type=float, default=0.0, metavar="S",
                   help="with an image detector: white noise std, 8-bit intensity units")
    p.add_argument("--degrade-robots", nargs="+", default=[], metavar="ROBOT",
                   help="damage only these robots' cameras (default: every robot)")


def camera_options(args: argparse.Namespace) -> CameraOptions:
    """The validated options of a parsed namespace (ValueError with the reason). An ONNX model
    is opened and checked here once, so that a bad export or class map stops the command
    before it starts any process (``swarm demo``) or session."""
    cam = CameraOptions(detector=args.detector, blur_kernel_px=getattr(args, "blur", 0),
                        noise_std_8bit=getattr(args, "noise", 0.0),
                        degrade_robots=tuple(getattr(args, "degrade_robots", []) or ()))
    spec = parse_detector(cam.detector)
    if spec.kind == "onnx":
        from sim_bridge.yolo.detector import OnnxDetector

        OnnxDetector.from_spec(spec)
    return cam
