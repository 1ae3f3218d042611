"""Rerun recordings of a run: the recorder (columns at 200 Hz, poses at 50 Hz, plans), their layout, and the
reader that loads them back for figures and checks.

Layer 2, beside control (docs/DESIGN_NOTES.md, "Packages and layers"): imports world, planners and the
contract modules, never control."""
