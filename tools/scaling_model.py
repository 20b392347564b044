#!/usr/bin/python3
"""The scaling model of docs/SCALING.md: measured partition counts and communication costs
combined into a predicted step time, strong- and weak-scaling efficiency to 4,096 ranks.

    tools/scaling_model.py measure [--build build]   # census runs + mpi_costs (minutes)
    tools/scaling_model.py model                      # tables (markdown) and docs/scaling.png

`measure` runs build/bench/partition_census on the peers' settled 37,000-sphere ring
replicated to 1e6 and 1e7 particles (strong scaling, P = 2 ... 4096) and to 2,441 and 15,625
particles per rank (weak scaling), and build/bench/mpi_costs five times on 2 ranks; the JSON
lines go to docs/scaling_data/. `model` reads them and, per decomposition and P, predicts

    T_step(P) = T_compute(max rank) + T_exchange(max rank) + T_vote(P) + T_loop(P)
                + T_rebuild(P) / R

T_compute = t_c [(1 - f) owned_max + f pairs_max / (pairs / N)]: t_c the committed 1-rank cost
per particle-step, f the pair pass' share of it, pairs counted on both ranks of a boundary.
T_exchange = peers_max alpha + 120 B max(sent, ghosts)_max beta (update_ghosts' record).
T_vote = ceil(log2 P) alpha (one all-reduce of 3 doubles per step). T_loop = c_loop 2 peers:
update_ghosts' per-step bookkeeping per peer (c_loop measured; over every rank of the
communicator, c_loop P, before commit 9c5ae6f: the last column of the efficiency table).
T_rebuild: the rebuild's collectives over all ranks (2 Alltoall, 2 Alltoallv, Allgather,
Allgatherv, 2 Allreduce) as (4 (P - 1) + 4 log2 P) alpha, every R steps. alpha, beta:
inter-node figures assumed (InfiniBand HDR class), the intra-node ones measured here.
Efficiency: strong E = t_c N / (P T_step); weak E = t_c n / T_step at n per rank.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "docs", "scaling_data")
PACKING = os.path.join(os.path.dirname(ROOT), "shared", "bench", "settled_N37000.data.gz")
RANKS = [2 ** k for k in range(1, 13)]
MAPS = ["sectors", "sector_radius", "metis"]

# Inputs (docs/SCALING.md says where each comes from).
T_C = 118.5e-9        # s per particle-step, 1 rank, 1e5-1e6 particles (README, tools/bench)
F_PAIR = 0.65         # share of the pair pass in a step (issue 30, tools/profile)
REBUILD_EVERY = 495   # steps per rebuild (validation/paper_sweep/g0.5_kn100/run.json)
ALPHA_NET = 1.5e-6    # s per message, inter-node, assumed (InfiniBand HDR class: 1-2 us)
BETA_NET = 1 / 12.5e9  # s per byte, inter-node, assumed (HDR 200 Gb/s, ~12.5 GB/s achieved)
RECORD = 120          # bytes per ghost per step (Domain::kGhostRecordBytes)


def run(cmd, out):
    print("scaling_model: " + " ".join(cmd), file=sys.stderr, flush=True)
    with open(out, "a") as f:
        subprocess.run(cmd, stdout=f, check=True)


def measure(build):
    os.makedirs(DATA, exist_ok=True)
    census = [os.path.join(build, "bench", "partition_census"), PACKING]
    ranks = " ".join(map(str, RANKS))
    for n in ("1e6", "1e7"):
        out = os.path.join(DATA, f"census_{n}.jsonl")
        open(out, "w").close()
        run(["nice", "-n", "10"] + census + ["--n", n, "--ranks", ranks], out)
    out = os.path.join(DATA, "census_weak.jsonl")
    open(out, "w").close()
    for per_rank in (2441, 15625):
        for p in RANKS:
            if per_rank * p <= 10_000_000:
                run(["nice", "-n", "10"] + census + ["--n", str(per_rank * p), "--ranks", str(p)],
                    out)
    out = os.path.join(DATA, "mpi_costs.jsonl")
    open(out, "w").close()
    for _ in range(5):
        run([os.path.join(ROOT, "tools", "mpirun"), "-np", "2",
             os.path.join(build, "bench", "mpi_costs"), "--rounds", "9", "--ms", "20"], out)


def load(name):
    path = os.path.join(DATA, name)
    if not os.path.exists(path):
        return []
    return [json.loads(line) for line in open(path) if line.strip()]


def costs():
    """Measured intra-node figures: min over all rounds (both ranks running) and median."""
    rows = load("mpi_costs.jsonl")
    by = {}
    for r in rows:
        by.setdefault((r["what"], r["bytes"]), []).append(r)
    def fig(what, b):
        rs = by[(what, b)]
        meds = sorted(r["median_s"] for r in rs)
        return {"min": min(r["min_s"] for r in rs), "median": meds[len(meds) // 2],
                "median_lo": meds[0], "median_hi": meds[-1]}
    c = {k: fig(*k) for k in by}
    alpha = c[("pingpong_one_way", 8)]["min"]
    big = c[("pingpong_one_way", 1048576)]["min"]
    beta = (big - alpha) / 1048576
    loops = [(p, c[("rank_loop", p)]["min"]) for p in (64, 512, 4096)]
    c_loop = loops[-1][1] / loops[-1][0]
    return c, {"alpha_shm": alpha, "beta_shm": beta, "vote_shm": c[("vote_allreduce_3_doubles", 24)]["min"],
               "c_loop": c_loop}


def step_time(d, k, fixed=False, loop_all=False):
    """Predicted seconds per step and its parts for one census row d; fixed: the rebuild's
    collectives over the peers only (neighbourhood collectives, docs/SCALING.md); loop_all:
    update_ghosts' loop over every rank, as before commit 9c5ae6f (now over the peers)."""
    p = d["ranks"]
    per = d.get("listed_pairs", 0) / d["n"] or 4.88
    comp = T_C * ((1 - F_PAIR) * d["owned_max"] + F_PAIR * d["pairs_max"] / per)
    exch = d["send_peers_max"] * ALPHA_NET + RECORD * max(d["sent_max"], d["ghosts_max"]) * BETA_NET
    stages = math.ceil(math.log2(p))
    vote = stages * ALPHA_NET
    loop = k["c_loop"] * (p if loop_all else 2 * d["send_peers_max"])
    if fixed:
        rebuild = (4 * d["send_peers_max"] + 4 * stages) * ALPHA_NET
    else:
        rebuild = (4 * (p - 1) + 4 * stages) * ALPHA_NET
    parts = {"compute": comp, "exchange": exch, "vote": vote, "loop": loop,
             "rebuild": rebuild / REBUILD_EVERY}
    return sum(parts.values()), parts


def best(rows, n, p, k, fixed=False):
    """The fastest feasible map for (n, p): (map, time, parts, row)."""
    out = None
    for d in rows:
        if d["ranks"] != p or d["n"] != n or not d["feasible"]:
            continue
        t, parts = step_time(d, k, fixed)
        if out is None or t < out[1]:
            out = (d["map"], t, parts, d)
    return out


def strong_table(rows, k, fixed=False):
    ns = sorted({d["n"] for d in rows})
    lines = ["| N | P | map | owned/rank | max/mean pairs | ghosts/owned | peers max |"
             " compute us | exchange us | vote us | O(P) loop + rebuild us | efficiency |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n in ns:
        for p in RANKS:
            b = best(rows, n, p, k, fixed)
            if b is None:
                continue
            m, t, parts, d = b
            e = T_C * n / (p * t)
            lines.append(
                f"| {n:.2g} | {p} | {m} | {d['owned_mean']:.0f} | {d['pairs_max'] / d['pairs_mean']:.3f}"
                f" | {d['ghosts_mean'] / d['owned_mean']:.2f} | {d['send_peers_max']:.0f}"
                f" | {1e6 * parts['compute']:.1f} | {1e6 * parts['exchange']:.1f}"
                f" | {1e6 * parts['vote']:.1f} | {1e6 * (parts['loop'] + parts['rebuild']):.1f}"
                f" | {100 * e:.0f} % |")
    return "\n".join(lines)


def key_table(rows, k):
    """Efficiency per map at 64, 512 and 4,096 ranks, code as is / with the O(P) fixes."""
    lines = ["| N | P | sectors | sector x radius | METIS | best, as is | best, rebuild fixed |"
             " best, loop over all ranks |",
             "|---|---|---|---|---|---|---|---|"]
    for n in sorted({d["n"] for d in rows}):
        for p in (64, 512, 4096):
            cells = []
            for m in MAPS:
                d = [d for d in rows if d["n"] == n and d["ranks"] == p and d["map"] == m][0]
                if not d["feasible"]:
                    cells.append("infeasible")
                    continue
                e0 = T_C * n / (p * step_time(d, k)[0])
                e1 = T_C * n / (p * step_time(d, k, True)[0])
                cells.append(f"{100 * e0:.0f} / {100 * e1:.0f} %")
            b0, b1 = best(rows, n, p, k), best(rows, n, p, k, True)
            cells.append(f"{100 * T_C * n / (p * b0[1]):.0f} % ({b0[0]})")
            cells.append(f"{100 * T_C * n / (p * b1[1]):.0f} % ({b1[0]})")
            t_old = min(step_time(d, k, loop_all=True)[0] for d in rows
                        if d["n"] == n and d["ranks"] == p and d["feasible"])
            cells.append(f"{100 * T_C * n / (p * t_old):.0f} %")
            lines.append(f"| {n:.0e} | {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def efficiency_series(rows, n, k, fixed=False, per_map=None):
    xs, es = [], []
    for p in RANKS:
        cands = [d for d in rows if d["ranks"] == p and d["n"] == n and d["feasible"]
                 and (per_map is None or d["map"] == per_map)]
        if not cands:
            continue
        t = min(step_time(d, k, fixed)[0] for d in cands)
        xs.append(p), es.append(T_C * n / (p * t))
    return xs, es


def weak_series(rows, per_rank, k, fixed=False):
    xs, es = [], []
    for p in RANKS:
        cands = [d for d in rows if d["ranks"] == p and abs(d["n"] / (p * per_rank) - 1) < 0.03
                 and d["feasible"]]
        if cands:
            t = min(step_time(d, k, fixed)[0] for d in cands)
            xs.append(p), es.append(T_C * cands[0]["n"] / (p * t))
    return xs, es


def plot(strong, weak, k, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    colors = dict(zip(sorted({d["n"] for d in strong}), ("C0", "C1")))
    for n in sorted(colors):
        for m, style in (("sectors", "s"), ("sector_radius", "^"), ("metis", "o")):
            xs, es = efficiency_series(strong, n, k, per_map=m)
            ax[0].plot(xs, es, style, color=colors[n], ms=4, alpha=0.6)
        xs, es = efficiency_series(strong, n, k)
        ax[0].plot(xs, es, "-", color=colors[n], label=f"N = {n:.0e}: best map, code as is")
        xs, es = efficiency_series(strong, n, k, fixed=True)
        ax[0].plot(xs, es, "--", color=colors[n], label=f"N = {n:.0e}: rebuild over peers only")
    ax[0].set_title("strong scaling (markers: s sectors, ^ sector x radius, o METIS)", fontsize=9)
    for per_rank, c in ((2441, "C2"), (15625, "C3")):
        xs, es = weak_series(weak, per_rank, k)
        ax[1].plot(xs, es, "-o", ms=3, color=c, label=f"{per_rank} per rank: code as is")
        xs, es = weak_series(weak, per_rank, k, fixed=True)
        ax[1].plot(xs, es, "--", color=c, label=f"{per_rank} per rank: rebuild over peers only")
    ax[1].set_title("weak scaling (fixed particles per rank)", fontsize=9)
    for a in ax:
        a.set_xscale("log", base=2)
        a.set_xlabel("ranks P")
        a.set_ylabel("predicted parallel efficiency")
        a.set_ylim(0, 1.05)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("sbdem scaling model: partition counts of the ring (measured), t_c = 118.5 ns "
                 "(1 rank), inter-node alpha 1.5 us, 12.5 GB/s (assumed)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def model():
    c, k = costs()
    strong = load("census_1e6.jsonl") + load("census_1e7.jsonl")
    weak = load("census_weak.jsonl")
    print("## measured intra-node costs (min over rounds / median of medians [range])")
    for (what, b), f in sorted(c.items()):
        print(f"- {what} {b}: min {1e6 * f['min']:.2f} us, median {1e6 * f['median']:.1f} us"
              f" [{1e6 * f['median_lo']:.1f}, {1e6 * f['median_hi']:.1f}]")
    print(f"- fit: alpha_shm {1e6 * k['alpha_shm']:.2f} us, 1/beta_shm "
          f"{1e-9 / k['beta_shm']:.1f} GB/s, c_loop {1e9 * k['c_loop']:.1f} ns per rank")
    print("\n## efficiency at 64, 512, 4096 ranks (as is / rebuild fixed)\n" + key_table(strong, k))
    print("\n## strong scaling, code as is\n" + strong_table(strong, k))
    print("\n## strong scaling, rebuild collectives over the peers\n"
          + strong_table(strong, k, fixed=True))
    for per_rank in (2441, 15625):
        for fixed in (False, True):
            xs, es = weak_series(weak, per_rank, k, fixed)
            print(f"\nweak {per_rank}/rank fixed={fixed}: "
                  + ", ".join(f"{p}: {100 * e:.0f} %" for p, e in zip(xs, es)))
    plot(strong, weak, k, os.path.join(ROOT, "docs", "scaling.png"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["measure", "model"])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    a = ap.parse_args()
    measure(a.build) if a.what == "measure" else model()


if __name__ == "__main__":
    main()
