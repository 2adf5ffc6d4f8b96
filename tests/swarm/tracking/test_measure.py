"""Floor placement of person detections: the box's bottom row and the ankles' (swarm.tracking.
measure), on hand-built frames of one robot at the origin looking along +x."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.detector_spec import DETECTOR_KINDS
from swarm.tracking import RobotIdentity
from swarm.tracking.measure import (
    ANKLE_HEIGHT_M,
    PLACEMENTS,
    Placement,
    inverse_range,
    measure_persons,
)
from tests.swarm.tracking.scenes import CAM, RED, Robot, Worker, observe

GEOMETRIC = PLACEMENTS["geometric"]

FWD_M = 6.0  # the worker's true forward distance
BOX_H_PX = CAM.fy_px * 1.75 / FWD_M
BOX_DV_PX = CAM.fy_px * CAM.mount_height_m / FWD_M  # the true box bottom below the horizon
ANKLE_DV_PX = CAM.fy_px * (CAM.mount_height_m - ANKLE_HEIGHT_M) / FWD_M


def frame(box_shift_px: float = 0.0, ankles: tuple[float, float] | None = None,
          conf: tuple[float, float] = (0.9, 0.9)):
    """One worker straight ahead at FWD_M, its box bottom moved down by ``box_shift_px``, with
    ankle keypoints at the given rows below the horizon (None: no keypoints)."""
    robot = Robot("r1", (0.0, 0.0, 0.0))
    obs, _ = observe(robot, [Worker(1, lambda k: (FWD_M, 0.0), RED)], 0,
                     np.random.default_rng(0))
    obs.boxes_px[0] = [CAM.cx_px - 10, CAM.cy_px + BOX_DV_PX - BOX_H_PX,
                       CAM.cx_px + 10, CAM.cy_px + BOX_DV_PX + box_shift_px]
    if ankles is not None:
        kp = np.zeros((17, 3), np.float32)
        kp[:, 2] = 0.9
        kp[15] = [CAM.cx_px - 3, CAM.cy_px + ankles[0], conf[0]]
        kp[16] = [CAM.cx_px + 3, CAM.cy_px + ankles[1], conf[1]]
        obs.keypoints = {int(obs.tracks[0]): kp}
    return obs


def forward_of(obs, placement: Placement = GEOMETRIC) -> float:
    (m,) = measure_persons(obs, placement)
    return float(m.xy[0])


def test_a_box_alone_is_placed_by_its_bottom_row():
    assert forward_of(frame()) == pytest.approx(FWD_M, abs=1e-4)
    assert forward_of(frame(box_shift_px=4.0)) == pytest.approx(
        CAM.fy_px * CAM.mount_height_m / (BOX_DV_PX + 4.0), abs=1e-4)


def test_ankles_that_agree_with_the_box_change_nothing():
    assert forward_of(frame(ankles=(ANKLE_DV_PX, ANKLE_DV_PX))) == pytest.approx(FWD_M, abs=1e-4)


def test_seen_ankles_pull_a_wrong_box_bottom_back_by_their_inverse_variances():
    shift = 4.0  # px: the box bottom too low, the worker placed too near
    got = forward_of(frame(box_shift_px=shift, ankles=(ANKLE_DV_PX, ANKLE_DV_PX)))
    # By hand: each row measures 1/z with a variance of (row std / (f_y * height above))^2.
    h = CAM.mount_height_m
    inv_box, var_box = (BOX_DV_PX + shift) / (CAM.fy_px * h), \
        (GEOMETRIC.box_row_std * BOX_H_PX / (CAM.fy_px * h)) ** 2
    inv_ank, var_ank = 1.0 / FWD_M, \
        (GEOMETRIC.ankle_row_std * BOX_H_PX / (CAM.fy_px * (h - ANKLE_HEIGHT_M))) ** 2 / 2
    want = 1.0 / ((inv_box / var_box + inv_ank / var_ank) / (1 / var_box + 1 / var_ank))
    assert got == pytest.approx(want, rel=1e-5)
    box_alone = forward_of(frame(box_shift_px=shift))
    assert abs(got - FWD_M) < 0.3 * abs(box_alone - FWD_M)


def test_one_seen_ankle_weighs_half_as_much_as_two():
    shift = 4.0
    two = forward_of(frame(box_shift_px=shift, ankles=(ANKLE_DV_PX, ANKLE_DV_PX)))
    one = forward_of(frame(box_shift_px=shift, ankles=(ANKLE_DV_PX, ANKLE_DV_PX),
                           conf=(0.9, GEOMETRIC.ankle_min_conf - 0.1)))
    box_alone = forward_of(frame(box_shift_px=shift))
    assert abs(two - FWD_M) < abs(one - FWD_M) < abs(box_alone - FWD_M)


@pytest.mark.parametrize("ankles, conf", [
    ((30.0, 30.0), (0.18, 0.2)),      # hidden ankles (low confidence) are not used
    ((-5.0, -8.0), (0.9, 0.9)),       # ankles above the horizon are not a floor contact
    ((float("nan"), float("inf")), (0.9, 0.9)),  # rows that are not numbers
])
def test_ankles_that_cannot_be_trusted_leave_the_box_alone(ankles, conf):
    shift = 4.0
    assert forward_of(frame(box_shift_px=shift, ankles=ankles, conf=conf)) == \
        pytest.approx(forward_of(frame(box_shift_px=shift)), abs=1e-6)


def test_inverse_range_without_ankles_is_the_flat_floor_formula():
    assert inverse_range(CAM, 20.0, 50.0, None) == pytest.approx(
        20.0 / (CAM.fy_px * CAM.mount_height_m))


def test_a_placement_without_ankles_uses_the_box_alone_and_the_identity_takes_it():
    obs = frame(box_shift_px=4.0, ankles=(ANKLE_DV_PX, ANKLE_DV_PX))
    box_only = Placement(ankle_row_std=None)
    assert forward_of(obs, box_only) == pytest.approx(forward_of(frame(box_shift_px=4.0)))
    assert forward_of(obs, box_only) != pytest.approx(forward_of(obs))
    for placement in (box_only, GEOMETRIC):
        ident = RobotIdentity("r1", placement=placement)
        (rep,) = ident.process(obs).reports
        assert float(rep.xy[0]) == pytest.approx(forward_of(obs, placement), abs=1e-6)


def test_every_detector_kind_has_a_placement_and_only_the_geometric_trusts_its_ankles():
    assert set(PLACEMENTS) == set(DETECTOR_KINDS)
    assert [k for k, p in PLACEMENTS.items() if p.ankle_row_std is not None] == ["geometric"]


@pytest.mark.parametrize("kwargs, field", [
    ({"box_row_std": 0.0}, "box_row_std"),
    ({"ankle_row_std": -0.01}, "ankle_row_std"),
    ({"ankle_min_conf": 1.5}, "ankle_min_conf"),
])
def test_a_placement_refuses_noise_that_is_not_positive(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Placement(**kwargs)
