// The protocol table's lookup (see the header).
#include "sbdem/protocol/sequence.hpp"

#include <stdexcept>

namespace sbdem {

const PhaseStep& protocol_step(Phase phase) {
  for (const PhaseStep& p : kProtocol)
    if (p.phase == phase) return p;
  throw std::logic_error(std::string("no protocol step for phase ") + phase_name(phase));
}

}  // namespace sbdem
