"""Copies the latest generated reports (bench, figures, findings, speed/push maps, perf) into README.md."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from planners.errors import ReadError

#: Project root (README.md lives here).
ROOT = Path(__file__).resolve().parents[2]

#: Where `make docs` writes the reports the README shows (committed; recordings are not).
DOCS_BENCH = Path("docs/bench")

#: README section name -> the generated report it mirrors, relative to the project root.
SECTIONS: dict[str, Path] = {
    "bench": DOCS_BENCH / "results.md",
    "figures": DOCS_BENCH / "figures" / "figures.md",
    "perf": DOCS_BENCH / "perf.md",
    "findings": DOCS_BENCH / "findings.md",
    "speed_map": DOCS_BENCH / "speed_map" / "speed_map.md",
    "push_map": DOCS_BENCH / "push_map" / "push_map.md",
}

_LINK = re.compile(r"\]\((?!https?://|/|#)([^)]+)\)")


def _begin(name: str) -> str:
    return f"<!-- generated:{name} (lola_sim.studies.docs_sync; do not edit by hand) -->"


def _end(name: str) -> str:
    return f"<!-- end:{name} -->"


def section_text(name: str, root: Path = ROOT) -> str:
    """The README body of section ``name``: its report with the heading demoted and links made root-relative.

    Raises:
        FileNotFoundError: the report has not been generated (run ``make docs``).
    """
    source = SECTIONS[name]
    text = (root / source).read_text()
    folder = source.parent.as_posix()
    text = _LINK.sub(lambda m: f"]({folder}/{m.group(1)})", text)
    lines = text.strip().splitlines()
    # The report's own level-1 title is replaced by the README's section heading.
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    body = "\n".join(line if not line.startswith("## ") else "#" + line for line in lines).strip()
    if name == "figures":
        # Show the pictures themselves under their table, in the table's order.
        pictures = dict.fromkeys(re.findall(r"\]\(([^)]+\.png)\)", body))
        body += "\n\n" + "\n".join(f"![{Path(p).stem}]({p})" for p in pictures)
    return body


def synced(readme: str, root: Path = ROOT) -> str:
    """``readme`` with every generated section replaced by its report's current text.

    Raises:
        ReadError: a section's begin marker is present without its end marker.
    """
    for name in SECTIONS:
        begin, end = _begin(name), _end(name)
        if begin not in readme:
            continue
        if end not in readme:
            raise ReadError("README.md", f"section '{name}' has '{begin}' but no '{end}'")
        head, rest = readme.split(begin, 1)
        _, tail = rest.split(end, 1)
        readme = f"{head}{begin}\n{section_text(name, root)}\n{end}{tail}"
    return readme


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m lola_sim.studies.docs_sync [--check]``: rewrite README.md, or exit 1 if it is out of
    date."""
    parser = argparse.ArgumentParser(prog="python -m lola_sim.studies.docs_sync", description=__doc__)
    parser.add_argument("--check", action="store_true", help="only report whether README.md is up to date")
    args = parser.parse_args(argv)
    path = ROOT / "README.md"
    current = path.read_text()
    new = synced(current)
    if args.check:
        if new != current:
            print("README.md is out of date with docs/bench: run `make docs`", file=sys.stderr)
            return 1
        return 0
    path.write_text(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
