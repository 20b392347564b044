// The error types of sbdem, one per way a command can end other than success, each with its
// exit status (see app/commands.hpp):
//   InputError      bad input: the message names the file, the key and what is wrong (exit 2,
//                   nothing written);
//   RunFailure      a failure every rank sees at the same step (a state guard, a bed that did
//                   not settle): run.json says why, the last good checkpoint is kept (exit 1);
//   RunStopped      a clean stop on request (a stop signal, [output] wall_limit): everything is
//                   written and the checkpoint continues the run (exit 3); or, stopped before
//                   anything could be continued (before the first checkpoint: while filling
//                   the cell), not resumable: the same command starts the run again (exit 4);
//   RunInterrupted  tests only: the run killed after a given step, its checkpoint written.
// Any other exception on one rank is a failure of that rank alone: the job is aborted.
#pragma once
#include <stdexcept>
#include <string>

namespace sbdem {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RunFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RunStopped : public std::runtime_error {
 public:
  explicit RunStopped(const std::string& what, bool resumable = true)
      : std::runtime_error(what), resumable_(resumable) {}
  bool resumable() const { return resumable_; }

 private:
  bool resumable_;
};

class RunInterrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sbdem
