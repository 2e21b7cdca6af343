"""Robots in pymunk: velocity commands, thin walls, contacts."""

import numpy as np
import pytest

from sim.physics import Physics
from sim.world import World

SLOP = 0.06  # pymunk collision_slop (0.05) plus solver tolerance


def test_full_speed_into_a_thin_wall_stops_at_it():
    wall_x = 50.0
    world = World.from_vertices(100, 100, [[(wall_x, 0), (wall_x + 0.5, 0), (wall_x + 0.5, 100), (wall_x, 100)]])
    physics = Physics(world, np.array([[40.0, 50.0]]), radius=2.0, max_speed=10.0, dt=0.05)
    for _ in range(300):
        x, _ = physics.step(np.array([[10.0, 0.0]]))[0]
        assert x <= wall_x - 2.0 + physics.penetration_bound + SLOP
    assert x == pytest.approx(wall_x - 2.0, abs=SLOP)
    assert physics.obstacle_contacts >= 1


def test_speed_is_capped():
    physics = Physics(World(100, 100, ()), np.array([[10.0, 10.0]]), radius=2.0, max_speed=10.0, dt=0.05)
    physics.step(np.array([[300.0, 400.0]]))
    assert np.linalg.norm(physics.bodies[0].velocity) == pytest.approx(10.0)


def test_robot_contact_resolves_without_overlap():
    physics = Physics(World(100, 100, ()), np.array([[40.0, 50.0], [60.0, 50.0]]), radius=2.0, max_speed=10.0, dt=0.05)
    for _ in range(200):
        a, b = physics.step(np.array([[10.0, 0.0], [-10.0, 0.0]]))
        # they close at twice max_speed, so one substep can overlap them by 2 * bound
        assert np.linalg.norm(a - b) >= 4.0 - 2 * physics.penetration_bound - SLOP
    assert np.linalg.norm(a - b) == pytest.approx(4.0, abs=SLOP)


def test_step_that_could_tunnel_is_refused():
    with pytest.raises(ValueError, match=r"physics_dt=0.5: max_speed\*dt = 5 must be below radius 2"):
        Physics(World(100, 100, ()), np.array([[10.0, 10.0]]), radius=2.0, max_speed=10.0, dt=0.5)


def test_robots_never_end_a_step_inside_an_obstacle(dense_world):
    rng = np.random.default_rng(3)
    starts = np.array([[40.0 + 10 * (i % 4), 40.0 + 10 * (i // 4)] for i in range(12)])
    physics = Physics(dense_world, starts, radius=2.0, max_speed=10.0, dt=0.05)
    heading = rng.uniform(0, 2 * np.pi, len(starts))
    for step in range(1500):
        if step % 50 == 0:
            heading = rng.uniform(0, 2 * np.pi, len(starts))
        positions = physics.step(10.0 * np.column_stack([np.cos(heading), np.sin(heading)]))
        assert (dense_world.clearance(positions) >= 2.0 - physics.penetration_bound - SLOP).all()


def test_cffi_callback_moves_robots_exactly_as_pymunks_velocity_func(dense_world, monkeypatch):
    # The fast path (a cffi callback on the Chipmunk body) and the fallback (pymunk's own
    # velocity_func, used where cffi cannot make callbacks) must give the same bits.
    import pymunk

    import sim.physics

    def run() -> tuple[np.ndarray, bool]:
        rng = np.random.default_rng(5)
        starts = np.array([[40.0 + 10 * (i % 4), 40.0 + 10 * (i // 4)] for i in range(8)])
        physics = Physics(dense_world, starts, radius=2.0, max_speed=10.0, dt=0.05)
        physics.add_robot(np.array([80.0, 80.0]))
        track = []
        for step in range(400):
            if step % 40 == 0:
                heading = rng.uniform(0, 2 * np.pi, len(physics.bodies))
            track.append(physics.step(12.0 * np.column_stack([np.cos(heading), np.sin(heading)])))
        pymunk_route = physics.bodies[0].velocity_func is not pymunk.Body.update_velocity
        # positions reads Chipmunk's getter directly: the same floats as pymunk's body.position
        assert physics.positions.tobytes() == np.array([body.position for body in physics.bodies]).tobytes()
        return np.array(track), pymunk_route

    fast, pymunk_route = run()
    assert not pymunk_route

    def refuse(*args: object) -> None:
        raise MemoryError("no executable memory")

    monkeypatch.setattr(sim.physics, "raw_velocity_callback", refuse)
    slow, pymunk_route = run()
    assert pymunk_route and np.array_equal(slow, fast)
