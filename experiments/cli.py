"""The ``papf`` command line. Errors are one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pandas as pd

from papf.core.files import write_parquet


class CommandLineError(Exception):
    """A user error: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage too; one line is the rule here
        raise CommandLineError(f"{self.prog}: {message}")


def writable_directory(text: str) -> Path:
    """Create the directory if needed and prove it can be written, before any work."""
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".papf-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise CommandLineError(f"cannot write to output directory {text!r}: {err.strerror or err}") from None
    return path


def _paper(args) -> int:
    from papf.experiments.figures import paper_figures
    from papf.experiments.paper import compare, run_paper

    out = writable_directory(args.out)
    results = run_paper(apf_seeds=args.seeds)
    write_parquet(results.runs, out / "paper_runs.parquet")
    write_parquet(results.steps, out / "paper_steps.parquet")
    figures = paper_figures(out, results.runs, results.steps)
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(compare(results.runs).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"wrote {len(results.runs)} runs to {out / 'paper_runs.parquet'}, steps to "
          f"{out / 'paper_steps.parquet'}, figures {', '.join(f.name for f in figures)}")
    return 0


def _list(args) -> int:
    from papf.experiments.spec import builtin_grids
    from papf.pipeline.families import FAMILIES
    from papf.pipeline.scenarios import SCENARIOS
    from papf.pipeline.vehicles import VEHICLES
    from papf.planning.registry import PLANNERS
    from papf.tracking.filters import FILTERS
    from papf.tracking.models import MODELS
    from papf.tracking.registry import TRACKERS

    for label, names in (("scenarios", SCENARIOS), ("families", FAMILIES), ("planners", PLANNERS), ("trackers", TRACKERS),
                         ("vehicles", VEHICLES), ("filters", FILTERS), ("motion models", MODELS),
                         ("grids", builtin_grids())):
        print(f"{label + ':':14} " + ", ".join(names))
    return 0


# ``--dask local``: what a local grid's workers need not do while they run its chunks. A
# worker's statistical profiler takes the GIL from the running chunk every 10 ms to sample
# its stack, and every process's event loop wakes every 20 ms to time itself and every
# 0.5 s to read the system's counters, for a dashboard a local grid does not show
# (benchmarks/grid_throughput.py measures the cluster with and without these settings).
# Dask's nanny also starts each worker with MALLOC_TRIM_THRESHOLD_=65536, which turns off
# glibc's adaptive mmap threshold: every NumPy array above 128 KiB is then mapped and
# unmapped afresh, and the runs took 5-9 % longer (twice the page faults); the threads
# variables it sets are kept.
LOCAL_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                        "distributed.admin.system-monitor.interval": "5s",
                        "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                                                "OPENBLAS_NUM_THREADS": 1}}


def _executor(args):
    """The executor the options ask for, and a function that shuts it down."""
    if args.dask is not None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise CommandLineError("papf: --dask needs the cluster extra: pip install 'papf[cluster]'") from None
        try:
            if args.dask == "local":
                import dask

                with dask.config.set(LOCAL_CLUSTER_CONFIG):
                    cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
                client = Client(cluster)
            else:
                cluster, client = None, Client(args.dask, timeout="5s")
        except (OSError, TimeoutError, ValueError) as err:
            raise CommandLineError(f"papf: cannot reach Dask scheduler {args.dask!r}: {err}") from None

        def close():
            client.close()
            if cluster is not None:
                cluster.close()

        # every worker imports the runner now, as part of setting the cluster up, not inside
        # its first chunk (a pool's workers are forked from this process, imports included)
        try:
            client.run(_import_runner)
        except Exception as err:  # noqa: BLE001 - whatever a worker raised, one line
            close()
            raise CommandLineError(f"papf: a Dask worker cannot import papf: {type(err).__name__}: {err}") from None

        # pure=False: a key from a fresh uuid, not from tokenizing every chunk of run tasks
        # (1.5 s of the client's CPU in a 25 s grid), and a retried chunk is a new task
        return client.get_executor(pure=False), close
    workers = os.cpu_count() or 1 if args.workers is None else args.workers
    if workers < 0:
        raise CommandLineError(f"papf: --workers must be >= 0, got {workers}")
    if workers == 0:
        from papf.experiments.runner import SerialExecutor

        return SerialExecutor(), lambda: None
    from concurrent.futures import ProcessPoolExecutor

    # a function, so that the runner can replace a pool whose worker was killed
    return (lambda: ProcessPoolExecutor(max_workers=workers, initializer=_worker_signals)), lambda: None


def _import_runner():
    """In a Dask worker: import what a chunk of runs needs."""
    import papf.experiments.runner  # noqa: F401


def _worker_signals():
    """In a pool worker: the runner stops it with SIGTERM (default action, no handler
    inherited from the runner) and handles Ctrl-C for it."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(signum, frame):
    from papf.experiments.runner import GridInterrupted

    raise GridInterrupted(f"stopped by signal {signum}")


def _grid_run(args) -> int:
    import signal

    from papf.experiments.runner import GridInterrupted, run_grid
    from papf.experiments.spec import DEFAULT_GRID, load_spec

    if args.max_runs is not None and args.max_runs < 1:
        raise CommandLineError(f"papf: --max-runs must be >= 1, got {args.max_runs}")
    if args.flush_every < 0:
        raise CommandLineError(f"papf: --flush-every must be >= 0 seconds, got {args.flush_every}")
    limit = {} if args.max_runs is None else {"max_runs": args.max_runs}
    spec = load_spec(args.spec if args.spec else DEFAULT_GRID, **limit)
    for warning in spec.warnings:
        print(f"papf: warning: {warning}", file=sys.stderr)
    out = writable_directory(args.out)
    executor, close = _executor(args)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        report = run_grid(spec, out, executor=executor, force=args.force, retry_failed=args.retry_failed,
                          progress=not args.quiet, flush_seconds=args.flush_every)
    except GridInterrupted as err:
        print(f"papf: {err}; the runs that finished are in {out / 'runs'}: rerun the same command to resume",
              file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)
        close()
    print(report.line())
    if not args.spec:  # the built-in grid is the main job: its summary, figures and the paper's
        workers = (os.cpu_count() or 1) if args.workers is None or args.dask is not None else args.workers
        _main_job_follow_ups(out, workers=workers)
    return 0


def _printed(function, *args) -> str:
    """What ``function(*args)`` prints, as text (in a worker: printed by the parent, in order)."""
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        function(*args)
    return text.getvalue()


def _figures_job(directory: str, groups) -> list:
    from papf.experiments.grid_figures import grid_figures
    from papf.experiments.runner import load_results

    runs, steps = load_results(directory)
    return grid_figures(runs, Path(directory) / "figures", metric="max_p_any", steps=steps, groups=groups)


def _paper_job(directory: str) -> str:
    return _printed(_paper, argparse.Namespace(out=directory, seeds=20))


def _main_job_follow_ups(out: Path, *, workers: int) -> None:
    """After the built-in grid: its summary, its figures and the paper's reproduction,
    printed in that order. The two halves of the figures are drawn in up to ``workers``
    processes while this one writes the summary and reproduces the paper, so that the
    three take about the time of the longest, not of their sum (``workers`` 0: all here,
    one after the other)."""
    jobs = [(_figures_job, str(out), ("scenarios",)), (_figures_job, str(out), ("difficulty", "reliability"))]
    summary = argparse.Namespace(dir=str(out), by=None, compare=("papf", "apf"), column="planner.name",
                                 metric="violation_depth_m", pool=False)
    if workers < 1:
        _grid_summary(summary)
        figures = [job(*job_args) for job, *job_args in jobs]
        paper = _paper_job(str(out / "paper"))
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawned, not forked: this process has run a pool and holds Arrow's threads
        with ProcessPoolExecutor(max_workers=min(len(jobs), workers),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(job, *job_args) for job, *job_args in jobs]
            _grid_summary(summary)
            paper = _paper_job(str(out / "paper"))
            figures = [future.result() for future in futures]
    print(f"wrote {sum(len(files) for files in figures)} figures to {out / 'figures'}")
    print(paper, end="")


# the columns ``papf grid summary`` prints (all of them go to summary.csv), each value
# with its 95 % interval over worlds
_SHOWN = ("reached_rate", "stuck_rate", "collided_rate", "danger_zone_rate", "violation_depth_m", "time_in_danger_s",
          "peak_p", "spl", "path_length_m")


def _with_interval(table: pd.DataFrame, name: str) -> pd.Series:
    def cell(row):
        value, lo, hi = row[name], row.get(f"{name}_lo"), row.get(f"{name}_hi")
        if pd.isna(value):
            return "-"
        return f"{value:.2f}" if pd.isna(lo) else f"{value:.2f} ({lo:.2f}-{hi:.2f})"
    return table.apply(cell, axis=1)


def summary_view(table: pd.DataFrame, by) -> pd.DataFrame:
    """The printed summary: groups, runs and worlds, the main rates and means with their
    intervals, and the exact rates of deterministic cells where there are any."""
    view = table[list(by) + ["runs", "worlds"]].copy()
    for name in _SHOWN:
        if name in table:
            view[name.replace("_rate", "")] = _with_interval(table, name)
    if "reached_runs" in table:
        view["reached_runs"] = table["reached_runs"]
    for name in ("danger_zone_rate_exact", "collided_rate_exact"):
        if name in table and table[name].notna().any():
            view[name.replace("_rate", "")] = table[name].map(lambda v: "-" if pd.isna(v) else f"{v:.3f}")
    return view


def _difficulty(runs, descriptor, bins) -> int:
    """``papf grid summary DIR --difficulty DESCRIPTOR``: outcomes against a world descriptor."""
    from papf.experiments.analysis import difficulty_table

    try:
        table = difficulty_table(runs, descriptor, bins)
    except ValueError as err:
        raise CommandLineError(f"papf: {err}") from None
    if table.empty:
        raise CommandLineError(f"papf: {descriptor} takes fewer than two values over the worlds of this grid")
    view = table[["tracker.name", "planner.name", "bin_lo", "bin_hi", "worlds"]].copy()
    for name in ("success", "violation_depth_m", "spl_safe"):
        view[name] = [f"{v:.2f} ({lo:.2f}-{hi:.2f})" for v, lo, hi in
                      zip(table[name], table[f"{name}_lo"], table[f"{name}_hi"])]
    with pd.option_context("display.width", 250, "display.max_columns", 20):
        print(view.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(f"(bins of {descriptor} over the worlds; 95 % intervals from a bootstrap over worlds; "
          f"{runs['world_id'].nunique()} worlds in {len(runs)} runs)")
    return 0


def _grid_summary(args) -> int:
    from papf.experiments.analysis import DEFAULT_BY, paired_difference, parameter_columns, summarize
    from papf.experiments.runner import load_results

    if getattr(args, "pool", False) and not args.compare:
        raise CommandLineError("papf: --pool pools the cells of a paired comparison: it needs --compare A B")
    runs, _ = load_results(args.dir)
    if getattr(args, "difficulty", None):
        return _difficulty(runs, args.difficulty, args.bins)
    parameters = parameter_columns(runs)
    by = args.by.split(",") if args.by else list(DEFAULT_BY)
    unknown = [c for c in by if c not in runs.columns]
    if unknown:
        raise CommandLineError(f"papf: unknown --by column(s) {', '.join(unknown)}; parameters: {', '.join(parameters)}")
    if args.compare:
        if args.column not in runs.columns:
            raise CommandLineError(f"papf: unknown --column {args.column!r}; parameters: {', '.join(parameters)}")
        if args.metric not in runs.columns:
            raise CommandLineError(f"papf: unknown --metric {args.metric!r}")
        if pd.to_numeric(runs[args.metric], errors="coerce").notna().sum() == 0:
            raise CommandLineError(f"papf: --metric {args.metric!r} is not numeric")
    table = summarize(runs, by)
    out = Path(args.dir)
    write_parquet(table, out / "summary.parquet")
    table.to_csv(out / "summary.csv", index=False)
    with pd.option_context("display.width", 250, "display.max_columns", 40, "display.max_colwidth", 40):
        print(summary_view(table, by).to_string(index=False))
    print(f"(values and 95 % intervals from a bootstrap over worlds; {runs['world_id'].nunique() if 'world_id' in runs else len(runs)} "
          f"worlds in {len(runs)} runs; every column in {out / 'summary.csv'})")
    if args.compare:
        column = args.column
        a, b = args.compare
        if runs[column].dtype.kind in "fi":  # a numeric parameter: compare its values as numbers
            try:
                a, b = float(a), float(b)
            except ValueError:
                raise CommandLineError(f"papf: --compare values for {column} must be numbers, got {a!r} {b!r}") from None
        pool = getattr(args, "pool", False)
        diff = paired_difference(runs, a, b, metric=args.metric, column=column, pool=pool)
        with pd.option_context("display.width", 250, "display.max_columns", 40):
            print(diff.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
        if pool:
            print(f"(pooled: {int(diff['cells'].sum())} cells in {len(diff)} scenario(s); pairs resampled by world)")
    print(f"wrote {out / 'summary.csv'} and {out / 'summary.parquet'}")
    return 0


def _grid_plot(args) -> int:
    from papf.experiments.grid_figures import grid_figures
    from papf.experiments.runner import load_results

    runs, steps = load_results(args.dir)
    files = grid_figures(runs, Path(args.dir) / "figures", metric=args.metric, steps=steps)
    print(f"wrote {len(files)} figures to {Path(args.dir) / 'figures'}")
    return 0


def _grid_runs(args) -> int:
    from papf.experiments.runner import MANIFEST, load_results

    if not (Path(args.dir) / MANIFEST).is_file():
        raise CommandLineError(f"papf: {args.dir} is not a grid directory: no {MANIFEST}")
    runs, _ = load_results(args.dir)
    shown = [c for c in RUN_LISTING if c in runs.columns]
    if args.query:
        try:
            runs = runs.query(args.query, engine="python")
        except Exception as err:  # noqa: BLE001 - pandas raises many kinds for a bad expression
            raise CommandLineError(f"papf: --query {args.query!r}: {type(err).__name__}: {err}") from None
    with pd.option_context("display.width", 200, "display.max_rows", None, "display.max_columns", None):
        print(runs[shown].to_string(index=False) if len(runs) else "(no run matches)")
    print(f"({len(runs)} runs; every column of the runs table can be queried, e.g. "
          f"--query 'outcome == \"stuck\" and `planner.name` == \"papf\"')")
    return 0


# the columns `papf grid runs` prints
RUN_LISTING = ("run_id", "status", "outcome", "scenario", "planner.name", "tracker.name", "replicate", "steps",
               "max_p_any", "min_clearance_m")


def _replay(args) -> int:
    from papf.experiments.replay import check_output, draw, replay

    out = check_output(args.out)
    if args.frame is None and out.suffix.lower() == ".png":
        raise CommandLineError("papf: a .png output is one frame: give --frame K, or write a .gif, .mp4 or .html")
    result = replay(args.dir, args.run_id)
    frames = draw(result, out, every=args.every, frame=args.frame, progress=not args.quiet)
    print(f"run {args.run_id} replayed to its stored row ({result.row['outcome']}, {result.row['steps']} steps); "
          f"wrote {frames} frame(s) to {out}")
    return 0


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"papf {version('papf')}"
    except PackageNotFoundError:
        return "papf (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="papf", description="Probability-based APF under obstacle uncertainty.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    paper = sub.add_parser("paper", help="regenerate the paper's Figures 1-5 and its result table")
    paper.add_argument("--out", required=True, help="output directory")
    paper.add_argument("--seeds", type=int, default=20, help="seeds of the sampled APF (default 20)")
    paper.set_defaults(run=_paper)
    listing = sub.add_parser("list", help="print the registered scenarios and stages")
    listing.set_defaults(run=_list)

    grid = sub.add_parser("grid", help="run and analyse experiment grids")
    grid_sub = grid.add_subparsers(dest="grid_command", required=True, parser_class=_Parser)
    run = grid_sub.add_parser("run", help="run a grid spec (default: the built-in grid)")
    run.add_argument("spec", nargs="?", help="TOML grid spec, or the name of a shipped one (papf list)")
    run.add_argument("--out", required=True, help="output directory")
    backend = run.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=int, default=None, help="processes (0: serial; default one per core)")
    backend.add_argument("--dask", metavar="local|ADDRESS", help="run on Dask: a LocalCluster or a scheduler address")
    run.add_argument("--force", action="store_true",
                     help="start over: discard the runs already in the directory (needed for another spec)")
    run.add_argument("--retry-failed", action="store_true", help="run again the runs that failed")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--max-runs", type=int, default=None,
                     help="refuse grids of more runs than this (default 1,000,000)")
    run.add_argument("--flush-every", type=float, default=5.0, metavar="SECONDS",
                     help="write finished runs at least this often (default 5 s; also every 500 runs)")
    run.set_defaults(run=_grid_run)
    summary = grid_sub.add_parser("summary", help="grouped summary with 95 %% intervals over worlds")
    summary.add_argument("dir")
    summary.add_argument("--by", help="comma-separated grouping columns (default scenario,planner.name,tracker.name)")
    summary.add_argument("--compare", nargs=2, metavar=("A", "B"),
                         help="paired comparison of two values of --column (default: two planners)")
    summary.add_argument("--column", default="planner.name",
                         help="the parameter whose values --compare pairs (default planner.name)")
    summary.add_argument("--metric", default="max_p_any", help="metric of the paired comparison")
    summary.add_argument("--pool", action="store_true",
                         help="pool the paired comparison's cells of each scenario (default: one row per cell)")
    summary.add_argument("--difficulty", metavar="DESCRIPTOR",
                         help="instead: success, violation depth and SPL against a world descriptor "
                              "(detour_ratio, narrowest_gap_rs, obstacle_density, ...), binned")
    summary.add_argument("--bins", type=int, default=4, help="bins of --difficulty (default 4)")
    summary.set_defaults(run=_grid_summary)
    plot = grid_sub.add_parser("plot", help="standard figures of a grid")
    plot.add_argument("dir")
    plot.add_argument("--metric", default="max_p_any", help="metric on the y axis")
    plot.set_defaults(run=_grid_plot)
    listing = grid_sub.add_parser("runs", help="list a grid's runs with their status and outcome")
    listing.add_argument("dir")
    listing.add_argument("--query", help="a pandas query over the runs table, e.g. 'outcome == \"stuck\"'")
    listing.set_defaults(run=_grid_runs)
    again = sub.add_parser("replay", help="run one run of a grid again, check it, and draw it")
    again.add_argument("dir", help="the grid's output directory")
    again.add_argument("run_id", help="the run (papf grid runs DIR lists them)")
    again.add_argument("--out", required=True, help="the animation: .gif (Pillow), .mp4 (ffmpeg) or .html; "
                                                   ".png with --frame")
    again.add_argument("--frame", type=int, default=None, help="write only step K, as a PNG")
    again.add_argument("--every", type=int, default=5, help="animate every N-th step (default 5)")
    again.add_argument("--quiet", action="store_true", help="no progress bar")
    again.set_defaults(run=_replay)
    return parser


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.run(args)
    except CommandLineError as err:
        print(str(err), file=sys.stderr)
        return 2
    except ValueError as err:
        print(f"papf: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"papf: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("papf: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
