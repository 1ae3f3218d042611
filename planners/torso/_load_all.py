"""Imports every strategy module so that each registers itself (add new strategy modules here)."""

import importlib

for _module in ("constant", "on", "off", "nishiwaki"):
    importlib.import_module(f"{__package__}.{_module}")
