"""The ``papf`` command line. Errors are one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pandas as pd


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


def write_parquet(frame: pd.DataFrame, path: Path) -> None:
    """Write atomically: a reader never sees half a file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def _paper(args) -> int:
    from experiments.figures import paper_figures
    from experiments.paper import compare, run_paper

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
    from pipeline.scenarios import SCENARIOS
    from planning.registry import PLANNERS
    from tracking.registry import TRACKERS

    print("scenarios: " + ", ".join(SCENARIOS))
    print("planners:  " + ", ".join(PLANNERS))
    print("trackers:  " + ", ".join(TRACKERS))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="papf", description="Probability-based APF under obstacle uncertainty.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    paper = sub.add_parser("paper", help="regenerate the paper's Figures 1-5 and its result table")
    paper.add_argument("--out", required=True, help="output directory")
    paper.add_argument("--seeds", type=int, default=20, help="seeds of the sampled APF (default 20)")
    paper.set_defaults(run=_paper)
    listing = sub.add_parser("list", help="print the registered scenarios and stages")
    listing.set_defaults(run=_list)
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
