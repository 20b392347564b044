"""The status table of `tools/sweep --status`: the state of every point from its directory.
"""
from __future__ import annotations

from collections import Counter

from .sweep_runs import fmt_value, read_json
from .sweep_file import SHORT


# ---------------------------------------------------------------------------- status table

def status_table(sweep):
    keys = []
    for p in sweep.points:
        for k in p.own_keys:
            if k not in keys:
                keys.append(k)
    header = ["point", "state"] + [SHORT.get(k, k) for k in keys] + ["particles", "steps", "wall s", "note"]
    rows = []
    counts = Counter()
    for p in sweep.points:
        st, detail = sweep.state(p)
        counts[st] += 1
        j = read_json(p.dir / "run.json") if st in ("done", "changed") else None
        row = [p.name, st] + [fmt_value(p.overrides.get(k, "")) for k in keys]
        row += [str(j.get("particles", "")) if j else "", str(j.get("steps", "")) if j else "",
                f"{j.get('wall_seconds', 0):.0f}" if j else "", detail]
        rows.append(row)
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    for g in sweep.groups:
        st = "done" if g.complete() else ("running" if g.lock.held_elsewhere() else
                                          ("failed" if g.failed() else "pending"))
        out.append(f"preparation {g.name}: {st} (points {', '.join(p.name for p in g.points)})")
    summary = ", ".join(f"{counts[s]} {s}" for s in ("done", "running", "failed", "interrupted", "pending", "changed")
                        if counts[s])
    out.append(f"{sweep.name}: {len(sweep.points)} points: {summary}  ({sweep.out})")
    if counts["interrupted"]:
        out.append("interrupted points continue from their checkpoints with --run, or under Slurm with "
                   f"--resubmit SCRIPT (sbatch of those array tasks)")
    if counts["failed"]:
        out.append("failed points are not run again by --run or --resubmit; add --retry-failed to run them afresh")
    return "\n".join(out), counts
