// The scene schema as JSON (`sbdem keys --json`): the contract the Python tools read instead of
// copying it (tools/sbdem_tools/schema.py). One object per key, in schema order, with the same
// facts as docs/scene-keys.md, machine-readable: the dotted key, its section, type, kinds,
// unit, default (a JSON value; null when it is not set or given in words, default_note then
// says it), the allowed values (an interval with its open ends and sign, or the choices, and
// in words), whether it is required, its description and its restart rule (on_restart: what a
// restart or a prepared packing must keep; see include/sbdem/scene/schema.hpp).
#pragma once
#include <string>

#include "sbdem/io/json.hpp"

namespace sbdem {

// {"format": "sbdem-keys", "version": 1, "sbdem": VERSION, "sections": [...], "keys": [...]}.
Json scene_keys_json();

}  // namespace sbdem
