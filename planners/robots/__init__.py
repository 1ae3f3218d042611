"""Robot descriptions for the planners, one module per robot (no MuJoCo here: lola_sim.world.robots builds
each robot's MuJoCo model from the same files)."""
