"""TOML in and out for scene files.

Reading uses the standard library (tomllib, Python >= 3.11). Writing is a small serializer
for what scene files hold: tables, arrays of tables ([[walls]], [[particles.list]]), numbers,
strings, booleans and (nested) arrays. Floats are written with repr(), which round-trips
exactly, so a scene written here runs exactly the numbers it was given.
"""
from __future__ import annotations

import copy
import json
import math
import re
import tomllib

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
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):  # inline table
        return "{" + ", ".join(f"{_key(k)} = {format_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v):
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _emit(table, prefix, lines):
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)]
    for k, v in scalars:
        lines.append(f"{_key(k)} = {format_value(v)}")
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{name}]")
            _emit(v, name, lines)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                _emit(item, name, lines)


def dumps(doc, header=""):
    lines = []
    if header:
        lines += ["# " + h if h else "#" for h in header.rstrip("\n").split("\n")]
        lines.append("")
    body = []
    _emit(doc, "", body)
    while body and body[0] == "":
        body.pop(0)
    return "\n".join(lines + body) + "\n"
