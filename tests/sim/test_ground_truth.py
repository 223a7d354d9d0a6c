"""Per-pixel ground truth from segmentation rendering: each class is where the scene puts it."""
import numpy as np
import pytest

from sim.ground_truth import PixelClass, PixelClasses, geom_class
from sim.world import World


@pytest.mark.parametrize("name, cls", [("carpet", PixelClass.FIELD), ("line_centre_circle_003", PixelClass.LINE),
                                       ("ball", PixelClass.BALL), ("goal_pos_x_post_pos_y", PixelClass.GOAL),
                                       ("goal_neg_x_crossbar", PixelClass.GOAL), ("goal_pos_x_net_back", PixelClass.BACKGROUND),
                                       ("red3/Torso", PixelClass.TEAM_RED), ("blue2/Torso", PixelClass.TEAM_BLUE),
                                       ("blue2/LTibia", PixelClass.ROBOT), ("", PixelClass.BACKGROUND)])
def test_geom_names_map_to_classes(name, cls):
    assert geom_class(name) == cls


def test_the_ball_ahead_is_ball_pixels_and_the_carpet_below_is_field():
    with World("single") as world:
        world.move_ball(2.0, 0.0)  # straight ahead of blue1 at the centre spot, in the top camera
        world.step(5)
        classes = PixelClasses(world.model)
        top = classes.render(world, "blue1", "top")
        assert top.shape == (480, 640)
        rows, cols = np.nonzero(top == PixelClass.BALL)
        assert rows.size > 50
        assert abs(cols.mean() - 320) < 30  # ahead: the image's middle column
        assert (top[-40:] == PixelClass.FIELD).mean() > 0.5  # the carpet at the bottom of the image
        assert (top[:20] == PixelClass.BACKGROUND).mean() > 0.5  # the hall above the horizon
        bottom = classes.render(world, "blue1", "bottom")
        assert bottom.shape == (240, 320) and not (bottom == PixelClass.BALL).any()  # too far for it
        world.move_ball(0.4, 0.0)
        world.step(1)
        near = classes.render(world, "blue1", "bottom")
        assert (near == PixelClass.BALL).sum() > 100 and not (classes.render(world, "blue1", "top") == PixelClass.BALL).any()
        # the RGB render of the same camera is orange where the ball was
        world.move_ball(2.0, 0.0)
        world.step(1)
        rgb = world.render_camera("blue1", "top")
        ball_rgb = rgb[rows, cols].astype(int)
        assert np.median(ball_rgb[:, 0]) > 1.5 * np.median(ball_rgb[:, 2])
