// HDF5 helpers shared by the io/ writers and readers (private to src/io): errors become
// std::runtime_error naming the file, the operation and HDF5's innermost message; H5Id owns
// one identifier and closes it with the matching H5?close.
#pragma once
#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace sbdem::h5 {

inline herr_t keep_innermost(unsigned n, const H5E_error2_t* err, void* data) {
  if (n == 0 && err->desc != nullptr) *static_cast<std::string*>(data) = err->desc;
  return 0;
}

[[noreturn]] inline void fail(const std::string& path, const std::string& what) {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  std::string msg = path + ": HDF5 could not " + what;
  if (!detail.empty()) msg += " (" + detail + ")";
  throw std::runtime_error(msg);
}

template <class T>
T check(T status, const std::string& path, const std::string& what) {
  if (status < 0) fail(path, what);
  return status;
}

inline void silence_errors() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

class H5Id {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Id() = default;
  H5Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Id(H5Id&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  H5Id& operator=(H5Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() { reset(); }
  hid_t get() const { return id_; }
  // Closes now; returns the HDF5 status (0 if nothing was open).
  herr_t reset() {
    const herr_t status = id_ >= 0 && closer_ != nullptr ? closer_(id_) : 0;
    id_ = -1;
    return status;
  }
  herr_t close() { return reset(); }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

}  // namespace sbdem::h5
