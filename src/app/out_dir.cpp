// Output directory checks and the run lock (see the header). Rank 0 does the filesystem
// work; its verdict is broadcast so every rank refuses together.
#include "sbdem/app/out_dir.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "sbdem/core/error.hpp"
#include "sbdem/domain/collective.hpp"

namespace sbdem {

namespace fs = std::filesystem;

namespace {

std::string lock_path(const std::string& dir) {
  return (fs::path(dir) / ".sbdem.lock").string();
}

// What the holder wrote into the lock file (one line), or a note when it has not yet.
std::string holder_of(int fd) {
  char buf[512] = {};
  const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
  std::string text = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text.empty() ? std::string("a process that has not written its name yet") : text;
}

std::string holder_line(const std::string& scene_path) {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  char when[64] = {};
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%S", std::localtime(&now));
  return std::string("host ") + host + " pid " + std::to_string(getpid()) + " started " + when +
         " scene " + scene_path + "\n";
}

// Why another run holds dir ("" when none does), found by trying the lock and letting go.
std::string held_by_another(const std::string& dir, const std::string& scene_path) {
  const int fd = open(lock_path(dir).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  std::string why;
  if (flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK)
    why = scene_path + ": --out " + dir + ": in use by another sbdem run (" + holder_of(fd) +
          "); wait for it to end or choose another --out";
  close(fd);  // releases the lock if it was taken
  return why;
}

bool holds_run(const std::string& dir) {
  return fs::exists(fs::path(dir) / "run.json") || fs::exists(fs::path(dir) / "checkpoint.h5");
}

std::string holds_run_message(const std::string& dir, const std::string& scene_path) {
  return scene_path + ": --out " + dir +
         ": already holds a run (run.json or checkpoint.h5); choose another directory, continue "
         "it with --restart " +
         (fs::path(dir) / "checkpoint.h5").string() + ", or replace it with --overwrite";
}

// Every rank throws rank 0's message (nothing when it is empty).
void agree(MPI_Comm comm, std::string error) {
  int length = static_cast<int>(error.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, comm);
  error.resize(static_cast<std::size_t>(length));
  MPI_Bcast(error.data(), length, MPI_CHAR, 0, comm);
  if (!error.empty()) throw InputError(error);
}

// Rank 0's part of claim_out_dir: "" or why the directory cannot be used.
std::string claim_on_rank0(const std::string& dir, const std::string& scene_path, bool may_hold_run,
                           OutDirLock& lock) {
  std::error_code ec;
  const bool existed = fs::exists(dir);
  const bool lock_existed = fs::exists(lock_path(dir));
  fs::create_directories(dir, ec);
  std::string error;
  const fs::path probe = fs::path(dir) / ".sbdem_write_probe";
  std::FILE* f = ec ? nullptr : std::fopen(probe.c_str(), "wb");
  if (f == nullptr || std::fputs("probe\n", f) < 0 || std::fflush(f) != 0)
    error = scene_path + ": --out " + dir + ": cannot write there (" +
            (ec ? ec.message() : std::string(std::strerror(errno))) + ")";
  if (f != nullptr) std::fclose(f);
  fs::remove(probe, ec);
  if (error.empty()) error = lock.acquire(dir, scene_path);
  if (error.empty() && !may_hold_run && holds_run(dir)) error = holds_run_message(dir, scene_path);
  if (error.empty()) return error;
  const bool ours = lock.held();
  lock.release();
  if (ours && !lock_existed) fs::remove(lock_path(dir), ec);
  if (!existed) fs::remove(dir, ec);  // empty again: only what this call made is removed
  return error;
}

}  // namespace

std::string OutDirLock::acquire(const std::string& dir, const std::string& scene_path) {
  release();
  const std::string path = lock_path(dir);
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    return scene_path + ": --out " + dir + ": cannot open the lock file " + path + " (" +
           std::strerror(errno) + ")";
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string why = err == EWOULDBLOCK
                          ? "in use by another sbdem run (" + holder_of(fd) +
                                "); wait for it to end or choose another --out"
                          : std::string("cannot lock ") + path + " (" + std::strerror(err) + ")";
    close(fd);
    return scene_path + ": --out " + dir + ": " + why;
  }
  const std::string line = holder_line(scene_path);
  if (ftruncate(fd, 0) != 0 || pwrite(fd, line.data(), line.size(), 0) < 0) {
    // The lock holds without the note; a refused run then says the holder is unnamed.
  }
  fd_ = fd;
  return "";
}

void OutDirLock::release() {
  if (fd_ >= 0) close(fd_);  // closing the descriptor releases the flock
  fd_ = -1;
}

void check_out_dir(MPI_Comm comm, const std::string& dir, const std::string& scene_path,
                   bool may_hold_run) {
  std::string error;
  if (rank_of(comm) == 0) {  // one prober: two ranks trying the lock would see each other
    if (fs::exists(dir) && !fs::is_directory(dir))
      error = scene_path + ": --out " + dir + ": exists and is not a directory";
    if (error.empty()) error = held_by_another(dir, scene_path);
    if (error.empty() && !may_hold_run && holds_run(dir))
      error = holds_run_message(dir, scene_path);
  }
  agree(comm, error);
}

void claim_out_dir(MPI_Comm comm, const std::string& dir, const std::string& scene_path,
                   bool may_hold_run, OutDirLock& lock) {
  std::string error;
  if (rank_of(comm) == 0) error = claim_on_rank0(dir, scene_path, may_hold_run, lock);
  agree(comm, error);
}

}  // namespace sbdem
