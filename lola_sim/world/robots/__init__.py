"""MuJoCo models of the robots, one module per robot, built from each robot's own files."""
