"""Benchmark of the grid runner: runs per second with 1 and 2 worker processes and with
Dask ``local``; Dask's default worker settings beside those ``--dask local`` uses
(``papf.experiments.cli.LOCAL_CLUSTER_CONFIG``), on clusters reached by address; and the
runner's peak memory for 2·10³ against 10⁴ runs (it streams
shards to disk, so memory must not grow with the number of runs).

Also Dask ``local`` as the CLI now sets it up beside the code path before (pure tasks,
whose arguments the client tokenized, and Dask's nanny environment with
MALLOC_TRIM_THRESHOLD_).

Run: ``.venv/bin/python benchmarks/grid_throughput.py`` (about 9 minutes).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import dask
from dask.distributed import LocalCluster

from papf.experiments.cli import LOCAL_CLUSTER_CONFIG

SPEC = """
replicates = {replicates}
seed = 1
[base]
scenario = "paper-case1"
tracker = {{ name = "oracle" }}
run = {{ max_steps = 40 }}
[axes]
"planner.name" = ["papf", "apf"]
"planner.epsilon" = [0.1, 0.2, 0.3, 0.4, 0.5]
"""


def best(replicates, *backend, repeat=3):
    """Best of ``repeat`` runs (timings on this machine vary by 10 % from run to run):
    (runs/s on the runner's clock, peak MiB, runs/s over the whole command)."""
    results = [run(replicates, *backend) for _ in range(repeat)]
    return max(r[0] for r in results), max(r[1] for r in results), max(r[2] for r in results)


def run(replicates, *backend):
    with tempfile.TemporaryDirectory() as folder:
        spec = Path(folder) / "spec.toml"
        spec.write_text(SPEC.format(replicates=replicates))
        code = ("import resource, sys; from papf.experiments.cli import main; rc = main(sys.argv[1:]); "
                "print('maxrss', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", code, "grid", "run", str(spec), "--out", str(Path(folder) / "out"),
                               "--quiet", *backend], capture_output=True, text=True)
        whole = time.perf_counter() - start
        if done.returncode:
            raise SystemExit(done.stderr)
        # the runner's own clock: from the first task submitted to the last shard written
        # (the workers' start-up included, the interpreter's and the cluster's not); and
        # the whole command's, the interpreter, the imports and a local cluster's start-up
        # included
        seconds = float(done.stdout.split(" skipped in ")[1].split(" s;")[0])
        rss = int(done.stdout.split("maxrss")[-1])
        return 10 * replicates / seconds, rss / 1024, 10 * replicates / whole


BURN = "import time; t = time.perf_counter(); s = 0\nfor i in range(10_000_000): s += i\nprint(time.perf_counter() - t)"


def machine_ceiling(repeat=3) -> float:
    """Work per second of two independent CPU-bound processes run together against one
    alone (best of ``repeat``): what any two-worker backend can reach on this machine
    (on a VM whose second core is shared it is below 2)."""
    def together(k):
        procs = [subprocess.Popen([sys.executable, "-c", BURN], stdout=subprocess.PIPE, text=True) for _ in range(k)]
        return [float(p.communicate()[0]) for p in procs]

    one = min(together(1)[0] for _ in range(repeat))
    two = max(sum(one / t for t in together(2)) for _ in range(repeat))
    return two


def dask_settings(replicates) -> str:
    """The settings of --dask local (experiments.cli.LOCAL_CLUSTER_CONFIG) beside Dask's
    defaults, on the same kind of cluster reached by address (its scheduler in this
    process), best of two each, in turn."""
    settings = {}
    for label, config in (("defaults", {}), ("papf's", LOCAL_CLUSTER_CONFIG)) * 2:
        with dask.config.set(config), LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                   dashboard_address=None) as cluster:
            settings.setdefault(label, []).append(run(replicates, "--dask", cluster.scheduler_address)[0])
    default, ours = max(settings["defaults"]), max(settings["papf's"])
    return (f"  Dask by address, the workers' default settings {default:6.0f} runs/s, --dask local's settings "
            f"{ours:6.0f} runs/s ({ours / default:.2f}x; best of two each, in turn)")


PREVIOUS_DASK = """
import sys, dask
from pathlib import Path
from dask.distributed import Client, LocalCluster
from papf.experiments.cli import LOCAL_CLUSTER_CONFIG
from papf.experiments.runner import run_grid
from papf.experiments.spec import load_spec

def _import_runner():
    import papf.experiments.runner  # noqa: F401

if __name__ == "__main__":
    spec, out, variant = sys.argv[1:]
    config = dict(LOCAL_CLUSTER_CONFIG)
    if variant == "previous":  # Dask's own nanny environment (MALLOC_TRIM_THRESHOLD_=65536)
        del config["distributed.nanny.pre-spawn-environ"]
    with dask.config.set(config):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    client.run(_import_runner)
    executor = client.get_executor() if variant == "previous" else client.get_executor(pure=False)
    report = run_grid(load_spec(spec), out, executor=executor, progress=False)
    print(report.line())
    client.close()
    cluster.close()
"""


def dask_beside_previous(replicates, repeat=2) -> str:
    """Dask ``local`` as the CLI now sets it up (impure tasks, the nanny's
    MALLOC_TRIM_THRESHOLD_ dropped) beside the code path before (``get_executor()``, whose
    tasks are pure, so the client tokenizes every chunk, and Dask's nanny environment), on
    the same grid, in turn, best of ``repeat`` each (runs/s on the runner's clock)."""
    rates = {}
    with tempfile.TemporaryDirectory() as folder:
        spec, script = Path(folder) / "spec.toml", Path(folder) / "previous_dask.py"
        spec.write_text(SPEC.format(replicates=replicates))
        script.write_text(PREVIOUS_DASK)
        for k, variant in enumerate(("now", "previous") * repeat):
            done = subprocess.run([sys.executable, str(script), str(spec), str(Path(folder) / f"out{k}"), variant],
                                  capture_output=True, text=True)
            if done.returncode:
                raise SystemExit(done.stderr)
            seconds = float(done.stdout.split(" skipped in ")[1].split(" s;")[0])
            rates.setdefault(variant, []).append(10 * replicates / seconds)
    now, previous = max(rates["now"]), max(rates["previous"])
    return (f"  Dask local as set up now {now:6.0f} runs/s, the code path before (pure tasks, Dask's nanny "
            f"environment) {previous:6.0f} runs/s ({now / previous:.2f}x; best of {repeat} each, in turn)")


def main():
    replicates = 1000  # 10 cells × 1000 = 10⁴ runs
    ceiling = machine_ceiling()
    print(f"this machine: two independent CPU-bound processes together do {ceiling:.2f}x the work of one")
    print(f"grid of {10 * replicates:,} short runs (oracle, 40 steps each)")
    one, _, one_whole = best(replicates, "--workers", "1")
    two, rss_big, two_whole = best(replicates, "--workers", "2")
    on_dask, _, dask_whole = best(replicates, "--dask", "local")
    print(f"  1 worker      {one:8.0f} runs/s   (the whole command {one_whole:.0f} runs/s)")
    print(f"  2 workers     {two:8.0f} runs/s   ({two / one:.2f}x one worker; {two / one / ceiling:.0%} of the machine's ceiling; "
          f"the whole command {two_whole / one_whole:.2f}x)")
    print(f"  Dask local    {on_dask:8.0f} runs/s   ({on_dask / one:.2f}x one worker; {on_dask / one / ceiling:.0%} of the "
          f"ceiling; {on_dask / two:.2f}x the pool; the whole command, the cluster's start-up included, "
          f"{dask_whole / one_whole:.2f}x)")
    print(dask_settings(replicates))
    print(dask_beside_previous(replicates))
    _, rss_small, _ = run(replicates // 5, "--workers", "2")
    print(f"  runner peak memory: {rss_small:.0f} MiB for {2 * replicates:,} runs, {rss_big:.0f} MiB for {10 * replicates:,}")


if __name__ == "__main__":
    main()
