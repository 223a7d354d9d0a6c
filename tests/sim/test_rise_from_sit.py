"""A robot sitting in initial (bodyIdle sits) walks off at ready without falling: the walk's
to_stance stage rises from the squat like stance does, so the fall check waits until it is up
(before, every robot fell at the start of each half: the squat's 35 deg tilt read as a fall)."""
from sim.game import Game
from sim.scene import load_scene


def test_a_sitting_robot_walks_off_at_ready_without_falling():
    base = load_scene("game")
    scene = base.model_copy(update={"robots": [r for r in base.robots if r.robot_id == "blue2"]})
    with Game(scene, ready_s=15.0) as g:
        g.run_for(g.referee.params.start_after_s + 4.0)
        motion = g.software["blue2"].motion
        states = [s for _, s in motion.history]
        assert g.gc.state == "ready"
        assert states[:2] == ["sit", "walk"], states
        assert "falling" not in states and motion.fall_count == 0, states
        assert g.world.torso_upright("blue2") > 0.95
