// log.txt's header (see the header file). The derived numbers are print_derived's text,
// captured through a memory stream.
#include "sbdem/app/run_log.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "sbdem/app/report.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/collective.hpp"

namespace sbdem {

namespace {

std::string derived_text(const Scene& scene, const DerivedParameters& d) {
  char* buf = nullptr;
  std::size_t size = 0;
  std::FILE* f = open_memstream(&buf, &size);
  if (f == nullptr) return "";
  print_derived(scene, d, f);
  std::fclose(f);
  std::string text(buf, size);
  std::free(buf);
  return text;
}

std::string joined(const std::vector<std::string>& words, const char* sep) {
  std::string s;
  for (const std::string& w : words) s += (s.empty() ? "" : sep) + w;
  return s;
}

std::string marker(const RunProvenance& prov, const Checkpoint* restart) {
  if (restart == nullptr) return "==== sbdem run, started " + prov.started + " ====\n";
  return fmt::format(
      "\n==== sbdem restart, started {}: continues {} at step {} (t = {} s, phase {}) ====\n",
      prov.started, restart->path, restart->info.step, g6(restart->info.time_s),
      restart->info.phase);
}

}  // namespace

std::string run_log_header(const Scene& scene, const DerivedParameters& d, int ranks,
                           const std::string& out_dir, const RunProvenance& prov,
                           const Checkpoint* restart) {
  std::string h = marker(prov, restart);
  h += fmt::format("version          sbdem {} (git {})\n", kBuildVersion, kBuildGitDescribe);
  h += "command line     " + joined(prov.command_line, " ") + "\n";
  h += fmt::format("ranks            {} on {}\n", ranks, joined(prov.hosts, ", "));
  if (const char* job = std::getenv("SLURM_JOB_ID"))
    h += std::string("slurm job        ") + job + "\n";
  h += "output           " + std::filesystem::absolute(out_dir).string() + "\n";
  if (!prov.overrides.empty()) h += "overrides        " + joined(prov.overrides, " ") + "\n";
  return h + derived_text(scene, d);
}

void open_run_log(MPI_Comm comm, const Scene& scene, const DerivedParameters& d,
                  const std::string& out_dir, const RunProvenance& prov,
                  const Checkpoint* restart) {
  if (rank_of(comm) != 0) return;
  const std::string path = (std::filesystem::path(out_dir) / "log.txt").string();
  const std::string why = open_log(path, restart != nullptr,
                                   run_log_header(scene, d, size_of(comm), out_dir, prov, restart));
  if (!why.empty()) tell(stderr, "sbdem: warning: " + why + "; the run goes on without a log\n");
}

}  // namespace sbdem
