"""The 1 kHz feedback loop: simulated sensors, state estimation, the stabilizer and the two implementations of
the tick (python_tick: the reference; compiled: the same tick in Numba).

Layer 2 (docs/DESIGN_NOTES.md, "Packages and layers"): imports world, planners and the contract modules;
never recording (a tick hands what it logged to the simulation loop, which feeds the recorder)."""
