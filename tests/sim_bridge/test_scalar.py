import numpy as np

from sim_bridge import scalar


def test_clip_is_numpys_clip_of_one_number():
    rng = np.random.default_rng(0)
    xs = [*rng.normal(0, 2, 2000), 0.0, -0.0, 1.0, -1.0, 0.5, np.inf, -np.inf, np.nan, 3, -3]
    bounds = ((0.0, 1.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (-1, 1), (0.05, 0.99), (2, 1))
    for lo, hi in bounds:
        for x in xs:
            want = float(np.clip(x, lo, hi))
            got = scalar.clip(x, lo, hi)
            assert type(got) is float
            # Bit for bit: the sign of a zero and NaN count.
            assert np.float64(got).tobytes() == np.float64(want).tobytes(), (x, lo, hi)
