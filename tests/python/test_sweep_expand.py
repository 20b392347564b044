#!/usr/bin/python3
"""tools/sweep without running sbdem: sweep-file expansion (grid and points, names, overrides,
cadences in degrees), geometry groups for shared packings, the scene files written, sweep-file
errors, the TOML writer, and the Slurm script. Run by tests/scripts/sweep_tiny.sh.
"""
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from sbdem_tools import sweep as sw  # noqa: E402
from sbdem_tools import sweep_slurm  # noqa: E402
from sbdem_tools import tomlio  # noqa: E402

CELL = ROOT / "tests" / "data" / "sweep_tiny_cell.toml"


class Base(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def sweep(self, text, **kw):
        f = self.dir / "s.toml"
        f.write_text(f'[sweep]\nbase = "{CELL}"\nout = "{self.dir / "out"}"\n' + text)
        kw.setdefault("sbdem", str(self.dir / "no-sbdem"))  # nothing is run
        return sw.Sweep(f, **kw)


class Expansion(Base):
    def test_grid_product_and_names(self):
        s = self.sweep('[grid]\n"gravity.g" = [1.0, 10.0]\n"material.stiffness" = [100.0, 1000.0, 1e4]\n')
        self.assertEqual(len(s.points), 6)
        names = [p.name for p in s.points]
        self.assertIn("g10_kn1000", names)
        self.assertIn("g1_kn10000", names)
        self.assertEqual(len(set(names)), 6)

    def test_points_and_canonical_name_order(self):
        s = self.sweep('[[point]]\n"material.stiffness" = 1000\n"geometry.rotation_hz" = 0.01\n"gravity.g" = 10\n'
                       '[[point]]\nname = "my point!"\n"gravity.g" = 5\n')
        self.assertEqual([p.name for p in s.points], ["g10_kn1000_f0.01", "my-point-"])
        self.assertEqual(s.points[0].overrides["material.stiffness"], 1000)

    def test_set_and_cadence_in_degrees(self):
        s = self.sweep('averaging_interval_degrees = 0.5\nsnapshot_interval_degrees = 9.0\n'
                       '[set]\n"time.rotation_degrees" = 40.0\n'
                       '[[point]]\n"geometry.rotation_hz" = 0.1\n[[point]]\n"geometry.rotation_hz" = 2.0\n')
        a, b = s.points
        self.assertEqual(a.overrides["time.rotation_degrees"], 40.0)
        self.assertAlmostEqual(a.overrides["averaging.interval"], 0.5 / 36.0, places=6)
        self.assertAlmostEqual(a.overrides["output.snapshot_interval"], 0.25, places=6)
        self.assertAlmostEqual(b.overrides["averaging.interval"], 0.5 / 720.0, places=8)
        self.assertNotIn("output.checkpoint_interval", a.overrides)

    def test_errors(self):
        bad = {
            '[[point]]\n"gravity.g" = 1\n[[point]]\n"gravity.g" = 1\n': "both named",
            '[grid]\n"gravity.g" = []\n': "non-empty list",
            '[[point]]\ngravity = 1\n': "section.key",
            '': "no points",
            'colour = "red"\n[[point]]\n"gravity.g" = 1\n': "unknown key",
        }
        for text, msg in bad.items():
            with self.subTest(text=text):
                with self.assertRaises(sw.SweepError) as e:
                    self.sweep(text)
                self.assertIn(msg, str(e.exception))
        f = self.dir / "t.toml"
        f.write_text('[sweep]\nbase = "missing.toml"\n[[point]]\n"gravity.g" = 1\n')
        with self.assertRaises(sw.SweepError) as e:
            sw.Sweep(f)
        self.assertIn("no such scene file", str(e.exception))


class Replicas(Base):
    """replicas = N: N independent fills of a point (issue 26 item 4): NAME_r1..NAME_rN with
    scene.seed = S + i - 1, each its own packing, in the Slurm array like any point."""

    def test_point_replicas_and_seeds(self):
        s = self.sweep('[[point]]\n"gravity.g" = 10.0\nreplicas = 3\n[[point]]\n"gravity.g" = 5.0\n')
        self.assertEqual([p.name for p in s.points], ["g10_r1", "g10_r2", "g10_r3", "g5"])
        self.assertEqual([p.overrides.get("scene.seed") for p in s.points], [3, 4, 5, None])  # the cell's seed 3
        self.assertEqual(s.points[1].replica, {"replica": 2, "replicas": 3, "replica_group": "g10", "seed": 4})
        self.assertIsNone(s.points[3].replica)
        s.prepare_dirs(estimate=False)
        info = json.loads((s.points[2].dir / "point.json").read_text())
        self.assertEqual((info["replica"], info["replicas"], info["replica_group"], info["seed"]), (3, 3, "g10", 5))
        scene = tomllib.loads((s.points[2].dir / "scene.toml").read_text())
        self.assertEqual(scene["scene"]["seed"], 5)
        self.assertIn("seed", sw.status_table(s)[0].splitlines()[0].split())

    def test_sweep_default_grid_and_own_seed(self):
        s = self.sweep('replicas = 2\n[grid]\n"gravity.g" = [1.0, 2.0]\n'
                       '[[point]]\nname = "solo"\nreplicas = 1\n"gravity.g" = 3.0\n'
                       '[[point]]\nname = "mine"\n"scene.seed" = 40\n"gravity.g" = 4.0\n')
        self.assertEqual([p.name for p in s.points], ["g1_r1", "g1_r2", "g2_r1", "g2_r2", "solo", "mine_r1", "mine_r2"])
        self.assertEqual([p.overrides.get("scene.seed") for p in s.points[-2:]], [40, 41])
        # each replica its own packing; the same replica of other points shares one
        s._packing_supported = True
        s.plan_groups()
        by = {p.name: p.group.name for p in s.points}
        self.assertEqual(by["g1_r1"], by["g2_r1"])
        self.assertNotEqual(by["g1_r1"], by["g1_r2"])
        # the Slurm array holds every replica
        s.prepare_dirs(estimate=False)
        f = self.dir / "job.sbatch"
        sw.slurm_script(s, f, ROOT / "tools" / "sweep")
        text = f.read_text()
        self.assertIn("#SBATCH --array=0-6\n", text)
        self.assertIn("  g2_r2\n", text)

    def test_bad_replicas(self):
        for bad in ("0", '"two"', "1.5", "true"):
            with self.subTest(bad=bad):
                with self.assertRaises(sw.SweepError) as e:
                    self.sweep(f'[[point]]\n"gravity.g" = 1.0\nreplicas = {bad}\n')
                self.assertIn("replicas", str(e.exception))
        with self.assertRaises(sw.SweepError):
            self.sweep('replicas = -1\n[[point]]\n"gravity.g" = 1.0\n')


class PackingFrom(Base):
    """packing_from = NAME: a point starts from another point's prepared.h5 (a fill that cannot
    fall into soft contacts under strong gravity re-settles a settled bed instead), and waits
    for that point."""

    def test_packing_from_another_point(self):
        s = self.sweep('share_packing = false\n[[point]]\nname = "base"\n"gravity.g" = 10.0\n'
                       '[[point]]\nname = "strong"\n"gravity.g" = 50.0\npacking_from = "base"\n')
        base, strong = s.points
        self.assertEqual(strong.packing_from, "base")
        self.assertNotIn("packing_from", strong.overrides)
        ov = s.point_overrides(strong)
        self.assertEqual(ov["preparation.packing"], os.path.join("..", "base", "prepared.h5"))
        self.assertNotIn("preparation.packing", s.point_overrides(strong, with_packing=False))
        self.assertNotIn("preparation.packing", s.point_overrides(base))
        runner = sw.Queue(s, jobs=1)
        self.assertFalse(runner._ready(strong, []))  # base has not run
        self.assertTrue(runner._ready(base, []))


class Groups(Base):
    def test_points_share_a_geometry_unless_it_differs(self):
        s = self.sweep('[[point]]\n"gravity.g" = 1.0\n"geometry.rotation_hz" = 0.2\n'
                       '[[point]]\n"gravity.g" = 10.0\n"material.stiffness" = 1000.0\n'
                       '[[point]]\n"gravity.g" = 10.0\n'
                       '[[point]]\n"gravity.g" = 10.0\n"geometry.rotation_hz" = 0.5\n'
                       '[[point]]\n"gravity.g" = 10.0\n"geometry.fill_height" = 0.009\n')
        s._packing_supported = True
        s.plan_groups()
        self.assertEqual(len(s.groups), 2)
        base = next(g for g in s.groups if g.name == "prep_base")
        self.assertEqual(len(base.points), 4)
        # settled with the most common g and k_n of its points
        self.assertEqual(base.overrides["gravity.g"], 10.0)
        other = next(g for g in s.groups if g is not base)
        self.assertEqual(other.name, "prep_H0.009")
        self.assertEqual(other.overrides["geometry.fill_height"], 0.009)

    def test_no_sharing_when_unsupported_or_off(self):
        s = self.sweep('[[point]]\n"gravity.g" = 1.0\n[[point]]\n"gravity.g" = 2.0\n')
        s.plan_groups()  # sbdem not there: cannot tell it reads packings
        self.assertEqual(s.groups, [])
        s = self.sweep('share_packing = false\n[[point]]\n"gravity.g" = 1.0\n')
        s._packing_supported = True
        s.plan_groups()
        self.assertEqual(s.groups, [])

    def test_directories_and_scene_files(self):
        s = self.sweep('[set]\n"time.steps" = 100\n[[point]]\n"gravity.g" = 2.5\n"material.stiffness" = 300.0\n'
                       '[[point]]\n"gravity.g" = 7.0\n')
        s._packing_supported = True
        s.prepare_dirs(estimate=False)
        p = s.points[0]
        scene = tomllib.loads((p.dir / "scene.toml").read_text())
        self.assertEqual(scene["gravity"]["g"], 2.5)
        self.assertEqual(scene["material"]["stiffness"], 300.0)
        self.assertEqual(scene["time"]["steps"], 100)
        self.assertEqual(scene["geometry"]["r_inner"], 0.010)  # from the base scene
        self.assertEqual(scene["preparation"]["packing"], "../_prepared/prep_base/prepared.h5")
        info = json.loads((p.dir / "point.json").read_text())
        self.assertEqual(info["overrides"], {"time.steps": 100, "gravity.g": 2.5, "material.stiffness": 300.0})
        self.assertEqual(info["varied"], {"gravity.g": 2.5, "material.stiffness": 300.0})
        prep = tomllib.loads((s.out / "_prepared" / "prep_base" / "scene.toml").read_text())
        self.assertEqual(prep["time"]["steps"], 1)
        self.assertNotIn("averaging", prep)
        self.assertNotIn("packing", prep.get("preparation", {}))
        self.assertEqual(json.loads((s.out / "sweep.json").read_text())["points"], [p.name for p in s.points])
        # status: all pending, nothing written by --status
        text, counts = sw.status_table(s)
        self.assertEqual(counts["pending"], 2)
        # a finished point whose overrides change is 'changed', not rerun
        (p.dir / "run.json").write_text(json.dumps({"steps": 1, "parameters": {}}))
        self.assertEqual(s.state(p)[0], "done")
        s2 = self.sweep('[set]\n"time.steps" = 200\n[[point]]\n"gravity.g" = 2.5\n"material.stiffness" = 300.0\n')
        self.assertEqual(s2.state(s2.points[0])[0], "changed")

    def test_slurm_script(self):
        s = self.sweep('ranks = 2\n[slurm]\ntime = "1:00:00"\npartition = "short"\nsbatch = ["--mem=1G"]\n'
                       '[grid]\n"gravity.g" = [1.0, 2.0, 3.0]\n')
        s.prepare_dirs(estimate=False)
        f = self.dir / "job.sbatch"
        sw.slurm_script(s, f, ROOT / "tools" / "sweep")
        text = f.read_text()
        for line in ("#SBATCH --array=0-2", "#SBATCH --ntasks=2", "#SBATCH --time=1:00:00",
                     "#SBATCH --partition=short", "#SBATCH --mem=1G"):
            self.assertIn(line + "\n", text)
        self.assertIn("--point", text)
        self.assertTrue(os.access(f, os.X_OK))
        subprocess.run(["bash", "-n", str(f)], check=True)


class SlurmAndStops(Base):
    """Launchers, the Slurm keys, and how a finished attempt is classified (issue 17)."""

    def test_launch_command_and_stop_signal(self):
        import signal
        self.assertEqual(sw.launch_command("srun", 16), ["srun", "--ntasks=16"])
        self.assertEqual(sw.launch_command("srun --mpi=pmix", 4), ["srun", "--mpi=pmix", "--ntasks=4"])
        self.assertEqual(sw.launch_command("/usr/bin/mpirun --bind-to core", 2),
                         ["/usr/bin/mpirun", "--bind-to", "core", "-np", "2"])
        self.assertEqual(sw.launch_command(str(ROOT / "tools" / "mpirun"), 3)[-2:], ["-np", "3"])
        self.assertEqual(sw.stop_signal_for("mpirun"), signal.SIGUSR1)
        self.assertEqual(sw.stop_signal_for("/opt/openmpi/bin/mpiexec"), signal.SIGUSR1)
        self.assertEqual(sw.stop_signal_for("srun --mpi=pmix"), signal.SIGUSR1)  # srun kills its step on SIGTERM
        self.assertEqual(sw.stop_signal_for("/opt/site/bin/launch"), signal.SIGTERM)
        self.assertEqual(sw.stop_signal_for(str(ROOT / "tools" / "mpirun")), signal.SIGUSR1)  # it forwards both

    def test_slurm_keys(self):
        s = self.sweep('ranks = 4\n[slurm]\nmpirun = "srun"\nthrottle = 2\nsignal_seconds = 120\nnodes = 2\n'
                       'setup = ["module load openmpi", "export OMP_NUM_THREADS=1"]\nmax_requeues = 3\n'
                       '[grid]\n"gravity.g" = [1.0, 2.0, 3.0, 4.0]\n')
        s.prepare_dirs(estimate=False)
        f = self.dir / "job.sbatch"
        sw.slurm_script(s, f, ROOT / "tools" / "sweep")
        text = f.read_text()
        for line in ("#SBATCH --array=0-3%2", "#SBATCH --nodes=2", "#SBATCH --ntasks=4",
                     "#SBATCH --signal=B:TERM@120", "#SBATCH --requeue", "#SBATCH --open-mode=append",
                     "module load openmpi", "export OMP_NUM_THREADS=1"):
            self.assertIn(line + "\n", text)
        self.assertIn("--mpirun srun --point", text)
        self.assertLess(text.index("module load openmpi"), text.index("exec "))
        subprocess.run(["bash", "-n", str(f)], check=True)
        s2 = self.sweep('[slurm]\nrequeue = false\nsignal_seconds = 0\n[[point]]\n"gravity.g" = 1.0\n')
        s2.prepare_dirs(estimate=False)
        sw.slurm_script(s2, f, ROOT / "tools" / "sweep")
        text = f.read_text()
        self.assertIn("#SBATCH --no-requeue\n", text)
        self.assertNotIn("--signal", text)
        for bad in ('throttle = "4"', 'signal_seconds = -1', 'setup = "module load x"', 'requeue = 1',
                    'nodez = 2'):
            s3 = self.sweep(f'[slurm]\n{bad}\n[[point]]\n"gravity.g" = 1.0\n')
            with self.assertRaises(sw.SweepError, msg=bad):
                sw.slurm_script(s3, f, ROOT / "tools" / "sweep")

    def test_slurm_time_and_wall_limit_backstop(self):
        self.assertEqual(sw.parse_slurm_time("0:45"), 45)
        self.assertEqual(sw.parse_slurm_time("1:02:03"), 3723)
        self.assertEqual(sw.parse_slurm_time("2-00:00:10"), 2 * 86400 + 10)
        self.assertIsNone(sw.parse_slurm_time("UNLIMITED"))
        s = self.sweep('[slurm]\nsignal_seconds = 60\n[[point]]\n"gravity.g" = 1.0\n')
        old = os.environ.pop("SLURM_JOB_ID", None)
        try:
            self.assertEqual(sw.wall_limit_args(s, {}), [])  # not under Slurm
            os.environ["SLURM_JOB_ID"] = "12345"
            real = sweep_slurm.slurm_seconds_left  # wall_limit_args asks it there
            sweep_slurm.slurm_seconds_left = lambda job: 600
            self.assertEqual(sw.wall_limit_args(s, {}), ["--set", "output.wall_limit=540"])
            self.assertEqual(sw.wall_limit_args(s, {"output.wall_limit": 100.0}), [])  # the scene's is shorter
            sweep_slurm.slurm_seconds_left = lambda job: 30
            self.assertEqual(sw.wall_limit_args(s, {}), [])  # less left than the margin: the signal's job
            sweep_slurm.slurm_seconds_left = real
        finally:
            os.environ.pop("SLURM_JOB_ID", None)
            if old is not None:
                os.environ["SLURM_JOB_ID"] = old

    def test_array_spec_and_resubmit(self):
        self.assertEqual(sw.array_spec(range(5)), "0-4")
        self.assertEqual(sw.array_spec([3, 1], 2), "1,3%2")
        self.assertEqual(sw.array_spec([2]), "2")
        s = self.sweep('[slurm]\nthrottle = 1\n[grid]\n"gravity.g" = [1.0, 2.0, 3.0]\n')
        s.prepare_dirs(estimate=False)
        (s.points[1].dir / "run.json").write_text(json.dumps({"steps": 1, "parameters": {}}))
        cmd = sw.resubmit(s, self.dir / "job.sbatch", dry_run=True)
        self.assertEqual(cmd, ["sbatch", "--array=0,2%1", str(self.dir / "job.sbatch")])

    def test_outcome_of_an_attempt(self):
        import time
        d = self.dir / "pt"
        d.mkdir()
        t0 = time.time()
        self.assertEqual(sw.outcome(d, 1, t0), "failed")
        stopped = {"steps": 10, "parameters": {}, "completed": False, "stopped": "stopped by SIGTERM",
                   "resumable": True, "exit_status": 3}
        (d / "run.json").write_text(json.dumps(stopped))
        self.assertEqual(sw.outcome(d, 3, t0), "failed")  # no checkpoint to continue from
        (d / "checkpoint.h5").write_bytes(b"")
        self.assertEqual(sw.outcome(d, 3, t0), "interrupted")
        self.assertEqual(sw.outcome(d, 1, t0), "interrupted")  # mpirun's own status after SIGTERM
        self.assertEqual(sw.outcome(d, 2, t0), "failed")  # bad input is never resumable
        self.assertEqual(sw.outcome(d, -9, t0), "failed")
        self.assertEqual(sw.outcome(d, 3, t0 + 100), "failed")  # a run.json of an earlier attempt
        (d / "run.json").write_text(json.dumps({"steps": 10, "parameters": {}, "completed": True}))
        self.assertEqual(sw.outcome(d, 0, t0), "done")
        # the state a Slurm task or --status reads back
        s = self.sweep('[[point]]\n"gravity.g" = 1.0\n')
        s.prepare_dirs(estimate=False)
        p = s.points[0]
        (p.dir / "attempt.json").write_text(json.dumps({"exit_code": 3, "outcome": "interrupted"}))
        self.assertEqual(s.state(p)[0], "interrupted")
        (p.dir / "attempt.json").write_text(json.dumps({"exit_code": 1, "outcome": "failed"}))
        self.assertEqual(s.state(p)[0], "failed")


class FailedPoints(Base):
    """A run that failed (run.json "failed", exit 1: the overlap guard) keeps a checkpoint, its
    last good state: it is failed, not interrupted, whatever the launcher returned (issue 31)."""

    FAILED = {"steps": 26, "parameters": {}, "completed": False,
              "failed": "step 26: an overlap of 28.7 % of the mean diameter exceeds the limit of 25 %",
              "last_good_checkpoint": {"file": "checkpoint.h5", "step": 0}, "resumable": False, "exit_status": 1}

    def test_outcome_and_state_from_run_json(self):
        import time
        s = self.sweep('[[point]]\n"gravity.g" = 1e4\n[[point]]\n"gravity.g" = 10.0\n')
        s.prepare_dirs(estimate=False)
        p, q = s.points
        t0 = time.time()
        (p.dir / "run.json").write_text(json.dumps(self.FAILED))
        (p.dir / "checkpoint.h5").write_bytes(b"")
        self.assertEqual(sw.run_says(p.dir)[0], "failed")
        self.assertFalse(sw.stopped_resumably(p.dir))
        for rc in (1, 3, 0):
            self.assertEqual(sw.outcome(p.dir, rc, t0), "failed", rc)
        # an attempt.json of the old tools that called it interrupted: run.json's words win
        (p.dir / "attempt.json").write_text(json.dumps({"exit_code": 1, "outcome": "interrupted",
                                                       "started": sw.now_iso()}))
        st, detail = s.state(p)
        self.assertEqual(st, "failed")
        self.assertIn("overlap", detail)
        text, counts = sw.status_table(s)
        self.assertEqual(counts["failed"], 1)
        self.assertIn("1 failed", text)
        self.assertIn("--retry-failed", text)
        # a failed point is never requeued and not resubmitted unless asked
        self.assertIn("not requeued", sw.requeue_this_task(s, p.name, p.dir))
        (s.out / "job.sbatch").write_text("")
        cmd = sw.resubmit(s, s.out / "job.sbatch", dry_run=True)
        self.assertEqual(cmd[1], "--array=1")
        cmd = sw.resubmit(s, s.out / "job.sbatch", dry_run=True, retry_failed=True)
        self.assertEqual(cmd[1:3], ["--array=0-1", "--export=ALL,SBDEM_SWEEP_RETRY_FAILED=1"])
        # the sweep file now asks for another scene for the failed point: it is to run again
        s2 = self.sweep('[[point]]\nname = "%s"\n"gravity.g" = 1e4\n"material.stiffness" = 1e5\n' % p.name)
        a = json.loads((p.dir / "attempt.json").read_text())
        a["physics_sha256"] = s.physics_digest(p)
        (p.dir / "attempt.json").write_text(json.dumps(a))
        self.assertEqual(s.state(p)[0], "failed")
        self.assertEqual(s2.state(s2.points[0])[0], "pending")

    def test_resumable_run_json_still_interrupted(self):
        import time
        d = self.dir / "pt"
        d.mkdir()
        t0 = time.time()
        (d / "checkpoint.h5").write_bytes(b"")
        old_style = {"steps": 10, "parameters": {}, "completed": False, "stopped": "stopped by SIGTERM"}
        (d / "run.json").write_text(json.dumps(old_style))  # an sbdem before "resumable"
        self.assertEqual(sw.outcome(d, 3, t0), "interrupted")
        (d / "run.json").write_text(json.dumps(dict(old_style, resumable=False, exit_status=0)))
        self.assertEqual(sw.outcome(d, 3, t0), "failed")  # run.json says it cannot be continued


class Toml(unittest.TestCase):
    def test_round_trip(self):
        doc = {"scene": {"kind": "particles", "seed": 3},
               "gravity": {"g": [0.0, 0.0, -9.81]},
               "material": {"stiffness": 1e4, "restitution": 0.875, "friction": 0.0},
               "particles": {"list": [{"position": [0.0, 0.0, 0.1], "radius": 1e-3, "fixed": False},
                                      {"position": [0.0, 0.0, 0.2], "radius": 1.1e-3, "fixed": True}]},
               "walls": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}],
               "output": {"name with space": "a \"quoted\" path\\x"}}
        text = tomlio.dumps(doc, "header line\nsecond")
        self.assertTrue(text.startswith("# header line\n# second\n"))
        self.assertEqual(tomllib.loads(text), doc)
        over = tomlio.apply_overrides(doc, {"material.stiffness": 100.0, "time.steps": 5})
        self.assertEqual(over["material"]["stiffness"], 100.0)
        self.assertEqual(over["time"]["steps"], 5)
        self.assertEqual(doc["material"]["stiffness"], 1e4)  # the original is untouched
        self.assertEqual(tomlio.loads(tomlio.dumps({"a": {"x": 0.1 + 0.2}}))["a"]["x"], 0.1 + 0.2)  # exact floats
        with self.assertRaises(ValueError):
            tomlio.apply_overrides(doc, {"scene.kind.x": 1})


if __name__ == "__main__":
    unittest.main(verbosity=2)
