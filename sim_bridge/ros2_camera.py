"""``swarm sim --ros2``: every simulated robot as a ROS 2 camera-and-detector robot on
rmw_zenoh (docs/ros2.md). Per robot, a node ``swarm_sim_camera`` in namespace ``/<robot>``
publishes, stamped with the frame's sensor time:

  camera/camera_info   sensor_msgs/CameraInfo     the camera the detections are in
  pose                 geometry_msgs/PoseStamped  what the robot believes (with its
                                                  localisation error), in the map frame
  detections           vision_msgs/Detection2DArray  the world's detections of the frame
  camera/image_raw     sensor_msgs/Image (bgr8)   the camera image, when the world renders
                                                  one of the detections' size (--detector
                                                  pixels)

in that order, each with rmw_zenoh's attachment (sequence number = frame index + 1). The
publishers block rather than drop when the transmission queue is full (a 320 x 240 image is
230 kB): the simulated camera loses nothing on its own, the loss under study is the peers'.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ros2link.messages import camera_info_msg, detections_msg, image_msg, pose_msg
from ros2link.node import Ros2Node
from ros2link.types import CAMERA_INFO, DETECTION2D_ARRAY, IMAGE, POSE_STAMPED

NODE_NAME = "swarm_sim_camera"


class Ros2Cameras:
    def __init__(self, session: Any, robots: list[str], domain: int = 0) -> None:
        self.nodes: dict[str, Ros2Node] = {}
        self.pubs: dict[str, dict[str, Any]] = {}
        for r in robots:
            node = Ros2Node(session, domain, f"/{r}", NODE_NAME)
            self.nodes[r] = node
            self.pubs[r] = {
                CAMERA_INFO: node.publisher("camera/camera_info", CAMERA_INFO, block=True),
                POSE_STAMPED: node.publisher("pose", POSE_STAMPED, block=True),
                DETECTION2D_ARRAY: node.publisher("detections", DETECTION2D_ARRAY, block=True),
                IMAGE: node.publisher("camera/image_raw", IMAGE, block=True),
            }

    def publish(self, obs: Any, k: int) -> None:
        """One robot's observation ``obs`` (a FrameObservation) of frame ``k``."""
        pubs, t, cam = self.pubs[obs.robot], float(obs.t_s), obs.camera
        optical = f"{obs.robot}/camera"
        pubs[CAMERA_INFO].put(camera_info_msg(t, optical, cam.fx_px, cam.fy_px, cam.cx_px,
                                              cam.cy_px, cam.width_px, cam.height_px), k + 1)
        x, y, yaw = (float(v) for v in np.asarray(obs.pose, dtype=np.float64)[:3])
        pubs[POSE_STAMPED].put(pose_msg(t, x, y, yaw), k + 1)
        pubs[DETECTION2D_ARRAY].put(detections_msg(
            t, optical, obs.classes, np.asarray(obs.boxes_px).reshape(-1, 4), obs.confs,
            obs.tracks), k + 1)
        img = getattr(obs, "image", None)
        if img is not None and img.shape[:2] == (cam.height_px, cam.width_px):
            pubs[IMAGE].put(image_msg(t, optical, img, "bgr8"), k + 1)

    def close(self) -> None:
        for node in self.nodes.values():
            node.close()
