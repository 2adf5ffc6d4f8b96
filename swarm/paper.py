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

# Table 2: per-robot breakdown of scenario 3 (3 robots in the paper).
ROBOTS: dict[str, dict[str, float]] = {
    "r1": {"gnn": 69.2, "ego_t": 76.1, "ego_h": 72.3, "collective_t": 86.3,
           "collective_h": 86.1, "consensus": 88.5},
    "r2": {"gnn": 72.90, "ego_t": 79.2, "ego_h": 75.1, "collective_t": 91.8,
           "collective_h": 90.5, "consensus": 88.5},
    "r3": {"gnn": 70.1, "ego_t": 77.8, "ego_h": 73.10, "collective_t": 88.5,
           "collective_h": 87.8, "consensus": 88.5},
    "overall": {"gnn": 70.73, "ego_t": 77.7, "ego_h": 73.5, "collective_t": 88.87,
                "collective_h": 88.1, "consensus": 88.5},
}

# Packet loss on a static 4-robot setup: model -> drop -> (samples, accuracy %).
LOSS: dict[str, dict[float, tuple[int, float | None]]] = {
    "gnn": {0.0: (164, 84.2), 0.3: (164, 84.1)},
    "ego": {0.0: (155, 86.5), 0.3: (155, 86.45)},
    "collective-2": {0.0: (0, None), 0.3: (55, 90.3)},
    "collective-3": {0.0: (39, 91.1), 0.3: (47, 94.1)},
    "collective-4": {0.0: (97, 96.2), 0.3: (13, 93.1)},
    "consensus": {0.0: (97, 96.2), 0.3: (13, 93.1)},
}

# Several humans (the paper trained on the yellow worker only): robot -> model -> per human.
HUMANS: dict[str, dict[str, tuple[float, float, float]]] = {
    "r1": {"gnn": (70.22, 65.6, 63.33), "ego": (73.21, 68.8, 64.3),
           "collective": (73.12, 68.7, 64.1), "consensus": (78.4, 70.3, 69.6)},
    "r2": {"gnn": (74.6, 66.12, 66.4), "ego": (79.1, 60.2, 68.1),
           "collective": (84.4, 73.4, 71.9), "consensus": (79.5, 72.1, 69.9)},
    "r3": {"gnn": (72.45, 70.4, 62.1), "ego": (78.9, 71.4, 63.9),
           "collective": (82.7, 77.3, 68.23), "consensus": (79.1, 72.3, 68.1)},
    "r4": {"gnn": (70.7, 66.1, 71.1), "ego": (74.07, 66.4, 74.2),
           "collective": (74.23, 69.2, 74.0), "consensus": (79.8, 71.0, 69.1)},
}

# Spearman's rho against accuracy (the paper: p < .04 for both).
CORRELATION: dict[str, float] = {"visibility": 0.53, "confidence": 0.71}
