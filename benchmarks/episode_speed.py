"""Tracked case-2 episodes today beside the code at the speed issue's filing, at the same hour.

The speed issue (#15, item 2) asks for case-2 PAPF episodes with the EKF and the UKF in the
loop "≥ 4× faster" (≤ 0.25 and ≤ 0.5 s). This machine's speed varies two to three times from
hour to hour, so the issue's own figure (0.95 s, 0.9 ms a step, at an hour unknown) cannot be
compared with one measured now. This benchmark runs the code on main when the issue was filed
(commit ``ISSUE_FILED``, extracted with ``git archive`` into ``~/.cache/papf-bench/``) and
today's, each in its own process, in turn, on the same worlds (seeds), and prints:

- the time of a step (episode seconds over its steps), paired by world: the ratio then ÷ now
  is the speed-up, free of the hour. Episodes of one world differ in length between the two
  (the trackers changed, so the paths do), which is why the step, not the episode, is paired;
- the episodes' seconds, reached and stuck apart (a stuck episode runs to the 1,500-step
  limit, 1.4 times the issue's 1,074 steps), against the issue's 0.25 / 0.5 s;
- the time spent inside filterpy's own ``predict`` and ``update`` (our measurement callbacks
  inside them included; for the UKF, the compiled sums too) in today's episodes, timed call by
  call in a separate pass: the part of a step that no work around filterpy can remove, beside
  what a 4× speed-up of the step at filing would leave.

Each figure is the best of ``--passes`` passes (default 3), per world. Needs a git checkout
(for the code at filing); without one, today's figures alone are printed.

Run: ``.venv/bin/python benchmarks/episode_speed.py [--seeds 0-9] [--passes 3]`` (about 3
minutes; the first run also compiles the old code's kernels, about a minute more).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import time
from pathlib import Path

ISSUE_FILED = "b375fc2"  # main at 2026-12-17 09:50, when issue 15 was filed (its first commit is 0869f00)
REPOSITORY = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "planning", "tracking", "pipeline", "experiments")
TARGETS = {"ekf": 0.25, "ukf": 0.5}  # the issue's episode seconds


def code_at(revision: str) -> Path | None:
    """A folder holding ``papf/`` as it was at ``revision`` (made once, then reused, so its
    numba kernels compile once), or None outside a git checkout."""
    folder = Path.home() / ".cache" / "papf-bench" / revision
    if (folder / "papf" / "tracking" / "__init__.py").exists():
        return folder
    try:
        archive = subprocess.run(["git", "-C", str(REPOSITORY), "archive", revision, *PACKAGES],
                                 capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder / "papf", filter="data")
    return folder


def child(tracker: str, mode: str, seeds: list[int]) -> None:
    """In a process of its own (papf from PYTHONPATH: today's or the code at filing): one
    JSON line per seed. ``mode`` "time": the episode's wall seconds after a warm-up episode;
    "filterpy": the seconds inside filterpy's predict and update, timed call by call."""
    from papf.pipeline import get_scenario, run_episode
    from papf.planning.planners import ProbabilisticAPF
    from papf.tracking import make_tracker

    scenario = get_scenario("paper-case2")
    run_episode(scenario, ProbabilisticAPF(), seed=seeds[0], tracker=make_tracker(tracker))  # kernels, imports
    inside = [0.0, 0, 0]  # seconds, updates, predicts
    overhead = 0.0
    if mode == "filterpy":
        overhead = _timer_cost(inside)
        from filterpy import kalman

        cls = kalman.ExtendedKalmanFilter if tracker == "ekf" else kalman.UnscentedKalmanFilter
        for slot, name in ((1, "update"), (2, "predict")):
            original = getattr(cls, name)

            def timed(self, *args, _original=original, _slot=slot, **kwargs):
                start = time.perf_counter()
                try:
                    return _original(self, *args, **kwargs)
                finally:
                    inside[0] += time.perf_counter() - start
                    inside[_slot] += 1

            setattr(cls, name, timed)
    for seed in seeds:
        inside[:] = [0.0, 0, 0]
        start = time.perf_counter()
        episode = run_episode(scenario, ProbabilisticAPF(), seed=seed, tracker=make_tracker(tracker))
        seconds = time.perf_counter() - start
        print(json.dumps({"seed": seed, "steps": int(episode.summary["steps"]), "outcome": episode.summary["outcome"],
                          "seconds": seconds, "filterpy": inside[0] - overhead * (inside[1] + inside[2]),
                          "updates": inside[1], "predicts": inside[2]}),
              flush=True)


def _timer_cost(inside, calls=100_000) -> float:
    """Seconds the call-by-call timer adds to one call (timed around an empty method, less
    the empty method alone; best of 5), subtracted from filterpy's time."""

    class Empty:
        def call(self):
            return None

    def timed(self, _original=Empty.call):
        start = time.perf_counter()
        try:
            return _original(self)
        finally:
            inside[0] += time.perf_counter() - start
            inside[1] += 1

    empty = Empty()
    bare, wrapped = [], []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            empty.call()
        bare.append(time.perf_counter() - start)
        start = time.perf_counter()
        for _ in range(calls):
            timed(empty)
        wrapped.append(time.perf_counter() - start)
    return max(min(wrapped) - min(bare), 0.0) / calls


def measure(path: Path | None, tracker: str, mode: str, seeds: list[int]) -> dict[int, dict]:
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = str(path) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    done = subprocess.run([sys.executable, __file__, "--child", tracker, mode, *map(str, seeds)],
                          capture_output=True, text=True, env=env, cwd=str(Path.home()))
    if done.returncode:
        raise SystemExit(f"the {tracker} {mode} pass failed:\n{done.stderr}")
    rows = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    return {row["seed"]: row for row in rows}


def best_of(passes: list[dict[int, dict]]) -> dict[int, dict]:
    """Per seed, the pass with the fewest seconds (the same episode each pass: same steps)."""
    return {seed: min((p[seed] for p in passes), key=lambda row: row["seconds"]) for seed in passes[0]}


def quantiles(values, digits=3) -> str:
    import numpy as np

    values = np.asarray(values, float)
    return f"median {np.median(values):.{digits}g} (range {values.min():.{digits}g}-{values.max():.{digits}g})"


def episodes_line(rows: dict[int, dict], target: float) -> str:
    reached = [r["seconds"] for r in rows.values() if r["outcome"] == "reached"]
    other = [(r["seconds"], r["steps"], r["outcome"]) for r in rows.values() if r["outcome"] != "reached"]
    within = sum(r["seconds"] <= target for r in rows.values())
    parts = [f"{within} of {len(rows)} within {target} s"]
    if reached:
        parts.append(f"{len(reached)} reached the goal, {quantiles(reached)} s")
    if other:
        parts.append(f"{len(other)} did not ({', '.join(sorted({o for _, _, o in other}))}; "
                     f"{quantiles([s for _, s, _ in other], digits=5)} steps), {quantiles([s for s, _, _ in other])} s")
    return "; ".join(parts)


def main(argv=None) -> int:
    import numpy as np

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-9", help="worlds, as FIRST-LAST (default 0-9)")
    parser.add_argument("--passes", type=int, default=3)
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        tracker, mode, *seeds = args.child
        child(tracker, mode, [int(s) for s in seeds])
        return 0
    first, _, last = args.seeds.partition("-")
    seeds = list(range(int(first), int(last or first) + 1))
    then = code_at(ISSUE_FILED)
    if then is None:
        print(f"not a git checkout: the code at {ISSUE_FILED} cannot be extracted; today's figures only")
    print(f"case-2 PAPF episodes, seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} worlds), best of {args.passes} "
          f"passes taken in turn; {time.strftime('%Y-%m-%d %H:%M')}")
    for tracker in ("ekf", "ukf"):
        now_passes, then_passes = [], []
        for _ in range(args.passes):
            if then is not None:
                then_passes.append(measure(then, tracker, "time", seeds))
            now_passes.append(measure(None, tracker, "time", seeds))
        now = best_of(now_passes)
        step_now = {s: r["seconds"] / r["steps"] for s, r in now.items()}
        print(f"  {tracker.upper()} in the loop")
        print(f"    today:        a step {quantiles([v * 1e6 for v in step_now.values()])} us; "
              + episodes_line(now, TARGETS[tracker]))
        if then is not None:
            old = best_of(then_passes)
            step_then = {s: r["seconds"] / r["steps"] for s, r in old.items()}
            ratios = [step_then[s] / step_now[s] for s in seeds]
            print(f"    at {ISSUE_FILED}:      a step {quantiles([v * 1e6 for v in step_then.values()])} us; "
                  + episodes_line(old, TARGETS[tracker]))
            print(f"    a step, then / today, paired by world: {quantiles(ratios)} times faster "
                  f"(the issue asks 4)")
        inside = measure(None, tracker, "filterpy", seeds)
        share = [inside[s]["filterpy"] / inside[s]["steps"] for s in seeds]
        calls = np.median([(inside[s]["updates"] + inside[s]["predicts"]) / inside[s]["steps"] for s in seeds])
        line = (f"    inside filterpy's predict and update in today's episodes ({calls:.1f} calls a step, the timer's "
                f"cost taken off): "
                f"{quantiles([v * 1e6 for v in share])} us a step")
        if then is not None:
            quarter = [step_then[s] / 4 for s in seeds]
            line += (f"; a quarter of the step at {ISSUE_FILED}: {quantiles([v * 1e6 for v in quarter])} us, "
                     f"{np.median(np.array(share) / np.array(quarter)):.0%} of it filterpy's alone (median)")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
