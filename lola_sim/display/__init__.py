"""Looking at a walk: offscreen renders of a run or a recording, and the interactive MuJoCo viewer.

Layer 4 (docs/DESIGN_NOTES.md, "Packages and layers")."""
