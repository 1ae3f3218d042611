"""The world a run happens in: the robot model, the scene with its terrain, scenario files, pushes.

Layer 1 of lola_sim (docs/DESIGN_NOTES.md, "Packages and layers"): imports only planners and lola_sim's
top-level contract modules (defaults, result, output_paths)."""
