// The output directory of a run: checked before anything is written, then claimed for the
// whole run with an exclusive lock, so two runs can never write into one directory.
//
// The lock is flock(LOCK_EX | LOCK_NB) on DIR/.sbdem.lock, held by rank 0 from before the
// first file is written until the process ends; the kernel releases it when the process
// dies however it dies (SIGKILL, MPI_Abort, a crash), so a stale lock cannot exist. The
// holder writes "host H pid P started T scene S" into the file, which a refused run quotes.
// The file stays in the directory (removing it while others may open it would let two runs
// hold locks on two files of one name).
#pragma once
#include <mpi.h>

#include <string>

namespace sbdem {

class OutDirLock {
 public:
  OutDirLock() = default;
  OutDirLock(const OutDirLock&) = delete;
  OutDirLock& operator=(const OutDirLock&) = delete;
  ~OutDirLock() { release(); }
  // Takes the lock of dir (which must exist); "" on success, else why not (the holder).
  std::string acquire(const std::string& dir, const std::string& scene_path);
  void release();
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// Collective, before a run writes anything (rank 0 looks, every rank learns the verdict).
// Refuses (InputError naming --out DIR and the reason): a path that is not a directory; one
// that another run holds; one that holds a run (run.json or checkpoint.h5) unless
// may_hold_run (--overwrite, --restart). No file is made.
void check_out_dir(MPI_Comm comm, const std::string& dir, const std::string& scene_path,
                   bool may_hold_run);

// Collective: makes the directory, checks that it is writable (a probe file), takes the lock
// on rank 0 (kept in lock until it is released or destroyed) and checks again, under the
// lock, that it holds no run unless may_hold_run. On refusal (InputError on every rank)
// everything this call made is removed again.
void claim_out_dir(MPI_Comm comm, const std::string& dir, const std::string& scene_path,
                   bool may_hold_run, OutDirLock& lock);

}  // namespace sbdem
