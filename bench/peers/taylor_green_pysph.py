#!/usr/bin/env python3
"""The Taylor–Green vortex side by side: meshless (`meshless hydro`, App. G volume-operator
hydrodynamics) against PySPH's own `taylor_green` example with its WCSPH scheme and the
schemes its authors recommend for this case (TVF, EDAC), in one run on one machine.

The case (issue 14, item 5): the unit periodic box, `v = e^{-8π²t/Re}(sin 2πx cos 2πy, ...)`,
Re = 100, U = 1, c₀ = 10 U, 100² particles on a Cartesian lattice, to t = 2. The reported
accuracy is the relative error of the decay of the maximum particle speed,
`|s(t)/s(0) − e^{−8π²t/Re}| / e^{−8π²t/Re}`, at t = 1 and t = 2 (both codes land on those
times exactly: PySPH through `output_at_times`, meshless through its `checkpoints` key).

    bash bench/peers/taylor_green.sh [--nx 100] [--tf 2] [--schemes wcsph,tvf,edac] [--threads 2]

The cost per particle-step is the wall time of the time loop (PySPH: from the first step's
pre-step hook to the last step's post-step hook, so its one-off Cython compilation is left
out; meshless: the report's `seconds`) over particles × steps. On a shared machine the CPU
time is recorded too (`cpu_seconds`: PySPH's process time over the loop, all threads;
meshless's whole process), as the wall time depends on what else runs. The JSON file is
rewritten after every tool, so an interrupted run keeps what it measured. PySPH runs with `--openmp`
and `OMP_NUM_THREADS = --threads`, meshless with `RAYON_NUM_THREADS = --threads`.

Each PySPH scheme runs in its own process (`--run-pysph SCHEME`), as PySPH's application
parses the command line.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def max_speed(pa) -> float:
    """The maximum speed of the real particles (periodic ghosts left out)."""
    import numpy as np

    n = pa.get_number_of_particles(real=True)
    return float(np.sqrt(pa.u[:n] ** 2 + pa.v[:n] ** 2).max())


def run_pysph(scheme: str, nx: int, tf: float, re_number: float, checkpoints: list[float]) -> dict:
    """One PySPH run of its `taylor_green` example; returns the record of the run."""
    import pysph
    from pysph.examples.taylor_green import TaylorGreen

    record: dict = {"tool": f"pysph-{scheme}", "pysph": pysph.__version__, "checkpoints": []}

    class Timed(TaylorGreen):
        def pre_step(self, solver):
            if solver.count == 0:
                fluid = self.particles[0]
                record["particles"] = int(fluid.get_number_of_particles(real=True))
                record["speed0"] = max_speed(fluid)
                record["loop_start"] = time.perf_counter()
                record["cpu_start"] = time.process_time()

        def post_step(self, solver):
            # Called before the solver advances t and count.
            t, steps = solver.t + solver.dt, solver.count + 1
            record["steps"] = steps
            record["loop_end"] = time.perf_counter()
            record["cpu_end"] = time.process_time()
            done = len(record["checkpoints"])
            if done < len(checkpoints) and abs(t - checkpoints[done]) < 1e-9:
                ratio = max_speed(self.particles[0]) / record["speed0"]
                exact = math.exp(-8.0 * math.pi**2 * t / re_number)
                record["checkpoints"].append({
                    "time": t, "steps": steps, "max_speed_ratio": ratio,
                    "exact_max_speed_ratio": exact,
                    "max_speed_error": abs(ratio - exact) / exact,
                })

    with tempfile.TemporaryDirectory(prefix="tg-pysph-") as out:
        app = Timed(fname="taylor_green")
        argv = ["--scheme", scheme, "--nx", str(nx), "--re", str(re_number), "--tf", str(tf),
                "--openmp", "--disable-output", "-d", out, "-q"]
        wall = time.perf_counter()
        app.setup(argv)
        app.solver.set_output_at_times(checkpoints)
        app.run()
        record["wall_seconds"] = time.perf_counter() - wall
    record["seconds"] = record.pop("loop_end") - record.pop("loop_start")
    record["cpu_seconds"] = record.pop("cpu_end") - record.pop("cpu_start")
    record["seconds_per_particle_step"] = record["seconds"] / (record["particles"] * record["steps"])
    record["command"] = "pysph taylor_green " + " ".join(argv[:8]) + " --openmp"
    return record


def run_meshless(binary: str, nx: int, tf: float, re_number: float, checkpoints: list[float]) -> dict:
    """`meshless hydro` on examples/taylor-green.toml with the size, end time and checkpoints."""
    text = (ROOT / "examples" / "taylor-green.toml").read_text()
    for key, value in (("particles", str(nx * nx)), ("end_time", repr(float(tf))),
                       ("reynolds", repr(float(re_number)))):
        text, count = re.subn(rf"^{key} = \S+", f"{key} = {value}", text, flags=re.M)
        if count != 1:
            raise SystemExit(f"examples/taylor-green.toml has no single `{key} = ` line")
    text += f"checkpoints = {json.dumps([float(t) for t in checkpoints])}\n"
    with tempfile.TemporaryDirectory(prefix="tg-meshless-") as out:
        case = Path(out) / "taylor-green.toml"
        case.write_text(text)
        wall = time.perf_counter()
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run([binary, "hydro", str(case), "--json", "--quiet"], check=True,
                              capture_output=True, text=True)
        wall = time.perf_counter() - wall
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime
    report = json.loads(done.stdout)
    return {
        "tool": "meshless", "particles": report["particles"], "steps": report["steps"],
        "seconds": report["seconds"], "wall_seconds": wall, "cpu_seconds": cpu,
        "seconds_per_particle_step": report["seconds_per_particle_step"],
        "checkpoints": report["checkpoints"], "momentum_error": report["momentum_error"],
        "energy_error": report["energy_error"],
        "command": f"meshless hydro examples/taylor-green.toml (particles = {nx * nx}, "
                   f"end_time = {tf}, checkpoints = {checkpoints})",
    }


def load() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "?"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--meshless", help="the meshless binary (skipped if absent)")
    parser.add_argument("--nx", type=int, default=100)
    parser.add_argument("--tf", type=float, default=2.0)
    parser.add_argument("--re", type=float, default=100.0)
    parser.add_argument("--schemes", default="wcsph,tvf,edac")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json", help="write the records here")
    parser.add_argument("--run-pysph", metavar="SCHEME", help=argparse.SUPPRESS)
    args = parser.parse_args()
    checkpoints = [t for t in (1.0, 2.0) if t <= args.tf] or [args.tf]
    if args.run_pysph:
        record = run_pysph(args.run_pysph, args.nx, args.tf, args.re, checkpoints)
        print("RECORD " + json.dumps(record))
        return 0

    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads),
               RAYON_NUM_THREADS=str(args.threads))
    records: list[dict] = []

    def save() -> None:
        result = {
            "date": datetime.date.today().isoformat(), "machine": platform.platform(),
            "cpus": os.cpu_count(), "threads": args.threads, "load_after": load(),
            "case": {"nx": args.nx, "re": args.re, "tf": args.tf, "checkpoints": checkpoints},
            "records": records,
        }
        if args.json:
            Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
        print("  " + json.dumps(records[-1]), flush=True)

    if args.meshless:
        print(f"meshless (load {load()}) ...", flush=True)
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
        before = load()
        records.append(dict(run_meshless(args.meshless, args.nx, args.tf, args.re, checkpoints),
                            load_before=before))
        save()
    for scheme in [s for s in args.schemes.split(",") if s]:
        print(f"pysph {scheme} (load {load()}) ...", flush=True)
        before = load()
        done = subprocess.run(
            [sys.executable, __file__, "--run-pysph", scheme, "--nx", str(args.nx),
             "--tf", str(args.tf), "--re", str(args.re)],
            env=env, capture_output=True, text=True)
        lines = [l for l in done.stdout.splitlines() if l.startswith("RECORD ")]
        if done.returncode != 0 or not lines:
            sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
            raise SystemExit(f"PySPH scheme {scheme} failed (exit {done.returncode})")
        records.append(dict(json.loads(lines[-1][7:]), load_before=before))
        save()

    header = ["tool", "steps", "loop s", "µs / particle-step", "CPU µs / particle-step"] + [
        f"max-speed error t = {t:g}" for t in checkpoints]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in records:
        errors = [f"{100 * c['max_speed_error']:.2f} %" for c in r["checkpoints"]]
        cpu = 1e6 * r["cpu_seconds"] / (r["particles"] * r["steps"])
        print(f"| {r['tool']} | {r['steps']} | {r['seconds']:.1f} | "
              f"{1e6 * r['seconds_per_particle_step']:.3f} | {cpu:.3f} | " + " | ".join(errors)
              + " |")
    if args.json:
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
