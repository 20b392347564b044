// The run's observables series, observables.h5, in H5MD 1.1 (written by rank 0 alone, serial
// HDF5): /h5md (version, author, creator, the units module), /parameters (the scene as run,
// version, command line) and one time-dependent H5MD element per observable,
//   /observables/NAME/{value, step, time}   value (T) float64 with its unit attribute,
//                                           step (T) int64, time (T) float64 ("s"),
// each extendible and chunked, with its own rows (an observable that is not defined yet, the
// band centre before averaging, has no row there). Rows are kept in memory by add() and
// appended to the file by flush() (open, extend, write, close: the file is whole between
// flushes, whatever happens to the process), which the caller does at checkpoints, progress
// lines and the end.
// One series across restarts: a writer opened to continue a file first drops every row past
// the checkpoint's step (written by a run that crashed or stopped after its last checkpoint),
// so the continued run adds its rows after the last one the checkpoint's state had made.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sbdem {

struct ObservableSpec {
  std::string name;         // /observables/NAME
  std::string unit;         // H5MD unit of value ("" for a pure number)
  std::string description;  // value@description
};

class ObservablesWriter {
 public:
  // Creates the file (continue_after_step < 0) or continues it, keeping rows of steps up to
  // continue_after_step (observables_append_problem() must have said "" for it). Throws
  // std::runtime_error naming the file and the operation.
  ObservablesWriter(std::string path, std::vector<ObservableSpec> specs, const std::string& author,
                    const std::vector<std::pair<std::string, std::string>>& parameters,
                    std::int64_t continue_after_step);
  // A row of observable `index` (of specs) at step, time; kept until flush().
  void add(std::size_t index, std::int64_t step, double time_s, double value);
  // The rows kept, appended to the file.
  void flush();
  const std::string& path() const { return path_; }

 private:
  struct Rows {
    std::vector<std::int64_t> step;
    std::vector<double> time_s, value;
  };
  std::string path_;
  std::vector<ObservableSpec> specs_;
  std::vector<Rows> pending_;
};

// Why the file at path cannot be continued by a writer of these observables ("" if it can).
std::string observables_append_problem(const std::string& path,
                                       const std::vector<ObservableSpec>& specs);

// Serial reader (tests, tools): one observable's rows.
struct ObservableSeries {
  std::vector<std::int64_t> step;
  std::vector<double> time_s, value;
};
ObservableSeries read_observable(const std::string& path, const std::string& name);

}  // namespace sbdem
