"""IDF1, MOTA and id switches with py-motmetrics, over episodes of (frame, truth, names)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# One episode's MOT events: (frame id, true ids, hypothesis ids), one name per truth.
MotEvents = list[tuple[int, list[int], list[int]]]


def mot_metrics(episodes: Sequence[MotEvents]) -> dict[str, float]:
    """IDF1, MOTA and id switches of the episodes' events (py-motmetrics)."""
    import motmetrics as mm

    acc = mm.MOTAccumulator(auto_id=False)
    offset = 0
    for ep, events in enumerate(episodes):
        last = 0
        for fid, gt, hyp in events:
            # Pairs: a hypothesis names exactly the detection it was given.
            d = np.full((len(gt), len(hyp)), np.nan)
            for j in range(len(gt)):
                d[j, j] = 0.0
            # Ids are unique per episode: offset them so episodes never share an id.
            acc.update([(ep << 32) + g for g in gt], [(ep << 32) + h for h in hyp], d,
                       frameid=offset + fid)
            last = max(last, fid)
        offset += last + 1 + 10_000
    m = mm.metrics.create().compute(acc, metrics=["idf1", "mota", "num_switches"], name="all")
    row = m.to_dict("records")[0]
    return {"idf1": float(row["idf1"]), "mota": float(row["mota"]),
            "id_switches": int(row["num_switches"])}
