"""Numbers and names fixed by the wire contract (docs/wire.md)."""

from __future__ import annotations

# 2: identity and exact pose left the frame (kp by detection row, seen carries track reports,
#    truth carries views); decision carries `frame_ts`, the source timestamp (docs/wire.md).
SCHEMA_VERSION = 2

EMBEDDING_DIM = 128
NUM_ACTIONS = 4
NUM_KEYPOINTS = 17
KEYPOINT_DIMS = 3  # x_px, y_px, conf
POSE_DIMS = 3  # x_m, y_m, yaw_rad
CAMERA_DIMS = 8  # fx, fy, cx, cy, width_px, height_px, mount_height_m, range_m
BOX_DIMS = 4  # x1, y1, x2, y2 (px)
COLOR_DIMS = 3  # r, g, b in [0, 1]
POS_DIMS = 2  # x_m, y_m
VEL_DIMS = 2  # vx_mps, vy_mps
APP_DIMS = 3  # appearance descriptor: mean r, g, b of the box in [0, 1]

MAX_PAYLOAD_BYTES = 64 * 1024
MAX_DETECTIONS = 256
MAX_KEYPOINT_SETS = 16
MAX_CLASS_ID = 255
PERSON_CLASS = 0  # detector class id of a person
MAX_TRUTH_HUMANS = 64
MAX_FUTURE = 50
MAX_ROBOTS = 256  # bound on voters and on n in "collective-<n>"
MAX_HUMAN_ID = 2**31 - 1
MAX_FRAME = 2**63 - 1
NO_TRACK = -1  # `track` of an object, or of a person the camera gives no track id

# Robot ids and fleet names: one key-expression chunk, no wildcards, no slashes.
ID_PATTERN = r"[A-Za-z0-9_-]{1,32}"
TRUTH_ROBOT = "sim"
DEFAULT_FLEET = "default"

# Tolerance on sum(probs) == 1 of a vote (float32 softmax output).
PROBS_SUM_TOLERANCE = 1e-3
