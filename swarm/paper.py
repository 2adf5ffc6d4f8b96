"""The paper's reported accuracies (percent), to print beside ours. Source: MISSION.md and the
paper's text (/work/shared/seed/, section "Camera Sensor Noise")."""

from __future__ import annotations

# Table 1, per scenario: GNN, ego t, ego [1, n], collective t, collective [1, n], consensus.
SCENARIOS: dict[int, dict[str, float]] = {
    1: {"gnn": 71.21, "ego_t": 84.2, "ego_h": 80.5, "collective_t": 92.80,
        "collective_h": 90.30, "consensus": 90.3},
    2: {"gnn": 73.40, "ego_t": 82.45, "ego_h": 79.82, "collective_t": 91.83,
        "collective_h": 91.02, "consensus": 89.33},
    3: {"gnn": 70.73, "ego_t": 77.7, "ego_h": 73.5, "collective_t": 88.87,
        "collective_h": 88.1, "consensus": 88.5, "cvm": 66.1, "cnn1d": 63.31},
}

# Model comparison on scenario 3 (2 s window at 10 Hz), accuracy at frame t.
BASELINES: list[tuple[str, str, float]] = [
    ("GNN", "gnn", 70.73),
    ("Ego-GRU", "ego_t", 77.7),
    ("Collective-GRU", "collective_t", 88.87),
    ("CVM", "cvm", 66.1),
    ("1D-CNN", "cnn1d", 63.31),
    ("Collective-GRU + Consensus", "consensus", 88.5),
]

# Camera sensor noise (static 3 robots), per level from clean to blur 3 + noise 5 (percent;
# ego_conf as a fraction). The paper's noise std has no stated unit.
NOISE_LEVELS: list[tuple[int, float]] = [(0, 0.0), (3, 0.5), (3, 3.0), (3, 5.0)]
NOISE: dict[str, list[float]] = {
    "failed_detections": [28.0, 51.4, 72.0, 95.33],
    "detection_conf": [94.8, 94.7, 93.9, 86.1],
    "mean_nodes": [8.0, 8.0, 7.8, 7.9],
    "human_detection_rate": [72.0, 71.1, 65.2, 59.0],
    "gnn": [85.0, 62.0, 40.5, 15.7],
    "ego": [87.2, 61.56, 51.1, 20.1],
    "ego_conf": [0.84, 0.85, 0.76, 0.77],
    "consensus": [92.1, 89.2, 88.2, 88.0],
}
