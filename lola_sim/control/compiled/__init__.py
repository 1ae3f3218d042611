"""The 1 kHz tick compiled with Numba: sensors, estimator, stabilizer and whole-body IK step in one call.

The Python modules (lola_sim.sensors, estimator, controller, planners.ik) are the reference implementation;
every function here is tested against its Python twin. See docs/DESIGN_NOTES.md "Compiled tick".
"""
