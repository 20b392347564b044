// mpi_costs: the communication costs of the scaling model (docs/SCALING.md), on 2 ranks:
//   pingpong  rank 0 sends S bytes, rank 1 returns them: one-way time = half a round trip
//   exchange  both ranks Irecv + Isend S bytes to each other and Waitall, the pattern of
//             Domain::update_ghosts with one peer: time per exchange
//   vote      MPI_Allreduce of 3 doubles (MPI_MAX), the per-step rebuild vote of
//             Simulation::step: time per call
//   rank_loop Domain::update_ghosts' bookkeeping over all P ranks of the communicator (two
//             vectors of P buffers, each sized, two peers with data): its cost per step at
//             P = 64, 512, 4096, no messages (the O(P) part of a step)
// Each figure is measured in --rounds rounds (default 7) of enough repetitions to last about
// --ms milliseconds (default 40); one JSON line per figure with the median, min and max of
// the rounds (seconds). Short on purpose: the development machine has 2 busy cores.
//
//   tools/mpirun -np 2 build/bench/mpi_costs [--rounds R] [--ms T]
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

int rank_ = 0;

struct Stats {
  double median, lo, hi;
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v.front(), v.back()};
}

// Seconds per call of f, rounds times, each round `reps` calls (agreed from a trial round).
template <class F>
Stats time_calls(F f, int rounds, double round_s) {
  int reps = 1;
  for (;;) {  // grow reps until one round lasts round_s (rank 0 decides)
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    for (int i = 0; i < reps; ++i) f();
    double dt = MPI_Wtime() - t0;
    MPI_Bcast(&dt, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (dt >= 0.25 * round_s || reps >= (1 << 24)) {
      reps = std::max(1, static_cast<int>(reps * round_s / std::max(dt, 1e-9)));
      break;
    }
    reps *= 4;
  }
  std::vector<double> per;
  for (int r = 0; r < rounds; ++r) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    for (int i = 0; i < reps; ++i) f();
    double dt = (MPI_Wtime() - t0) / reps;
    MPI_Bcast(&dt, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    per.push_back(dt);
  }
  return stats(per);
}

void print(const char* what, long bytes, Stats s) {
  if (rank_ == 0)
    std::printf(
        "{\"what\": \"%s\", \"bytes\": %ld, \"median_s\": %.4g, \"min_s\": %.4g, "
        "\"max_s\": %.4g}\n",
        what, bytes, s.median, s.lo, s.hi);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int rounds = 7;
  double ms = 40.0;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--rounds") == 0) rounds = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--ms") == 0) ms = std::atof(argv[i + 1]);
  }
  if (size != 2) {
    if (rank_ == 0) std::fprintf(stderr, "mpi_costs: run on 2 ranks\n");
    MPI_Finalize();
    return 2;
  }
  const int peer = 1 - rank_;
  const double round_s = 1e-3 * ms;
  for (long bytes : {8L, 1024L, 16384L, 131072L, 1048576L}) {
    std::vector<unsigned char> out(bytes, 1), in(bytes);
    const Stats pp = time_calls(
        [&] {
          if (rank_ == 0) {
            MPI_Send(out.data(), bytes, MPI_BYTE, peer, 1, MPI_COMM_WORLD);
            MPI_Recv(in.data(), bytes, MPI_BYTE, peer, 1, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
          } else {
            MPI_Recv(in.data(), bytes, MPI_BYTE, peer, 1, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            MPI_Send(out.data(), bytes, MPI_BYTE, peer, 1, MPI_COMM_WORLD);
          }
        },
        rounds, round_s);
    print("pingpong_one_way", bytes, {0.5 * pp.median, 0.5 * pp.lo, 0.5 * pp.hi});
    print("exchange", bytes,
          time_calls(
              [&] {
                MPI_Request req[2];
                MPI_Irecv(in.data(), bytes, MPI_BYTE, peer, 7, MPI_COMM_WORLD, &req[0]);
                MPI_Isend(out.data(), bytes, MPI_BYTE, peer, 7, MPI_COMM_WORLD, &req[1]);
                MPI_Waitall(2, req, MPI_STATUSES_IGNORE);
              },
              rounds, round_s));
  }
  double v[3] = {0.0, 1.0, 2.0};
  print("vote_allreduce_3_doubles", 24,
        time_calls([&] { MPI_Allreduce(MPI_IN_PLACE, v, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD); },
                   rounds, round_s));
  for (long p : {64L, 512L, 4096L}) {
    std::vector<int> count(p, 0);
    count[1] = count[p - 1] = 100;
    print("rank_loop", p,
          time_calls(
              [&] {
                std::vector<std::vector<unsigned char>> out(p), in(p);
                for (long q = 0; q < p; ++q) in[q].resize(count[q] * 120);
                for (long q = 0; q < p; ++q) out[q].resize(count[q] * 120);
                long sum = 0;
                for (long q = 0; q < p; ++q) sum += in[q].size() + out[q].size();
                if (sum == 1) std::printf("?");
              },
              rounds, round_s));
  }
  MPI_Finalize();
  return 0;
}
