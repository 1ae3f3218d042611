"""Names and defaults shared by the command line, the API and the bench, in a module that imports nothing
heavy (``lola-sim --help`` and argument errors read them without loading MuJoCo, Numba or the planner)."""

#: The torso-height method of a run when none is named: the paper's method (Hildebrandt, Ritt et al.
#: 2018), ``planners/torso/on.py``; ``RunConfig``, ``lola-sim run``, ``demo``, ``perf``, ``render`` and
#: ``view`` use it.
DEFAULT_METHOD = "on"

#: The bench's methods in column order: the paper's method first, then the former one and the baselines.
DEFAULT_METHODS = ("on", "off", "constant", "nishiwaki")

#: Named sensor-noise levels (``lola_sim.control.sensors.SensorNoise.named``).
NOISE_LEVELS = ("ideal", "moderate")

#: The implementations of the 1 kHz tick (``RunConfig.tick``).
TICKS = ("compiled", "python")

#: The ranges ``RunConfig`` allows (closed intervals), which the command line's options check too, so that
#: a bad value is named by its option (``--n-steps``), not by the field it feeds.
N_STEPS_RANGE = (1, 10)
"""Planning horizon [steps] (``RunConfig.n_steps``, ``--n-steps``): it bounds a planning cycle's time."""
MAX_STEPS_RANGE = (1, 100_000)
"""Commanded steps walked (``RunConfig.max_steps``, ``--steps``)."""
MAX_SIM_TIME_RANGE = (1e-3, 86_400.0)
"""Simulated time [s] (``RunConfig.max_sim_time``, ``--max-sim-time``)."""
SEED_RANGE = (0, 2**63 - 1)
"""Seed of the sensor noise (``SensorNoise.seed``, ``--noise-seed``): NumPy's generators take 64 bits."""

#: What ``lola-sim render`` draws (``lola_sim.display.render.RenderConfig``, ``--width`` ... ``--frames``).
RENDER_WIDTH_RANGE = (16, 1280)
"""Frame width [px]: at most the scene's offscreen buffer."""
RENDER_HEIGHT_RANGE = (16, 720)
"""Frame height [px]: at most the scene's offscreen buffer."""
RENDER_MAX_FPS = 100.0
"""GIF frames per simulated second [1/s]: a GIF counts frame times in 10 ms."""
RENDER_MAX_STRIP_FRAMES = 20
"""Frames side by side in a PNG strip (20 x 1280 px wide at most)."""

#: The sample rates of a run's recording, here so that the compiled tick (which samples the poses) and a run
#: without recording never import Rerun.

#: Rate of the 3-D body poses and points [Hz].
POSE_RATE = 50.0

SCALAR_RATE = 200.0
"""Rate of the scalar series (joints, torso height, CoM, ZMP, forces) in a run's recording [Hz]: ``run()``
passes it as ``scalar_rate``. 200 Hz resolves every feature of a walk in the plots (steps last 0.6-1.2 s,
impacts a few ms) at a fifth of the cost of the 1 kHz tick; the result's metrics come from the 1 kHz
``RunLog``, never from the recording. A ``lola_sim.recording.recorder.Recorder`` built without ``scalar_rate``
keeps every tick."""
