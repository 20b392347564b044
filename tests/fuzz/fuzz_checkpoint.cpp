// libFuzzer target for the checkpoint reader: the bytes are written to a file and read back
// with read_checkpoint. Every input must either load or be refused with an exception that
// names the file; a crash or a sanitizer report is a bug (in our code or in how we use HDF5).
// The seeds are real checkpoints (tools/fuzz makes one with sbdem), so mutations reach deep
// into the HDF5 structures. MPI is initialised once (the reader itself is serial).
#include <mpi.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include "sbdem/io/checkpoint.hpp"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  MPI_Init(argc, argv);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/sbdem_fuzz_checkpoint_" + std::to_string(getpid()) + ".h5";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    (void)sbdem::read_checkpoint(path);
  } catch (const std::exception&) {
    // refused with a message
  }
  return 0;
}
