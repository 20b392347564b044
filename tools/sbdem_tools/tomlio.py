"""TOML in and out for scene files.

Reading uses the standard library (tomllib, Python >= 3.11), writing tomli_w (Debian's
python3-tomli-w, installed by tools/setup). Floats are written with repr(), which round-trips
exactly, so a scene written here runs exactly the numbers it was given.
"""
from __future__ import annotations

import copy
import json
import re
import tomllib

import tomli_w

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def load(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def loads(text):
    return tomllib.loads(text)


def apply_overrides(doc, overrides):
    """A deep copy of doc with each "a.b.c" = value of overrides set (tables made as needed)."""
    out = copy.deepcopy(doc)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if any(p == "" for p in parts):
            raise ValueError(f"override key '{dotted}' is not of the form section.key")
        t = out
        for p in parts[:-1]:
            nxt = t.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ValueError(f"override key '{dotted}': '{p}' is not a table in the scene")
            t = nxt
        t[parts[-1]] = copy.deepcopy(value)
    return out


def get_dotted(doc, dotted, default=None):
    t = doc
    for p in dotted.split("."):
        if not isinstance(t, dict) or p not in t:
            return default
        t = t[p]
    return t


def _key(k):
    return k if _BARE_KEY.match(k) else json.dumps(k)


def format_value(v):
    """One value as TOML text on one line (for messages and headers); tomli_w writes it."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):  # inline table
        return "{" + ", ".join(f"{_key(k)} = {format_value(x)}" for k, x in v.items()) + "}"
    return tomli_w.dumps({"v": v}).split(" = ", 1)[1].strip()


def dumps(doc, header=""):
    """doc as TOML text (tomli_w: floats exact, tables and arrays of tables), after header as
    comment lines."""
    lines = [("# " + h if h else "#") for h in header.rstrip("\n").split("\n")] if header else []
    return ("\n".join(lines) + "\n\n" if lines else "") + tomli_w.dumps(doc)
