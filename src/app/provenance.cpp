// Build and invocation records (see provenance.hpp). The build strings come from the file
// cmake/build_info.cmake generates at every build, so `git describe` is that of the sources
// compiled, not of the configure step.
#include "sbdem/app/provenance.hpp"

#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>

#include "sbdem/io/hdf5_info.hpp"

namespace sbdem {

namespace {

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

// Every rank's host name to rank 0 and back: the distinct names in rank order.
std::vector<std::string> all_hosts(MPI_Comm comm, const std::string& mine) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  constexpr int kWidth = 256;
  std::string padded = mine.substr(0, kWidth - 1);
  padded.resize(kWidth, '\0');
  std::string all(static_cast<std::size_t>(size) * kWidth, '\0');
  MPI_Allgather(padded.data(), kWidth, MPI_CHAR, all.data(), kWidth, MPI_CHAR, comm);
  std::vector<std::string> hosts;
  for (int r = 0; r < size; ++r) {
    const std::string h = all.substr(static_cast<std::size_t>(r) * kWidth, kWidth).c_str();
    if (std::find(hosts.begin(), hosts.end(), h) == hosts.end()) hosts.push_back(h);
  }
  return hosts;
}

// $USER, else the password entry of this process's user, else "unknown".
std::string user_name() {
  const std::string user = env_or("USER", "");
  if (!user.empty()) return user;
  const passwd* pw = getpwuid(getuid());
  return pw != nullptr && pw->pw_name != nullptr ? pw->pw_name : "unknown";
}

}  // namespace

std::string mpi_library_version() {
  char buf[MPI_MAX_LIBRARY_VERSION_STRING] = {};
  int len = 0;
  MPI_Get_library_version(buf, &len);
  std::string v(buf, static_cast<std::size_t>(std::max(0, len)));
  v = v.substr(0, v.find('\n'));
  while (!v.empty() && (v.back() == ' ' || v.back() == '\0')) v.pop_back();
  return v;
}

std::string version_text() {
  std::string t = std::string("sbdem ") + kBuildVersion + " (git " + kBuildGitDescribe + ")\n";
  t += std::string("compiler: ") + kBuildCompiler + ", " + kBuildType + ", " + kBuildFlags + "\n";
  t += "MPI: " + mpi_library_version() + "\n";
  t += "HDF5: " + hdf5_library_version();
  return t;
}

Json build_json() {
  return Json{{"version", kBuildVersion},
              {"git_describe", kBuildGitDescribe},
              {"compiler", kBuildCompiler},
              {"build_type", kBuildType},
              {"flags", kBuildFlags},
              {"mpi_library", mpi_library_version()},
              {"hdf5_library", hdf5_library_version()}};
}

std::string iso_time_now() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char buf[40] = {};
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S%z", &local);
  const std::string s = buf;  // +0200 -> +02:00 (ISO 8601 extended form)
  if (s.size() < 5) return s;
  return s.substr(0, s.size() - 2) + ":" + s.substr(s.size() - 2);
}

RunProvenance gather_provenance(MPI_Comm comm, const std::vector<std::string>& argv,
                                const std::vector<std::string>& overrides) {
  RunProvenance p;
  p.command_line = argv;
  p.overrides = overrides;
  p.hosts = all_hosts(comm, host_name());
  p.host = p.hosts.empty() ? "unknown" : p.hosts.front();
  p.started = iso_time_now();
  return p;
}

Json slurm_json() {
  const std::string job = env_or("SLURM_JOB_ID", "");
  if (job.empty()) return nullptr;
  Json j = {{"job_id", job}};
  for (const auto& [key, var] :
       {std::pair<const char*, const char*>{"array_job_id", "SLURM_ARRAY_JOB_ID"},
        {"array_task_id", "SLURM_ARRAY_TASK_ID"},
        {"step_id", "SLURM_STEP_ID"},
        {"job_name", "SLURM_JOB_NAME"},
        {"partition", "SLURM_JOB_PARTITION"},
        {"nodelist", "SLURM_JOB_NODELIST"},
        {"ntasks", "SLURM_NTASKS"},
        {"restart_count", "SLURM_RESTART_COUNT"}}) {
    const std::string v = env_or(var, "");
    if (!v.empty()) j[key] = v;
  }
  return j;
}

Json invocation_json(const RunProvenance& p, const std::string& finished) {
  std::error_code ec;
  return Json{{"command_line", p.command_line},
              {"working_directory", std::filesystem::current_path(ec).string()},
              {"host", p.host},
              {"hosts", p.hosts},
              {"user", user_name()},
              {"slurm", slurm_json()},
              {"started", p.started},
              {"finished", finished}};
}

std::string run_author(const Scene& scene) {
  if (!scene.output.author.empty()) return scene.output.author;
  return user_name();
}

}  // namespace sbdem
