// Shared main for every test executable, serial (tests/test_*) and parallel (tests/mpi_*).
//
// MPI is initialised once for the whole executable; run alone, Open MPI starts as a singleton,
// so the serial tests need no mpirun. Rank 0 prints GoogleTest's normal report. The other ranks
// drop the default printer and report only their failed assertions, prefixed with the rank, on
// stderr, so a failure seen by one rank alone is not lost. The failure flag is reduced over all
// ranks, so every rank exits with the same code and mpirun's status is that of the whole test.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

// Prints failed assertions of a non-zero rank; silent otherwise.
class RankFailurePrinter final : public ::testing::EmptyTestEventListener {
 public:
  explicit RankFailurePrinter(int rank) : rank_(rank) {}

  void OnTestStart(const ::testing::TestInfo& test) override {
    test_name_ = std::string(test.test_suite_name()) + "." + test.name();
  }
  void OnTestEnd(const ::testing::TestInfo&) override { test_name_ = "(outside a test)"; }

  // Called with the UnitTest mutex held: must not call back into UnitTest (it would deadlock).
  void OnTestPartResult(const ::testing::TestPartResult& result) override {
    if (!result.failed()) return;
    std::fprintf(stderr, "[rank %d] %s: %s:%d: Failure\n%s\n", rank_, test_name_.c_str(),
                 result.file_name() != nullptr ? result.file_name() : "?", result.line_number(),
                 result.message());
    std::fflush(stderr);
  }

 private:
  int rank_;                                    // rank in MPI_COMM_WORLD
  std::string test_name_ = "(outside a test)";  // SUITE.TEST now running
};

// Started without mpirun, Open MPI runs as a singleton. Two settings cut its start-up, paid by
// every serial test, from about 0.5 s to 0.1 s: no supporting daemon (nothing here spawns), and
// only the ob1 messaging layer (no probing of network hardware one process cannot use).
// Values already in the environment win. Isolated singletons all take the same job id, so
// their session directories (where MPI-IO keeps its shared-memory files) would be one, and a
// test finishing would remove it under another running beside it (ctest -j): each process
// gets a session directory base of its own, removed after MPI_Finalize. Returns that base
// (empty when not a singleton).
std::string SpeedUpSingletonStart() {
  if (std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr)
    return {};
  setenv("OMPI_MCA_ess_singleton_isolated", "1", 0);
  setenv("OMPI_MCA_pml", "ob1", 0);
  if (std::getenv("OMPI_MCA_orte_tmpdir_base") != nullptr) return {};
  const char* tmp = std::getenv("TMPDIR");
  std::string base =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/sbdem-test-XXXXXX";
  if (mkdtemp(base.data()) == nullptr) return {};
  setenv("OMPI_MCA_orte_tmpdir_base", base.c_str(), 1);
  return base;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string session_base = SpeedUpSingletonStart();
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);

  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) {
    ::testing::TestEventListeners& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
    listeners.Append(new RankFailurePrinter(rank));
    // Only rank 0 writes a --gtest_output report; the others would overwrite the same file.
    delete listeners.Release(listeners.default_xml_generator());
  }

  const int local_failed = RUN_ALL_TESTS() != 0 ? 1 : 0;
  int any_failed = 0;
  MPI_Allreduce(&local_failed, &any_failed, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (rank == 0 && any_failed != 0 && local_failed == 0) {
    std::fprintf(stderr,
                 "[rank 0] all tests passed on rank 0 but failed on another rank "
                 "(see the [rank N] lines)\n");
  }

  MPI_Finalize();
  if (!session_base.empty()) {
    std::error_code ignored;
    std::filesystem::remove_all(session_base, ignored);
  }
  return any_failed;
}
