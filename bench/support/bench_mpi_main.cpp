// Shared main for the Google Benchmark executables: MPI_Init, run, MPI_Finalize.
//
// Every rank runs the benchmarks; rank 0 alone reports. The other ranks get a reporter that
// prints nothing and lose any --benchmark_out option, so they do not overwrite rank 0's file.
// Google Benchmark picks the iteration count from each rank's own timings, so a benchmark whose
// body calls MPI collectives must fix it (->Iterations(n)) or every rank may run a different
// number of iterations and deadlock; time such bodies with ->UseManualTime() and the maximum
// over ranks (MPI_Allreduce with MPI_MAX) to report the slowest rank.
#include <benchmark/benchmark.h>
#include <mpi.h>

#include <string_view>
#include <vector>

namespace {

// Swallows all output on ranks other than 0.
class NullReporter final : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>&) override {}
};

// argv without the --benchmark_out* options.
std::vector<char*> WithoutOutputFile(int argc, char** argv) {
  std::vector<char*> kept;
  for (int i = 0; i < argc; ++i) {
    if (std::string_view(argv[i]).starts_with("--benchmark_out")) continue;
    kept.push_back(argv[i]);
  }
  kept.push_back(nullptr);
  return kept;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);

  std::vector<char*> args =
      rank == 0 ? std::vector<char*>(argv, argv + argc + 1) : WithoutOutputFile(argc, argv);
  int nargs = static_cast<int>(args.size()) - 1;
  benchmark::Initialize(&nargs, args.data());
  if (benchmark::ReportUnrecognizedArguments(nargs, args.data())) {
    MPI_Finalize();
    return 1;
  }

  if (rank == 0) {
    benchmark::RunSpecifiedBenchmarks();
  } else {
    NullReporter silent;
    benchmark::RunSpecifiedBenchmarks(&silent);
  }
  benchmark::Shutdown();
  MPI_Finalize();
  return 0;
}
