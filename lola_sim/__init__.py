"""The simulated world of lola-sim: scenes, the 1 kHz feedback controller, runs, recordings, benchmarks."""
