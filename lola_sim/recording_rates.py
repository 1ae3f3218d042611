"""The sample rates of a run's recording, apart from the recorder so that a run without recording (and the
compiled tick) never imports Rerun."""

#: Rate of the 3-D body poses and points [Hz].
POSE_RATE = 50.0

SCALAR_RATE = 200.0
"""Rate of the scalar series (joints, torso height, CoM, ZMP, forces) in a run's recording [Hz]: ``run()``
passes it as ``scalar_rate``. 200 Hz resolves every feature of a walk in the plots (steps last 0.6-1.2 s,
impacts a few ms) at a fifth of the cost of the 1 kHz tick; the result's metrics come from the 1 kHz
``RunLog``, never from the recording. A ``lola_sim.recording.Recorder`` built without ``scalar_rate``
keeps every tick."""
