"""The world model: where the robot is (pose filter) and where the ball is (ball filter), from
odometry and percepts (issue #14; WORLD.md)."""
