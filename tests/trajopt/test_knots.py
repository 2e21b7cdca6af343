"""The synchronous schedule of a walk back (issue #11): knots a float's noise apart (``KNOT_MERGE``)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trajopt.check import check_trajectory
from trajopt.paths import KNOT_MERGE, synchronous_trajectory

MAX_SPEED = 9.5


def _walk_back_of_a_prefix(seed: int, robots: int, cut: float) -> list[np.ndarray]:
    """Reversed paths of a synchronous move cut at fraction ``cut``: each robot stands ``1 - cut``
    of its path short of its target, so its first leg back takes the same time as every other's."""
    rng = np.random.default_rng(seed)
    paths = []
    for _ in range(robots):
        corners = rng.uniform(-60.0, 60.0, size=(rng.integers(2, 5), 2)) + rng.uniform(0.0, 300.0, size=2)
        legs = np.linalg.norm(np.diff(corners, axis=0), axis=1)
        length = float(legs.sum())
        last = corners[-2] + (corners[-1] - corners[-2]) * (1.0 - (1.0 - cut) * length / legs[-1])
        if (1.0 - cut) * length >= legs[-1]:
            continue  # the cut falls on an earlier leg: no shared first knot
        paths.append(np.vstack([last[None], corners[-2::-1]]))
    return paths


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 8), cut=st.floats(0.9, 0.99999))
def test_a_walk_back_of_a_prefix_passes_the_speed_check(seed: int, robots: int, cut: float) -> None:
    paths = _walk_back_of_a_prefix(seed, robots, cut)
    if len(paths) < 2:
        return
    schedule = synchronous_trajectory(paths, MAX_SPEED)
    assert np.all(np.diff(schedule.times) >= KNOT_MERGE)
    assert np.allclose(schedule.positions[0], [p[0] for p in paths])
    assert np.allclose(schedule.positions[-1], [p[-1] for p in paths])
    verdict = check_trajectory(schedule, tree_edges=np.zeros((0, 2), dtype=np.int64), transit_range=np.inf,
                               min_separation=0.0, max_speed=MAX_SPEED, tolerance=1e-6)  # fmt: skip
    assert verdict.max_speed <= MAX_SPEED * (1.0 + 1e-6) + 1e-6


DENSE_5200 = [
    [
        [29.734735472489135, 240.85215038208273],
        [29.728087311488736, 240.86672129794877],
        [15.98585786437627, 270.98585786437627],
        [14.79872205006235, 303.86778318045253],
    ],
    [
        [33.88424005654153, 231.75759292828084],
        [33.8790582032737, 231.7689501063022],
        [15.98585786437627, 270.98585786437627],
        [13.783369888584879, 279.03435883280224],
    ],
    [
        [47.62458670867751, 218.21816526136763],
        [47.619819441940045, 218.22131972343558],
        [36.791080298301175, 225.38660934404575],
        [28.443599107014236, 231.87963643524733],
    ],
    [
        [39.28785104301252, 223.7345206626203],
        [39.28021819045409, 223.73956681524055],
        [36.791080298301175, 225.38660934404575],
        [17.077574839731135, 253.97251462076673],
    ],
    [
        [54.68369737322862, 211.4035739159524],
        [54.68165635938339, 211.4065629368284],
        [52.01345504297557, 215.31408637417383],
        [42.69218747021783, 219.42040611879656],
    ],
    [[60.320766531310795, 203.14820738206663]],
    [[81.01719661572315, 217.35624720056444]],
    [
        [25.585097918977127, 249.94699926787723],
        [25.577116419703767, 249.96449248959533],
        [15.98585786437627, 270.98585786437627],
        [8.590913602608536, 321.33267105092057],
        [9.537054485908804, 326.50182229782365],
    ],
]
"""The walk back of a gather move, dense 5200, iteration 162 (issue #11, the eighth session): every
robot stopped at the same instant of the forward schedule, so each first leg back takes 0.002024 s,
and two of these knots came out 1.6e-15 s apart."""


def test_the_walk_back_that_halted_dense_5200_passes_the_check() -> None:
    paths = [np.array(path) for path in DENSE_5200]
    schedule = synchronous_trajectory(paths, MAX_SPEED)
    verdict = check_trajectory(schedule, tree_edges=np.zeros((0, 2), dtype=np.int64), transit_range=np.inf,
                               min_separation=0.0, max_speed=MAX_SPEED, tolerance=1e-6)  # fmt: skip
    assert verdict.ok, verdict
    assert np.allclose(schedule.positions[-1], [path[-1] for path in paths])
