"""Names and defaults shared by the command line, the API and the bench, in a module that imports nothing
heavy (``lola-sim --help`` and argument errors read them without loading MuJoCo, Numba or the planner)."""

#: The torso-height method of a run when none is named: the paper's method (Hildebrandt, Ritt et al.
#: 2018), ``planners/torso/on.py``; ``RunConfig``, ``lola-sim run``, ``demo``, ``perf``, ``render`` and
#: ``view`` use it.
DEFAULT_METHOD = "on"

#: The bench's methods in column order: the paper's method first, then the former one and the baselines.
DEFAULT_METHODS = ("on", "off", "constant", "nishiwaki")

#: Named sensor-noise levels (``lola_sim.sensors.SensorNoise.named``).
NOISE_LEVELS = ("ideal", "moderate")

#: The implementations of the 1 kHz tick (``RunConfig.tick``).
TICKS = ("compiled", "python")
