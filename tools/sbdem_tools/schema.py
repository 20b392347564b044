"""The scene schema of sbdem, read from the program itself (`sbdem keys --json`) rather than
copied into the Python tools: every key with its type, unit, default, allowed values,
description and restart rule (on_restart, as include/sbdem/scene/schema.hpp defines it:
same_run, same_cell, grid, may_change, free).

    from sbdem_tools import schema
    keys = schema.load("/path/to/sbdem")      # None when that sbdem has no `keys --json`
    keys.has("preparation.packing"); keys.default("scene.seed"); keys.rule("time.steps")

The answer is kept per executable (path, size and modification time), so a tool asks once.
"""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

FORMAT = "sbdem-keys"

_cache = {}


class Schema:
    """The keys of one sbdem (the parsed document of `sbdem keys --json`)."""

    def __init__(self, doc):
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ValueError(f"not the output of `sbdem keys --json` (format {doc.get('format')!r})"
                             if isinstance(doc, dict) else "not a JSON object")
        self.doc = doc
        self.version = doc.get("sbdem")
        self.keys = {k["key"]: k for k in doc.get("keys", [])}
        self.sections = {s["name"]: s for s in doc.get("sections", [])}

    def has(self, key):
        return key in self.keys

    def key(self, key):
        return self.keys.get(key)

    def default(self, key, fallback=None):
        """The key's default as a value (None when it is not set or given in words)."""
        k = self.keys.get(key)
        return fallback if k is None or k.get("default") is None else k["default"]

    def rule(self, key):
        """The key's restart rule ("same_run", "same_cell", "grid", "may_change", "free")."""
        k = self.keys.get(key)
        return None if k is None else k.get("on_restart")

    def settable(self):
        """The keys `--set section.key=value` accepts."""
        return [name for name, k in self.keys.items() if k.get("settable")]


def parse(text):
    """A Schema from the text of `sbdem keys --json`."""
    return Schema(json.loads(text))


def load(sbdem, timeout=60):
    """The schema of the sbdem executable at path sbdem, or None when it cannot say (missing,
    or an sbdem older than `keys --json`). Asked once per executable."""
    path = Path(sbdem)
    try:
        st = path.stat()
    except OSError:
        return None
    tag = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if tag not in _cache:
        _cache[tag] = _ask(path, timeout)
    return _cache[tag]


def _ask(path, timeout):
    try:
        r = subprocess.run([str(path), "keys", "--json"], capture_output=True, text=True,
                           timeout=timeout, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if r.returncode != 0:
        return None
    try:
        return parse(r.stdout)
    except ValueError:
        return None
