// The phases of a run (SPEC 3). A split_bottom scene settles its fill frictionless under
// gravity (settle), has its wall shells glued (the state is then a prepared packing,
// prepared.h5), and is sheared with friction and the drive turning (shear); a prepared packing
// settled under another gravity or stiffness first re-settles (resettle). A scene of kind
// particles has the one phase run. Checkpoints name the phase by its text (/run@phase).
#pragma once
#include <optional>
#include <string_view>

namespace sbdem {

enum class Phase { run, settle, resettle, prepared, shear, done };

// "run", "settle", "resettle", "prepared", "shear" ("done" for done).
const char* phase_name(Phase phase);
// The phase of that name (nullopt for another text, "done" included).
std::optional<Phase> phase_from_name(std::string_view name);

}  // namespace sbdem
