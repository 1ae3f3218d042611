"""Imports every strategy module so that each registers itself (add new strategy modules here)."""

import importlib

for _module in ("constant", "on", "off", "nishiwaki"):
    try:
        importlib.import_module(f"{__package__}.{_module}")
    except ModuleNotFoundError as exc:  # a strategy not written yet; the others stay usable
        if exc.name != f"{__package__}.{_module}":
            raise
