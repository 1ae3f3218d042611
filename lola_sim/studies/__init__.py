"""Studies over many runs: the bench and its figures, performance, the speed map, the push map, the paper's
findings, the ZMP check, and the README's generated sections; one runner under all of them (runner: local
process pool or Ray, resumable, mergeable) and a user's own sweep (sweep).

Layer 5 (docs/DESIGN_NOTES.md, "Packages and layers")."""
