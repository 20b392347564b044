// What a run tells its user besides its files' data: the `info` page, the error figures of
// the progress line and the JSON blocks of run.json built from the derived parameters, the
// energies and the band centre.
#pragma once
#include <cstdio>
#include <string>

#include "sbdem/app/rate_probe.hpp"
#include "sbdem/averaging/band_centre.hpp"
#include "sbdem/engine/energy.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/protocol/phase.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Human-readable derived parameters, time scales, cost and the time estimate from the speed
// measured on this machine (sbdem info).
void print_info(const Scene& scene, const DerivedParameters& d, const MeasuredRate& rate,
                std::FILE* out);
// The same without the speed and time estimate: the derived numbers alone (log.txt's header).
void print_derived(const Scene& scene, const DerivedParameters& d, std::FILE* out);

// JSON blocks of run.json.
Json parameters_json(const Scene& scene, const DerivedParameters& d);
Json energies_json(const Energies& e);
Json energy_balance_json(const EnergyBalance& b, Phase phase);
Json band_centre_json(const BandCentre& b);
// The error figures of the progress line: energy balance, then (when there is one) the
// band centre's mu, p and nu with their standard errors.
std::string progress_errors(const EnergyBalance& b, const BandCentre* band);

}  // namespace sbdem
